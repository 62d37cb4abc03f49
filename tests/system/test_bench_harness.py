"""The benchmark harness: statistics, selection, baselines and report shape."""

from __future__ import annotations

import json
import subprocess
import sys
import types

import pytest

from benchmarks import harness
from benchmarks.harness import Case


def test_percentile_known_values() -> None:
    xs = [float(i) for i in range(1, 101)]  # 1..100
    assert harness.percentile(xs, 50) == pytest.approx(50.5)
    assert harness.percentile(xs, 99) == pytest.approx(99.01)
    assert harness.percentile([3.0], 99) == 3.0
    with pytest.raises(ValueError):
        harness.percentile([], 50)


def test_case_needs_exactly_one_of_fn_or_measure() -> None:
    with pytest.raises(ValueError, match="exactly one"):
        Case(name="x")
    with pytest.raises(ValueError, match="exactly one"):
        Case(name="x", fn=lambda: None, measure=lambda n: [0.0] * n)


def test_measure_samples_and_stats() -> None:
    rec = harness.run_case(Case(name="m", measure=lambda n: [0.001 * (i + 1) for i in range(n)],
                                repeats=10), "bench_fake", quick=False)
    assert rec.n == 10
    assert rec.min_s == pytest.approx(0.001)
    assert rec.median_s == pytest.approx(0.0055)


def test_check_runs_before_timing_and_fails_loudly() -> None:
    def bad() -> None:
        raise AssertionError("wrong answer")

    with pytest.raises(AssertionError, match="wrong answer"):
        harness.run_case(Case(name="c", fn=lambda: None, check=bad), "bench_fake", quick=True)


def _fake_modules() -> dict[str, types.ModuleType]:
    mod = types.ModuleType("bench_fake")

    def cases(quick: bool) -> list[Case]:
        return [
            Case(name="slow_ref", measure=lambda n: [0.004] * n),
            Case(name="fast", measure=lambda n: [0.001] * n, baseline="slow_ref",
                 extra=lambda: {"real_time_factor": 42.0}),
        ]

    mod.cases = cases  # type: ignore[attr-defined]
    return {"bench_fake": mod}


def test_select_by_case_and_module_and_unknown() -> None:
    mods = _fake_modules()
    assert [c.name for _, c, _ in harness.select(mods, ["fast"], True)] == ["fast"]
    assert len(harness.select(mods, ["fake"], True)) == 2
    with pytest.raises(KeyError, match="nope"):
        harness.select(mods, ["nope"], True)


def test_run_attaches_baseline_ratio(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    monkeypatch.setattr(harness, "discover", _fake_modules)
    monkeypatch.setattr(harness, "RESULTS_DIR", tmp_path)
    monkeypatch.setattr(harness, "write", lambda report, directory=tmp_path: (None, None))
    done: list[tuple[int, int, str]] = []
    report = harness.run(["fast"], quick=True, log=lambda s: None,
                         on_case=lambda *a: done.append(a))
    names = [b["name"] for b in report["benchmarks"]]
    assert names == ["slow_ref", "fast"]  # the baseline runs in the same run
    assert done == [(1, 2, "slow_ref"), (2, 2, "fast")]  # progress counts the baseline
    fast = report["benchmarks"][1]
    assert fast["baseline"] == {"name": "slow_ref", "median_s": pytest.approx(0.004)}
    assert fast["ratio"] == pytest.approx(0.25)
    assert fast["real_time_factor"] == 42.0
    for key in ("name", "median_s", "p99_s", "n"):
        assert key in fast
    env = report["environment"]
    assert "numpy" in env["libraries"] and env["python"]
    md = harness.markdown(report)
    assert "| fast |" in md and "0.25" in md


def test_cli_json_with_progress(monkeypatch: pytest.MonkeyPatch, tmp_path,
                                capsys: pytest.CaptureFixture[str]) -> None:
    """``--json --progress``: one JSON document on stdout, the bar on stderr only."""
    from benchmarks.cli import main

    monkeypatch.setattr(harness, "discover", _fake_modules)
    monkeypatch.setattr(harness, "write", lambda report, directory=tmp_path: (None, None))
    assert main(["fast", "--quick", "--json", "--progress"]) == 0
    out, err = capsys.readouterr()
    assert [b["name"] for b in json.loads(out)["benchmarks"]] == ["slow_ref", "fast"]
    assert "2/2" in err and "bench:" in err and "%|" not in out
    assert main(["fast", "--quick", "--json"]) == 0
    out, err = capsys.readouterr()
    json.loads(out)
    assert "%|" not in err and "bench: fast" in err  # the case lines stay, no bar


def test_cli_unknown_benchmark_exit_2() -> None:
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "no_such_bench", "--quick"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "unknown benchmark" in proc.stderr
    assert proc.stdout == ""


def test_cli_list_json_clean() -> None:
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--list"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    rows = [line.split("\t") for line in proc.stdout.splitlines()]
    assert ["closed_loop_default", "bench_closed_loop"] in [r[:2] for r in rows]
    assert all(len(r) == 3 for r in rows)


def test_quick_suite_smoke_json() -> None:
    """``--quick`` is the smoke mode: real benchmark modules run end to end and report."""
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--quick", "--json", "parse",
                           "controllers", "closed_loop"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)  # stdout holds exactly the report
    names = {b["name"] for b in report["benchmarks"]}
    assert {"acc_qp", "speed_profile", "closed_loop_default", "parse_sample"} <= names
    for b in report["benchmarks"]:
        assert b["n"] >= 1 and b["median_s"] > 0 and b["p99_s"] >= b["min_s"]
        if b.get("baseline"):
            assert b["ratio"] == pytest.approx(b["median_s"] / b["baseline"]["median_s"])
    closed = next(b for b in report["benchmarks"] if b["name"] == "closed_loop_default")
    assert closed["real_time_factor"] > 0
    assert "bench:" in proc.stderr  # progress goes to stderr
