"""Issue 15: the lane-change livelock in Stanford's two-lane traffic circle. A car parked in the
circle's route lane 4.1: the ego changes out into 4.2, drives past, and the change back, planned
in the Frenet frame of 4.2 where it curves into its end, fails the NMPC's feasibility check
(a position jump) at every attempt. It used to be a safe stop and the same solve from the same
standing pose every second, rejected hundreds of times until the time limit. Now a failed
change never stops the car in a live lane: it drives on in 4.2 and retries; after three
failures the change is given up and the rest of the mission is planned from the car's pose
(through 12.2 and the route's own lane change), so the mission completes. Runs on the shared
corpus (skipped without it), at three seeds and positions of the parked car."""

from __future__ import annotations

import pytest

from tests.cim.scenario_runs import jitter_m, run_scenario
from tests.routing.shared_maps import SHARED_RNDF, shared_map

MAP = "stanford_shoreline_trafficcircle_8.rndf"
MDF = "stanford_shoreline_trafficcircle_8.mdf"

SCENARIO = """\
name: stanford-circle-return-livelock
map: {rndf}
mission: {mdf}
traffic:
  - {{kind: static, id: parked, waypoint: 4.1.4, offset_m: 5, length_m: 4.5, width_m: 1.8}}
end: {{time_limit_s: 200}}
expect:
  completed: true
  outcome: completed
  events_in_order: [lane_change, checkpoint, finish]
  events_absent: [collision]
  max_collisions: 0
  max_road_violations: 0
"""


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_change_back_that_cannot_be_planned_does_not_stop_the_car(seed, tmp_path):
    shared_map(MAP)  # skips cleanly without the shared corpus
    path = tmp_path / "circle.yaml"
    path.write_text(SCENARIO.format(rndf=SHARED_RNDF / MAP, mdf=SHARED_RNDF / MDF), "utf-8")
    _, res = run_scenario(path, shift_m=jitter_m(seed, 3.0), seed=seed)
    assert res.expectations_met, res.expectation_failures
    assert res.completed and res.collisions == 0 and res.road_violations == 0
    kinds = [e.kind for e in res.events]
    # a few failed solves while driving on, never a stop-and-retry loop
    assert kinds.count("lane_change_failed") + kinds.count("safe_stop") <= 6, kinds
    assert res.sim_time_s < 150.0
