"""Debris that appears inside the span of a route lane change (surprise seed 9006).

DARPA sample: the route from 6.2.1 changes from 6.2.5 into 6.1.6, 60 m of road, because
6.1's waypoints lie far apart. The MLR's groups used to stop at 6.2.5 and start again at
6.1.6, so that span lay in no group: a 1 m box appearing on 6.2 there, 22 m ahead of the car,
left the car standing behind it between the lanes for 557 s, the CIM blind. Now both lanes'
stretches of the group before the change go on to where the next group begins: the CIM sees
the box, changes lanes around it and the mission goes on. Positions and sizes vary."""

from __future__ import annotations

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIO = """\
name: lane-change-span-debris
description: a box falls on 6.2 in the span of the route's change 6.2.5 -> 6.1.6
map: darpa_sample
seed: {seed}
start: {{waypoint: 6.2.1}}
mission: [7]
end: {{time_limit_s: 200, stop_after_checkpoints: 1}}
traffic:
  - {{kind: static, id: debris, waypoint: 6.2.5, offset_m: {offset}, lateral_m: {lateral},
     length_m: {length}, width_m: 1.5, appear_within_m: 22.0}}
"""


@pytest.mark.parametrize("seed,offset,lateral,length", [
    (0, 23.5, -0.3, 1.0), (2, 33.0, 0.2, 2.0)])
def test_debris_in_the_span_of_a_route_lane_change_is_gone_around(
        seed: int, offset: float, lateral: float, length: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, offset=offset, lateral=lateral,
                                        length=length))
    res = Simulation(sc, load_config().config).run()
    assert res.completed, res.events
    assert res.collisions == 0 and res.road_violations == 0, res.events
    m = res.metrics
    assert m is not None
    assert m.clearance.min_clearance_m >= m.clearance.safety_margin_m, m.clearance
