"""Issue 15 in closed loop: road blocks on the real built-in maps with the default car end in a
completed mission or, when the goal really is unreachable, promptly in outcome
``unreachable`` (exit 3 from ``ssti-plan run``, the leg and the excluded points in run.json
and on stderr); never by the time limit. The scenario schema has no jitter, so each case
is run with its obstacles at three offsets along the lane (the file's and two others)."""

from __future__ import annotations

import json

import pytest

from ssti_plan.cli import main
from ssti_plan.sim.scenario import load_scenario
from tests.cim.scenario_runs import SCENARIOS, run_scenario

# scenario file: (outcome, obstacle offsets along the lane [m], the file's first, the
# longest acceptable time to resolve [s]: from the start to the "unreachable" event, or from
# the first sign of the blockage to the reroute)
CASES = {
    "block_closure_unreachable": ("unreachable", (60.0, 45.0, 80.0), 60.0),
    "block_ucfe_dead_end": ("unreachable", (8.0, 5.0, 12.0), 60.0),
    "block_after_exit": ("completed", (6.0, 4.0, 9.0), 60.0),
    # (at 20 m it completes too, with one 0.04 m2 road-edge violation rejoining 24.2 after
    # the K-turn: turnaround quality, issue 15.2, not the escalation)
    "block_ucfe_closure": ("completed", (30.0, 38.0, 45.0), 60.0),
    "cim_k_turn": ("completed", (40.0, 30.0, 55.0), 60.0),
}


def _run(name: str, offset: float):
    scenario, _ = load_scenario(SCENARIOS / f"{name}.yaml")
    return run_scenario(name, shift_m=offset - scenario.traffic[0].offset_m)


def _first(res, *kinds: str) -> float | None:
    return next((e.t_s for e in res.events if e.kind in kinds), None)


@pytest.mark.parametrize(("name", "k"), [(n, k) for n in CASES for k in range(3)])
def test_blockage_ends_in_completed_or_unreachable(name, k):
    outcome, offsets, resolve_s = CASES[name]
    scenario, res = _run(name, offsets[k])
    limit = scenario.end.time_limit_s
    assert res.outcome == outcome, (res.outcome, [(e.t_s, e.kind, e.detail)
                                                  for e in res.events][-8:])
    assert res.collisions == 0
    assert res.outcome != "time_limit" and res.sim_time_s < limit
    if outcome == "unreachable":
        t = _first(res, "unreachable")
        assert t is not None and t <= resolve_s and res.sim_time_s < 0.5 * limit
        assert res.unreachable is not None and res.unreachable["excluded"]
        assert res.unreachable["checkpoint"] == scenario.mission[0]
        assert not res.completed and res.events[-1].kind == "end"
    else:
        assert res.completed and res.road_violations == 0
        t0 = _first(res, "blocked", "back_up")
        t1 = _first(res, "reroute")
        assert t0 is not None and t1 is not None and t1 - t0 <= resolve_s
        assert _first(res, "unreachable") is None


@pytest.mark.parametrize("name", ["block_closure_unreachable", "block_ucfe_dead_end"])
def test_run_exits_3_naming_the_leg_and_the_excluded_points(name, tmp_path, capsys):
    code = main(["run", str(SCENARIOS / f"{name}.yaml"), "--out", str(tmp_path), "--json"])
    cap = capsys.readouterr()
    assert code == 3
    doc = json.loads(cap.out)
    assert doc["outcome"] == "unreachable" and doc["expectations_met"] is True
    u = doc["unreachable"]
    assert u["excluded"] and u["leg"] == 0 and u["to_id"]
    assert doc["error"]["code"] == 3 and doc["error"]["type"] == "no_route"
    assert "unreachable" in cap.err and u["excluded"][0] in cap.err and u["to_id"] in cap.err
    saved = json.loads((tmp_path / "run.json").read_text("utf-8"))
    # run.json keeps the simulator's names (from / to / t); --json prints the shared ones
    assert saved["outcome"] == "unreachable"
    assert (saved["unreachable"]["to"], saved["unreachable"]["excluded"]) == (u["to_id"],
                                                                              u["excluded"])
    assert doc["sim_time_s"] < 0.5 * 300.0
    # run.png lists every event of the timeline, the blockage and the unreachable end in an
    # inset, and marks the excluded points
    fig = json.loads((tmp_path / "run.png.json").read_text("utf-8"))
    drawn = {(e["t_s"], e["kind"]): e for e in fig["events"]}
    for e in doc["events"]:
        if not e["kind"].endswith("_done"):
            assert (e["t_s"], e["kind"]) in drawn, e
    insets = {i["label"]: i for i in fig["insets"]}
    end = next(e for e in fig["events"] if e["kind"] == "unreachable")
    assert end["inset"] in insets and end["index"] in insets[end["inset"]]["events_shown"]
    ids = {p["id"] for p in fig["excluded"]}
    assert ids and ids <= {w for x in u["excluded"] for w in x.replace("-", " ").split()}


def test_completed_run_still_exits_0_with_outcome_completed(tmp_path, capsys):
    code = main(["run", str(SCENARIOS / "block_after_exit.yaml"), "--out", str(tmp_path),
                 "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0 and doc["outcome"] == "completed" and doc["unreachable"] is None
