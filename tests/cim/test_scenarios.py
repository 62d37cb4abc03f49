"""The issue's CIM scenarios in closed loop (scenario files ssti_plan/scenarios/cim_*.yaml,
on the DARPA sample map and the UC final-event map): each must produce its sequence of
events, reach its end state, with zero collisions and road-edge violations and the driven
curvature within 1 / R_min (the CIM's own runs, planned, too).

Each run takes a few seconds; the slower ones are marked ``slow`` only by their size, all run
here (the whole file is about a minute of CPU)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssti_plan.config import load_config
from ssti_plan.plotting.sidecar_check import sidecar_problems
from ssti_plan.plotting.style import read_sidecar
from ssti_plan.sim.record import write_outputs
from ssti_plan.sim.scenario import load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"

CASES = {
    # name: (the CIM behaviour kinds that must appear in the trace, expected end)
    "cim_route_lane_change": ((), "finish"),
    "cim_static_lane_change": (("change_lane",), "finish"),
    "cim_pass": (("pass",), "finish"),
    "cim_follow_no_room": (("follow",), "finish"),
    "cim_abort_pass": (("pass", "abort_pass"), "finish"),
    "cim_k_turn": (("stop", "back_up", "k_turn"), "finish"),
    "cim_u_turn": (("stop", "back_up", "u_turn"), "finish"),
    "cim_wait_oncoming": (("wait", "k_turn"), "finish"),
    "cim_backup_finds_lane": (("back_up", "change_lane"), "finish"),
    "cim_ucfe_static_lane_change": (("change_lane",), "finish"),
    "cim_ucfe_pass": (("pass",), "finish"),
    "cim_ucfe_k_turn": (("back_up", "k_turn"), "finish"),
    "cim_gap_pass_fast_rear": (("follow", "pass"), "finish"),
    "cim_turn_hold_oncoming": (("k_turn", "wait"), "finish"),  # the hold is a wait
}


INSET_KINDS = {"blocked", "back_up", "k_turn", "u_turn", "reroute", "pass", "abort_pass",
               "lane_change", "wait", "follow"}
"""Events that must each be drawn in a zoomed inset of run.png."""


def test_every_cim_scenario_file_is_checked():
    files = {p.stem for p in SCENARIOS.glob("cim_*.yaml")}
    assert files == set(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_cim_scenario(name, tmp_path):
    scenario, base = load_scenario(SCENARIOS / f"{name}.yaml")
    cfg = load_config(None, dict(scenario.config) or None).config
    res = Simulation(scenario, cfg, base).run()
    kinds, end = CASES[name]
    assert res.expectations_met, res.expectation_failures
    assert res.collisions == 0 and res.road_violations == 0
    assert res.max_curvature_ratio <= 1.0 + 1e-6
    assert res.cim_curvature_ratio <= 1.0 + 1e-6
    assert res.events[-1].kind == end and res.completed
    for k in kinds:
        assert k in res.behaviors, f"{name}: behaviour {k!r} never in the trace"
    # the figures show every event of the timeline: run.png lists each (a CIM event inside
    # its inset, turnarounds with footprints), traces.png has a line at each CIM event
    paths = write_outputs(res, tmp_path, title=scenario.name)
    run_doc, traces_doc = read_sidecar(paths["run.png"]), read_sidecar(paths["traces.png"])
    assert sidecar_problems(res, run_doc, traces_doc) == []
    cim_kinds = {e["kind"] for e in run_doc["events"] if e["cim"]}
    assert cim_kinds and run_doc["insets"], f"{name}: no CIM event drawn"
    # the CIM events (listed here, not taken from the plotting style) each in an inset
    for e in run_doc["events"]:
        if e["kind"] in INSET_KINDS:
            assert e["inset"] is not None, f"{name}: {e['kind']} at {e['t_s']} s has no inset"
    assert run_doc["title"].startswith(scenario.name)
