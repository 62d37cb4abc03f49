"""A back-up stays on the ego's lane (found by the randomized campaign, seed 13): a barrier a
few metres into DARPA sample lane 4.1, just after the right turn from 1.2.6. Every lane is
blocked; the CIM backed up 13 m, which from 4.1.1 reversed straight across the intersection
and off the road (a road violation, 6 m from any lane). The back-up is now bounded by the lane
behind the car; here there is none to speak of, so the car does not back up, and since
4.1.2 is the only way to checkpoint 1 the run ends promptly as unreachable."""

from __future__ import annotations

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIO = """\
name: backup-room-after-turn
map: darpa_sample
mission: [1]
start: {{waypoint: 1.2.4}}
seed: {seed}
traffic:
  - {{kind: static, id: barrier, waypoint: 4.1.1, offset_m: {offset}, length_m: 1.0,
     width_m: 3.0}}
end: {{time_limit_s: 300}}
"""


@pytest.mark.parametrize("seed,offset", [(0, 4.7), (1, 3.5), (2, 6.5)])
def test_no_back_up_across_the_intersection_behind(seed: int, offset: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, offset=offset))
    res = Simulation(sc, load_config().config).run()
    assert res.outcome == "unreachable"
    assert res.road_violations == 0 and res.collisions == 0
    assert res.metrics.road.no_lane_s <= 0.5  # never reversed out of the lanes
    assert res.sim_time_s < 150.0
