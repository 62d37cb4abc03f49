"""A scenario that starts on a lane's first waypoint with nothing behind it: the rear axle at
the waypoint puts the rear overhang past the lane's end, and every such run began with a
road violation at t = 0.1 s (found by the web map's drives from 1.1.1). The start moves
forward along the lane until the footprint is on the road, and says so in its event; a start
in the middle of a lane does not move."""

from __future__ import annotations

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import START_SLACK_M, Simulation

SCENARIO = """\
name: start-{wp}
map: darpa_sample
mission: [1]
start: {{waypoint: {wp}}}
end: {{time_limit_s: 12}}
"""


@pytest.mark.parametrize("wp,moves", [
    ("1.1.1", True),    # lane 1.1 begins at the map's edge
    ("1.2.1", False),   # the road behind 1.2.1 is drivable: no move
    ("1.1.2", False),   # mid-lane
])
def test_a_start_at_a_lanes_first_waypoint_stands_on_the_road(wp: str, moves: bool) -> None:
    sim = Simulation(parse_scenario(SCENARIO.format(wp=wp)), load_config().config)
    overhang = sim.vehicle.rear_overhang_m
    if moves:
        assert 0.5 * overhang < sim.start_moved_m <= overhang + START_SLACK_M
    else:
        assert sim.start_moved_m == 0.0
    res = sim.run()
    assert res.road_violations == 0, [e for e in res.events if e.kind == "road_violation"]
    start = res.events[0]
    assert start.kind == "start" and (("moved" in start.detail) is moves), start
