"""Debris shortly before the exit (surprise seed 9015): a slow return, a detour, or unreachable.

DARPA sample: the route from 1.2.2 leaves segment 1 at 1.2.4 for 3.1.1 (checkpoint 8 is
3.1.2). Debris on 1.2 shortly before 1.2.4, first seen 12 m ahead, and no opposing lane to
turn into. The car backs up, changes into 1.1 and passes it; from beside, the debris turns
out 1 m long (from behind it looked 4.5 m), and the car changes back slowly before 1.2.4 and
takes the exit (the slow return, decision 2; before it, the car drove on past the exit and
asked for a new route: a 2.5 km loop round the map). The turn right after the change back is
driven as planned: the receding lane change joins back onto the run before the turn (joined
inside it, the car ran wide off the road). With the debris 17 m before 1.2.4 (seed 9015's
place) no change back fits even slowly: the car goes on past the exit and asks for a new
route. With it 13 m before 1.2.4 no other way into 3.1.2 passes it either: the mission is
unreachable, and the run says so at once."""

from __future__ import annotations

import math

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation
from tests.cim.scenario_runs import assert_rerouted_around

SCENARIO = """\
name: detour-past-the-exit
description: debris on 1.2 {before} m before the exit 1.2.4 -> 3.1.1
map: darpa_sample
seed: {seed}
start: {{waypoint: 1.2.2}}
mission: [8]
end: {{time_limit_s: 120}}
traffic:
  - {{kind: static, id: debris, waypoint: 1.2.4, offset_m: -{before}, length_m: 1.0,
     width_m: 1.5, appear_within_m: 12.0}}
"""


@pytest.mark.parametrize("seed,before", [(4, 19.0), (6, 21.0), (2, 26.0), (5, 35.0)])
def test_debris_before_the_exit_is_passed_and_the_exit_taken(seed: int, before: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, before=before))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.completed and res.collisions == 0 and res.road_violations == 0, res.events
    assert "reroute" not in kinds, res.events
    back = [e for e in res.events if e.kind == "lane_change" and e.where == "1.1->1.2"]
    turn = [e for e in res.events if e.kind == "turn" and e.where == "1.2.4->3.1.1"]
    assert back and turn and back[0].t_s < turn[0].t_s, res.events
    # and the turn after it driven as planned: on the road, within the turn radius
    m = res.metrics
    assert m is not None
    assert m.road.time_outside_s == 0.0, m.road
    assert m.curvature.steer_saturated_s <= 0.5, m.curvature
    assert res.planned_curvature_ratio <= 1.0 + 1e-6, res.planned_curvature_ratio


def test_with_no_room_to_come_back_even_slowly_the_car_goes_on_and_reroutes() -> None:
    # 17 m: the change back at the slowest speed (1 m/s: 11.3 m, and 1.25 m while the wheels
    # swing to the turn) does not fit between the debris and the exit
    res = Simulation(parse_scenario(SCENARIO.format(seed=0, before=17.0)),
                     load_config().config).run()
    reroute = assert_rerouted_around(res, "1.2.4")
    assert "new route" in reroute.detail, reroute
    # the car went on past the debris and the exit it could not take (1.2.4 at x = 97 m)
    x_end = float(res.trace[-1][1])
    assert x_end > 97.2 or math.hypot(x_end - 97.2, float(res.trace[-1][2]) - 513.9) > 30.0


@pytest.mark.parametrize("seed,before", [(3, 11.0), (0, 13.0)])
def test_with_no_way_into_the_exit_past_the_debris_the_outcome_is_unreachable_at_once(
        seed: int, before: float) -> None:
    res = Simulation(parse_scenario(SCENARIO.format(seed=seed, before=before)),
                     load_config().config).run()
    assert res.outcome == "unreachable", res.events
    assert res.collisions == 0 and res.sim_time_s < 80.0, res.sim_time_s  # not the 120 s limit
    assert "1.2.4" in (res.unreachable or {}).get("reason", ""), res.unreachable
