"""The run figures' sidecars (ssti_plan/plotting/run.py, traces.py, sidecar_check.py): what run.png and traces.png draw
of a run, and the check that fails when a figure leaves something out."""

from __future__ import annotations

import copy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ssti_plan.config import load_config
from ssti_plan.messages import Event
from ssti_plan.plotting.run_content import find_insets, place_events
from ssti_plan.plotting.sidecar_check import sidecar_problems
from ssti_plan.plotting.style import read_sidecar, sidecar_path
from ssti_plan.sim.record import write_outputs
from ssti_plan.sim.scenario import load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


@pytest.fixture(scope="module")
def k_turn(tmp_path_factory):
    scenario, base = load_scenario(SCENARIOS / "cim_k_turn.yaml")
    res = Simulation(scenario, load_config(None, dict(scenario.config) or None).config,
                     base).run()
    out = tmp_path_factory.mktemp("kturn")
    paths = write_outputs(res, out, gif=True, title=scenario.name)
    return res, paths


def test_k_turn_figures(k_turn) -> None:
    res, paths = k_turn
    run_doc, traces_doc = read_sidecar(paths["run.png"]), read_sidecar(paths["traces.png"])
    assert sidecar_problems(res, run_doc, traces_doc) == []
    # the blockage, back-up and reroute in one inset, the K-turn alone in its own
    block, turn = run_doc["insets"]
    assert block["kinds"] == ["blocked", "back_up", "reroute"] and turn["kinds"] == ["k_turn"]
    assert block["obstacles"] == ["barrier"]
    # the K-turn's footprints in both gears, its inset tighter than the blockage's
    assert {f["gear"] for f in turn["footprints"]} == {"drive", "reverse"}
    assert turn["extent_m"][1] - turn["extent_m"][0] < block["extent_m"][1] - block["extent_m"][0]
    assert turn["t_start_s"] < 26.3 < turn["t_end_s"] < 49.3 + 2.0
    assert [p["id"] for p in run_doc["excluded"]] == ["4.1.6"]
    (ob,) = run_doc["obstacles"]
    assert ob["id"] == "barrier" and not ob["moving"]
    assert run_doc["legend"]["outside_map"] and "k_turn" in run_doc["legend"]["entries"]
    assert {x["kind"] for x in traces_doc["event_lines"]} == {
        "blocked", "back_up", "k_turn", "reroute"}
    # the lead gap and TTC from the obstacle log agree with the strict metrics' clearance and
    # TTC (the barrier is dead ahead, so the gap along the heading is the clearance)
    lead = traces_doc["lead"]
    assert lead["shown"]
    assert lead["min_gap_m"] == pytest.approx(res.metrics.clearance.min_clearance_m, abs=0.3)
    assert lead["min_ttc_s"] == pytest.approx(res.metrics.clearance.min_ttc_s, abs=0.5)
    gif = read_sidecar(paths["run.gif"])
    assert len(gif["frames"]) == 120 and any(f["gear"] == "reverse" for f in gif["frames"])
    assert any("barrier" in f["obstacles"] for f in gif["frames"])
    assert paths["run.gif"].stat().st_size > 0 and sidecar_path(paths["run.gif"]).is_file()


def test_check_fails_when_the_figure_leaves_something_out(k_turn) -> None:
    """Bad input to the check: sidecars with an event, an inset, footprints, an obstacle, an
    excluded point or an event line taken away each give their problem."""
    res, paths = k_turn
    run_doc, traces_doc = read_sidecar(paths["run.png"]), read_sidecar(paths["traces.png"])

    def broken(fn):
        doc = copy.deepcopy(run_doc)
        fn(doc)
        return sidecar_problems(res, doc)

    k = next(i for i, e in enumerate(run_doc["events"]) if e["kind"] == "k_turn")
    assert broken(lambda d: d["events"].pop(k)) == [
        f"event k_turn at {run_doc['events'][k]['t_s']:.1f} s not in run.png"]
    assert any("has no inset" in p for p in broken(lambda d: d["insets"].clear()))
    moved = broken(lambda d: d["insets"][1].update(extent_m=[0.0, 1.0, 0.0, 1.0]))
    assert moved == ["CIM event k_turn at 26.3 s not shown in inset B"]
    assert "inset B of k_turn has no footprints" in broken(
        lambda d: d["insets"][1].update(footprints=[]))
    assert broken(lambda d: d["obstacles"].clear()) == ["obstacle barrier not in run.png"]
    assert broken(lambda d: d["excluded"].clear()) == ["excluded point 4.1.6 not in run.png"]
    lines = copy.deepcopy(traces_doc)
    lines["event_lines"] = [x for x in lines["event_lines"] if x["kind"] != "reroute"]
    assert [p for p in sidecar_problems(res, run_doc, lines) if "traces" in p] == [
        "CIM event reroute at 49.3 s has no line in traces.png"]


def _fake(events: list[Event]) -> SimpleNamespace:
    """A run that drove east along y = 0 at 10 m/s for 100 s (trace rows t, x, y, yaw, v,
    steer, accel, gear, behaviour, lat err)."""
    t = np.arange(0.0, 100.0, 0.5)
    tr = np.column_stack([t, 10 * t, 0 * t, 0 * t, 0 * t + 10, 0 * t, 0 * t, 0 * t + 1,
                          0 * t, 0 * t])
    return SimpleNamespace(trace=tr, events=events, obstacles=[])


def test_insets_group_events_by_place() -> None:
    ev = [Event(10.0, "blocked", "a"), Event(12.0, "back_up", "a"),   # x 100, 120: together
          Event(50.0, "reroute", "b"),                                # x 500: alone
          Event(51.0, "gear", "b")]                                   # not a CIM event
    res = _fake(ev)
    placed = place_events(res)
    assert [(e.kind, e.x_m) for e in placed] == [("blocked", 100.0), ("back_up", 120.0),
                                                  ("reroute", 500.0), ("gear", 510.0)]
    insets = find_insets(res, placed)
    assert [i.events for i in insets] == [(0, 1), (2,)]
    a, b = insets
    assert a.contains(100.0, 0.0) and a.contains(120.0, 0.0) and not a.contains(500.0, 0.0)
    assert b.contains(500.0, 0.0) and b.x_max_m - b.x_min_m >= 36.0
    # more places than insets: the groups widen until they fit
    many = _fake([Event(float(k * 9), "pass", "x") for k in range(10)])
    assert len(find_insets(many, place_events(many), max_insets=3)) <= 3
    assert find_insets(_fake(ev[3:]), place_events(_fake(ev[3:]))) == []
