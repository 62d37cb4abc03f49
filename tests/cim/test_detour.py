"""A detour when the car cannot come back before its exit (surprise seed 9015).

DARPA sample: the route from 1.2.2 leaves segment 1 at 1.2.4 for 3.1.1 (checkpoint 8 is
3.1.2). Debris on 1.2 shortly before 1.2.4 leaves no room to pass in 1.1 and come back
before the exit, and there is no opposing lane to turn into. The car used to back up, ask
for a route from where it stood (the lane point ahead, 1.2.4, was the excluded one) and be
reported unreachable, although 1.1 leads on and back into 1.2 past the exit. Now it changes
into 1.1, drives past the debris and asks for a new route from there: it goes on (the new
route is a long loop round the map; the run is cut after the reroute). Two debris
positions; with the debris 11 m before 1.2.4 no way into 1.2.4 passes it (the change from 1.1
would end beside it), so the mission is unreachable: the run says so at once."""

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
end: {{time_limit_s: 80}}
traffic:
  - {{kind: static, id: debris, waypoint: 1.2.4, offset_m: -{before}, length_m: 1.0,
     width_m: 1.5, appear_within_m: 12.0}}
"""


@pytest.mark.parametrize("seed,before", [(0, 17.0), (2, 26.0)])
def test_no_room_before_the_exit_makes_a_detour_not_an_unreachable(seed: int, before: float
                                                                   ) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, before=before))
    res = Simulation(sc, load_config().config).run()
    reroute = assert_rerouted_around(res, "1.2.4")
    assert "new route" in reroute.detail, reroute
    # the car went on past the debris and the exit it could not take (1.2.4 at x = 97 m)
    x_end = float(res.trace[-1][1])
    assert x_end > 97.2 or math.hypot(x_end - 97.2, float(res.trace[-1][2]) - 513.9) > 30.0


def test_with_no_way_into_the_exit_past_the_debris_the_outcome_is_unreachable_at_once() -> None:
    res = Simulation(parse_scenario(SCENARIO.format(seed=3, before=11.0)),
                     load_config().config).run()
    assert res.outcome == "unreachable", res.events
    assert res.collisions == 0 and res.sim_time_s < 80.0, res.sim_time_s
    assert "1.2.4" in (res.unreachable or {}).get("reason", ""), res.unreachable
