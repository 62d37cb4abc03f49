"""Gap acceptance before the route's own lane changes (issue 15.4: before *every* lane change).
DARPA sample segment 6: from 6.1.3 the route changes into 6.2 at once, while a car drives up
6.2 from behind at 4 m/s. The change used to start at t = 0, before the tracker had seen
anything, and cut in 0.4 m in front of it. Now the change waits for the first tracks, then
for the gap: the car stands in 6.1 until the mover has passed and changes in behind it.
Three seeds move the mover along 6.2."""

from __future__ import annotations

import pytest

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIO = """\
name: route-change-gap
map: darpa_sample
mission: [6]
start: {{waypoint: 6.1.3}}
seed: {seed}
traffic:
  - {{kind: mover, id: coming, start: 6.2.2, start_offset_m: {offset}, via: [6.2.13],
     speed: [{{t_s: 0.0, v_mps: {speed}}}], at_end: leave}}
end: {{time_limit_s: 40, stop_after_checkpoints: 1}}
"""


@pytest.mark.parametrize("seed,offset,speed", [(0, 0.0, 4.0), (1, 6.0, 5.0), (2, 12.0, 3.5)])
def test_the_route_change_waits_for_the_gap(seed: int, offset: float, speed: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, offset=offset, speed=speed))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert "gap_wait" in kinds and res.collisions == 0
    m = res.metrics
    assert m is not None
    # the configured safety margin holds over the whole run (the later pass's change back in
    # front of the slow car comes within 0.96 m of it with the model's lane-change length)
    assert m.clearance.min_clearance_m >= m.clearance.safety_margin_m, m.clearance
    assert m.clearance.time_below_margin_s == 0.0, m.clearance
    assert m.clearance.max_cut_in_decel_mps2 <= 2.0, m.clearance  # cim.max_cut_in_decel_mps2
