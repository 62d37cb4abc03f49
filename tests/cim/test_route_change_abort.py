"""A route lane change under way gives up when a fast car comes into view behind in the
target lane (issue 15.4 "before every lane change", issue 16's speeders).

DARPA sample segment 1: from 1.1.3 the route changes into 1.2 over 60 m at once. A car comes
up 1.2 from 1.2.2 at 11-15 m/s; it is first tracked about 100 m behind, after the change has
begun (the gap was checked clear before the start). Scripted traffic never brakes, so the
change would end in front of it and be rear-ended (campaign seed 3059). Now, while the car is
still in 1.1, the change is given up (``lane_change_abort``), the rest of the mission is
planned from the car's pose, and that plan's change waits for the gap (``gap_wait``): the
fast car goes by, the car changes in behind it and completes the mission.

The parameters vary the fast car's speed and where on 1.2 it starts (seeds and offsets, not
one tuned case), and a control run without the fast car shows the abort is not taken when
nothing comes."""

from __future__ import annotations

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIO = """\
name: route-change-abort
map: darpa_sample
mission: [1]
start: {{waypoint: 1.1.3}}
seed: {seed}
traffic:
  - {{kind: mover, id: fast, start: 1.2.2, start_offset_m: {offset}, via: [1.2.6],
     speed: [{{t_s: 0.0, v_mps: {speed}}}], at_end: leave}}
end: {{time_limit_s: 150, stop_after_checkpoints: 1}}
"""

QUIET = """\
name: route-change-no-abort
map: darpa_sample
mission: [1]
start: {waypoint: 1.1.3}
seed: 5
traffic:
  - {kind: static, id: far, x_m: 400.0, y_m: 400.0, yaw_rad: 0.0, length_m: 1.0,
     width_m: 1.0}
end: {time_limit_s: 150, stop_after_checkpoints: 1}
"""


@pytest.mark.parametrize("seed,offset,speed", [(0, 0.0, 12.4), (1, 8.0, 14.5)])
def test_a_change_under_way_gives_up_for_a_fast_car_first_seen_behind(
        seed: int, offset: float, speed: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, offset=offset, speed=speed))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.collisions == 0, res.events
    assert res.completed, res.events
    assert "lane_change_abort" in kinds, kinds
    # the plan from the pose holds its own change until the fast car has gone by
    assert kinds.index("gap_wait", kinds.index("lane_change_abort")) > 0, kinds
    m = res.metrics
    assert m is not None
    assert m.clearance.min_clearance_m >= m.clearance.safety_margin_m, m.clearance
    assert res.planned_curvature_ratio <= 1.0 + 1e-6
    assert m.road.time_outside_s == 0.0, m.road


def test_no_abort_when_nothing_comes() -> None:
    res = Simulation(parse_scenario(QUIET), load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.completed and "lane_change_abort" not in kinds, kinds
