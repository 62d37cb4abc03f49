"""A plan that ends without a follow-up is not a place to wait for ever (found by a seeded
batch of the shipped scenarios): with a LIDAR seed that makes it happen (2 until the speed
controller previewed the powertrain lag, 7 since) the CIM starts a pass on a young track of
the lead (1.2 m/s, really 2.5 m/s) and aborts it, the lane change into 6.1 completes and the
plan, not final, ends there. The car stood still until the time limit; now, after
RESUME_AFTER_S with nothing to do, the rest of the mission is planned from its pose."""

from __future__ import annotations

from pathlib import Path

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


def test_an_aborted_pass_that_ends_in_the_passing_lane_resumes_the_mission() -> None:
    sc, base = load_scenario(SCENARIOS / "cim_follow_no_room.yaml")
    sc = sc.model_copy(update={"seed": 7})
    res = Simulation(sc, load_config(None, dict(sc.config) or None).config, base).run()
    kinds = [e.kind for e in res.events]
    assert "abort_pass" in kinds and "resume" in kinds
    assert res.completed and res.outcome == "completed"
    assert res.collisions == 0 and res.road_violations == 0
