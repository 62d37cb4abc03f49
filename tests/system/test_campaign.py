"""The scenario campaign benchmark (issue 16.5, benchmarks/campaign.py): a handful of runs give
one JSON document whose counts add up, a resumed campaign runs nothing again, and the report
counts what fails (a collision, a strict violation)."""

from __future__ import annotations

import json

import pytest

from benchmarks import campaign as C
from ssti_plan.sim import sweep as S
from tests.system.test_sweep_strict import _metrics, _rec


def _adds_up(f: dict) -> None:
    assert sum(f["classes"].values()) == f["runs"]
    assert sum(f["rates"].values()) == pytest.approx(1.0 if f["runs"] else 0.0, abs=1e-3)
    assert set(f["strict_checks"]) == set(S.STRICT_CHECKS)


def test_a_quick_campaign(tmp_path, capsys) -> None:
    argv = ["--n", "3", "--seed", "5", "--maps", "darpa_sample", "--kinds",
            "mission,slow_mover", "--out", str(tmp_path / "c"), "--json"]
    code = C.main(argv)
    doc = json.loads(capsys.readouterr().out)  # one JSON document on stdout
    assert code in (0, 1)
    assert {"n", "seed", "summary", "by_map_kind", "throughput", "failed", "strict_failed",
            "versions"} <= set(doc)
    s, t = doc["summary"], doc["throughput"]
    assert s["runs"] == 3 and doc["n"] == 3
    _adds_up(s)
    for f in doc["by_map_kind"].values():
        _adds_up(f)
    assert sum(f["runs"] for f in doc["by_map_kind"].values()) == 3
    assert all(g.startswith("darpa_sample/") for g in doc["by_map_kind"])
    assert sum(f["collisions"] for f in doc["by_map_kind"].values()) == s["collisions"]
    assert t["executed"] == 3 and t["resumed"] == 0 and t["runs_per_minute"] > 0
    assert t["wall_s_median"] <= t["wall_s_p99"]
    assert "numpy" in doc["versions"]["libraries"] and "ray" in doc["versions"]["libraries"]
    assert code == (1 if doc["failed"] or doc["strict_failed"] else 0)
    out = tmp_path / "c"
    for f in ("latest.json", "latest.md", "report.md", "summary.json"):
        assert (out / f).is_file()
    assert len(list((out / "scenarios").glob("*.yaml"))) == 3
    # resumed: nothing runs again, the figures are the same
    C.main(argv)
    again = json.loads(capsys.readouterr().out)
    assert again["throughput"]["executed"] == 0 and again["throughput"]["resumed"] == 3
    assert again["throughput"]["runs_per_minute"] is None
    assert again["summary"] == s


def test_the_report_counts_a_collision_and_a_strict_violation() -> None:
    clean = _rec("clean", _metrics())
    crash = _rec("crash", _metrics(), map_="ucfe", kind="slow_mover", cls="collision")
    crash.collisions, crash.as_expected = 2, False
    close = _rec("close", _metrics(**{"clearance.time_below_margin_s": 0.4,
                                      "clearance.margin_violations": 1}))
    doc = C.campaign_report([clean, crash, close], [clean, crash, close], 60.0, "inline", 1)
    s = doc["summary"]
    _adds_up(s)
    assert s["classes"]["collision"] == 1 and s["rates"]["collision"] == pytest.approx(1 / 3,
                                                                                      abs=1e-3)
    assert s["collisions"] == 2 and s["collision_runs"] == 1 and s["not_as_expected"] == 1
    assert s["violations_per_hour"] == pytest.approx(2 / (3 * 360.0 / 3600.0), abs=1e-3)
    assert s["clearance_violation_runs"] == 1 and s["strict_runs"] == 1
    assert s["margin_violations"] == 1 and s["below_margin_s"] == pytest.approx(0.4)
    assert doc["by_map_kind"]["ucfe/slow_mover"]["rates"]["collision"] == 1.0
    assert doc["by_map_kind"]["darpa_sample/mission"]["collisions"] == 0
    assert any(f.startswith("crash: collision") for f in doc["failed"])
    assert doc["strict_failed"] == ["close: clearance"]
    assert doc["throughput"]["runs_per_minute"] == 3.0
    md = C.table(doc)
    assert "| ucfe/slow_mover | 1 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 100.0 |" in md
    # a clean campaign: all zero
    ok = C.campaign_report([clean], [clean], 10.0, "inline", 1)["summary"]
    assert ok["collisions"] == 0 and ok["rates"]["collision"] == 0 and ok["strict_runs"] == 0
