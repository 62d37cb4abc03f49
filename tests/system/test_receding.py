"""The receding-horizon lane change in the loop (ssti_plan/behaviors/receding.py,
behaviors/runs.patch_run): the NMPC re-solved every deliberative tick from the car's state,
checked, and handed to the controller; what the car drives stays within 0.3 m of what was
checked. Failure paths: a rejected or failed tick changes nothing (the car drives the last
checked run), and the prediction-error metric reports a car that strays."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import ssti_plan.behaviors.receding as receding_mod
from maneuvers import VehicleParams
from maneuvers.trajectory import Trajectory as ManeuverTrajectory
from ssti_plan.behaviors.receding import RecedingLaneChange, RecedingStats
from ssti_plan.behaviors.runs import make_run, patch_run
from ssti_plan.drive_plan import Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.path import ReferencePath

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cim"))
from scenario_runs import jitter_m, run_scenario  # noqa: E402


def _straight_run(length_m: float = 300.0) -> object:
    path = ReferencePath.from_points(np.array([[0.0, 0.0], [length_m, 0.0]]), ds_m=0.5)
    marks = (Mark(0.0, "lane_change", "a->b", 40.0, "left", 40.0),
             Mark(150.0, "stop_sign", "x"), Mark(250.0, "checkpoint", "1"))
    lanes = ((0.0, 40.0, None), (40.0, length_m, "b"))
    return make_run(path, Gear.DRIVE, 12.0, 2.0, marks, lanes)


def _prefix(x0: float, y0: float, length_m: float = 30.0, bend_m: float = 0.3) -> ReferencePath:
    """A path from (x0, y0) that drifts ``bend_m`` sideways and straightens out."""
    xs = np.linspace(x0, x0 + length_m, 61)
    u = (xs - x0) / length_m
    ys = y0 + bend_m * (10 * u**3 - 15 * u**4 + 6 * u**5)
    return ReferencePath.from_points(np.column_stack([xs, ys]), ds_m=0.5)


def test_patch_run_keeps_the_stations_behind_the_car_and_the_marks_in_order() -> None:
    run = _straight_run()
    pre = _prefix(20.0, 0.02)
    new = patch_run(run, 20.0, pre, np.full(len(pre.s_m), 5.0))
    assert new is not None
    # behind the car: the same stations and points
    assert new.path.project(10.0, 0.0).s_m == pytest.approx(10.0, abs=0.05)
    # ahead: the prefix, then back on the old path; the end is the old end
    assert new.path.sample(35.0)[1] == pytest.approx(_prefix(20.0, 0.02).sample(15.0)[1],
                                                     abs=0.02)
    assert (new.path.x_m[-1], new.path.y_m[-1]) == pytest.approx((300.0, 0.0), abs=1e-6)
    assert [m.kind for m in new.marks] == [m.kind for m in run.marks]
    # a mark beyond the join keeps its place on the ground (within the join's stretch)
    xs, ys = new.path.sample(new.marks[1].s_m)[:2]
    assert (xs, ys) == pytest.approx((150.0, 0.0), abs=0.3)
    # the prefix's speed plan caps the speed on the prefix, not beyond
    on = (new.path.s_m > 21.0) & (new.path.s_m < 49.0)
    assert np.all(new.v_cap_mps[on] <= 5.0 + 1e-9)
    assert np.max(new.v_cap_mps[new.path.s_m > 120.0]) == pytest.approx(12.0)


def test_patch_run_repeated_every_tick_keeps_the_sampling_bounded() -> None:
    # the join resampled at the slice's first spacing: 800 000 samples after three ticks
    run = _straight_run()
    s = 5.0
    for _ in range(60):
        x, y = run.path.sample(s)[:2]
        new = patch_run(run, s, _prefix(x, y + 0.01, 25.0, 0.05), None)
        assert new is not None
        run = new
        s += 1.2
    assert len(run.path.s_m) < 1.5 * 300.0 / 0.5
    assert run.path.length_m == pytest.approx(300.0, abs=1.0)


def test_patch_run_refuses_a_prefix_that_ends_at_the_run_end() -> None:
    run = _straight_run(60.0)
    assert patch_run(run, 40.0, _prefix(40.0, 0.0, 19.5), None) is None


def test_the_prediction_error_is_the_distance_to_the_checked_plan_at_the_same_time() -> None:
    rec = RecedingLaneChange.__new__(RecedingLaneChange)
    rec.stats = RecedingStats()
    t = np.linspace(10.0, 15.0, 51)
    rec._checked = ManeuverTrajectory(t, 5.0 * (t - 10.0), np.zeros(51), np.zeros(51),
                                      np.full(51, 5.0), np.zeros(51), np.zeros(51),
                                      np.ones(51, dtype=int))
    ego = EgoState(12.0, 10.0 + 0.4, 0.3, 0.0, 5.0, 0.0, 0.0, Gear.DRIVE)
    err = rec._record_prediction_error(ego)
    assert err == pytest.approx(0.5)  # 0.4 along, 0.3 across
    assert rec.stats.max_prediction_error_m == pytest.approx(0.5)
    # outside the checked horizon nothing is recorded
    assert rec._record_prediction_error(EgoState(16.0, 0, 0, 0, 0, 0, 0, Gear.DRIVE)) is None


@pytest.mark.parametrize("name,seed", [("cim_static_lane_change", 0),
                                       ("cim_static_lane_change", 1),
                                       ("cim_pass", 0), ("cim_pass", 2),
                                       ("cim_ucfe_pass", 0)])
def test_lane_changes_are_re_solved_every_tick_and_driven_as_checked(name: str,
                                                                    seed: int) -> None:
    _, res = run_scenario(name, shift_m=jitter_m(seed, 6.0), seed=seed)
    assert res.completed and res.collisions == 0 and res.expectations_met, \
        res.expectation_failures
    rec = res.to_json()["receding"]
    # every tick of a change after its release: re-solved, checked and handed over
    assert rec["ticks"] >= 20 and rec["rti"] >= 0.9 * rec["ticks"]
    assert rec["applied"] + rec["rejected"] + rec["failed"] + rec["not_applied"] == rec["ticks"]
    # not applied: ticks where the route leaves the lanes of the change within the horizon
    # (the car drives the released run there); rejected or failed: at most one tick in ten
    assert rec["applied"] >= 0.7 * rec["ticks"]
    assert rec["rejected"] + rec["failed"] <= 0.1 * rec["ticks"]
    assert rec["max_prediction_error_m"] <= 0.3
    assert res.safety_interventions == 0


def test_a_rejected_tick_is_never_released(monkeypatch) -> None:
    # every receding trajectory fails the feasibility check: none reaches the controller,
    # and the car drives the released (checked) lane change to the end
    monkeypatch.setattr(receding_mod, "check_feasibility",
                        lambda *a, **k: [SimpleNamespace(message="forced for the test")])
    _, res = run_scenario("cim_static_lane_change")
    rec = res.to_json()["receding"]
    assert rec["ticks"] > 0 and rec["rejected"] == rec["ticks"] and rec["applied"] == 0
    assert res.completed and res.collisions == 0


def test_without_receding_solves_nothing_is_counted(monkeypatch) -> None:
    from ssti_plan.behaviors import lane_change as lc_mod

    init = lc_mod.LaneChangeBehavior.__init__

    def no_receding(self, *a, **k):
        k["receding"] = False
        init(self, *a, **k)

    monkeypatch.setattr(lc_mod.LaneChangeBehavior, "__init__", no_receding)
    _, res = run_scenario("cim_static_lane_change")
    assert res.completed and res.to_json()["receding"]["ticks"] == 0


def test_settling_ends_the_receding_solves() -> None:
    rec = RecedingLaneChange(VehicleParams(), checks=None)
    assert rec.refine(EgoState(0, 0, 0, 0, 0, 0, 0, Gear.DRIVE), (), None, 0.0) is None
    assert math.isfinite(rec.stats.max_prediction_error_m)


def test_the_config_builds_the_default_receding_nmpc_and_can_turn_it_off() -> None:
    from ssti_plan.behaviors.receding import RECEDING_NMPC_CONFIG
    from ssti_plan.config import adapters, load_config

    cfg = load_config(None, None).config
    assert adapters.receding_lane_change_config(cfg) == RECEDING_NMPC_CONFIG
    off = load_config(None, {"lane_change": {"receding": False}}).config
    assert adapters.receding_lane_change_config(off) is None


def test_the_sweep_summary_counts_the_receding_ticks_and_flags_runs_over_0_3_m() -> None:
    from ssti_plan.sim.sweep import RunRecord, receding_summary

    def rec(name: str, receding: dict) -> RunRecord:
        return RunRecord(name=name, seed=1, map="m", kind="k", expect="complete",
                         outcome="completed", cls="completed", as_expected=True, reason="",
                         scenario="", receding=receding)

    out = receding_summary([
        rec("a", {"ticks": 10, "applied": 9, "rejected": 1, "max_prediction_error_m": 0.12}),
        rec("b", {"ticks": 5, "applied": 5, "max_prediction_error_m": 0.41}),
        rec("c", {}),
    ])
    assert out["ticks"] == 15 and out["applied"] == 14 and out["rejected"] == 1
    assert out["max_prediction_error_m"] == pytest.approx(0.41)
    assert out["runs_over_0_3_m"] == 1 and out["runs_with_ticks"] == 2


def test_each_thread_has_its_own_receding_planner() -> None:
    # two drives at once (two service simulations, one thread each) must not share a warm start
    import threading

    from ssti_plan.behaviors.receding import RECEDING_NMPC_CONFIG, thread_planner

    veh = VehicleParams()
    here = thread_planner(veh, RECEDING_NMPC_CONFIG)
    assert thread_planner(veh, RECEDING_NMPC_CONFIG) is here
    other: list = []
    t = threading.Thread(target=lambda: other.append(thread_planner(veh, RECEDING_NMPC_CONFIG)))
    t.start()
    t.join()
    assert other and other[0] is not here
