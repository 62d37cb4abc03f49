"""Sweeps (issue 16): every outcome class is reachable and fails what it must, a sweep is
resumable, and ``ssti-plan sweep --json`` prints one document with a record per run; the Ray
engine runs a handful of runs on a local Ray."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from ssti_plan.cli import main
from ssti_plan.sim import sweep as S


def _trace(points: list[tuple[float, float, float]]) -> np.ndarray:
    rows = np.zeros((len(points), 10))
    rows[:, :3] = np.array(points)
    return rows


def _res(**kw):
    moving = _trace([(t, t * 2.0, 0.0) for t in np.arange(0.0, 100.0, 0.5)])
    base = dict(collisions=0, road_violations=0, outcome="completed", completed=True,
                unreachable=None, events=[], sim_time_s=100.0, trace=moving)
    base.update(kw)
    return SimpleNamespace(**base)


def test_longest_still_window_closed_form() -> None:
    # drive 0-10 s, stand 10-70 s (60 s), drive on
    pts = [(t, (t if t < 10 else 10.0 if t < 70 else 10.0 + (t - 70)), 0.0)
           for t in np.arange(0.0, 100.0, 0.5)]
    assert S.longest_still_s(_trace(pts), 1.0) == pytest.approx(60.5, abs=0.6)
    assert S.longest_still_s(_trace([(t, 3 * t, 0.0) for t in range(50)]), 1.0) <= 1.0


def test_classes_fail_what_they_must() -> None:
    p = S.SweepParams(stuck_s=45.0, stuck_move_m=1.0)
    assert S.classify(_res(), "completed", p)[:2] == ("completed", True)
    assert S.classify(_res(), "unreachable", p)[:2] == ("completed", False)
    assert S.classify(_res(collisions=1), "completed", p)[0] == "collision"
    viol = _res(road_violations=2,
                events=[SimpleNamespace(kind="road_violation", where="(1, 2)", detail="x")])
    assert S.classify(viol, "completed", p)[0] == "violation"
    still = _trace([(t, 1.0, 0.0) for t in np.arange(0.0, 100.0, 0.5)])
    stuck = _res(outcome="time_limit", completed=False, trace=still,
                 events=[SimpleNamespace(kind="wait", detail="for ever", where="")])
    cls, ok, why, s = S.classify(stuck, "completed", p)
    assert (cls, ok) == ("stuck", False) and "no progress" in why and s > 45.0
    assert S.classify(_res(outcome="time_limit", completed=False), "completed", p)[0] \
        == "time_limit"
    u = _res(outcome="unreachable", completed=False, unreachable={"reason": "r"})
    assert S.classify(u, "unreachable", p)[:2] == ("unreachable", True)
    assert S.classify(u, "completed", p)[:2] == ("unreachable", False)


def test_a_broken_scenario_is_an_exception_record(tmp_path) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("name: bad\nmap: darpa_sample\nmission: [99999]\n")
    rec = S.run_scenario(str(f), {"name": "bad"})
    assert rec.cls == "exception" and rec.failed and "99999" in rec.reason


def test_sweep_json_and_resume(tmp_path, capsys) -> None:
    out = tmp_path / "sw"
    argv = ["sweep", "--n", "2", "--seed", "11", "--maps", "darpa_sample", "--kinds",
            "mission", "--engine", "inline", "--out", str(out), "--json"]
    code = main(argv)
    doc = json.loads(capsys.readouterr().out)  # one JSON document on stdout
    assert code in (0, 5) and len(doc["records"]) == 2 and doc["engine"] == "inline"
    for r in doc["records"]:
        assert {"seed", "map", "kind", "outcome", "cls", "reason", "metrics",
                "scenario"} <= set(r)
        assert r["kind"] == "mission" and r["seed"] in (11, 12)
    assert (out / "report.md").is_file() and (out / "sweep.png").is_file()
    first = {r["name"]: r["wall_time_s"] for r in doc["records"]}
    # resumed: nothing runs again (the records come back from runs/); with --progress the
    # bar counts them on stderr and stdout is still one JSON document
    main([*argv, "--progress"])
    out, err = capsys.readouterr()
    again = json.loads(out)
    assert {r["name"]: r["wall_time_s"] for r in again["records"]} == first
    assert "2/2 [" in err and "%|" not in out
    assert code == (5 if doc["summary"]["failed"] else 0)


def test_bad_arguments(capsys) -> None:
    assert main(["sweep", "--maps", "atlantis", "--json"]) == 2
    assert json.loads(capsys.readouterr().out)["error"]["field"] == "--maps"
    assert main(["sweep", "--kinds", "teleport"]) == 2


def test_ray_engine_with_a_handful_of_runs(tmp_path) -> None:
    pytest.importorskip("ray", reason="Ray is the 'distributed' extra")
    jobs = S.generated_jobs(tmp_path, 3, 21, ["darpa_sample"], ["mission", "lane_block"])
    seen = []
    recs, engine = S.execute(jobs, tmp_path, workers=2, engine="ray",
                             on_record=lambda r, k, n: seen.append((r.name, k, n)))
    assert engine == "ray" and len(recs) == 3 and len(seen) == 3
    assert [r.name for r in recs] == [j.name for j in jobs]
    assert all(math.isfinite(r.sim_time_s) and r.cls in S.CLASSES for r in recs)
