"""The fuzz campaign (benchmarks/fuzz/, issue 14) in CI: a few hundred inputs through
parse -> lane graph -> route -> drive plan with 0 FAILURE and 0 HANG; the classifier itself
(a crashing stage is a FAILURE, a sleeping one a HANG); the saved regression cases."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

import rndf
from benchmarks import fuzz
from benchmarks.fuzz.pipeline import check_parse_error

CASES = Path(__file__).resolve().parent / "cases"


def _inputs(k: int) -> list[fuzz.FuzzInput]:
    return list(fuzz.generated_inputs(1, 0))[:k]


def crash(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    probe.stage = "crash"
    return str(1 / 0)


def sleep(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    time.sleep(60)
    return "accepted"


def die(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    os._exit(3)


def lineless_parse_error(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    check_parse_error(rndf.ParseError("no line here", file="x"), inp.filename)
    return "accepted"


def typed(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    from ssti_plan.api import PlannerError

    raise PlannerError("bad", "map")


def ok(inp: fuzz.FuzzInput, probe: fuzz.Probe) -> str:
    return "accepted"


def test_crashing_stage_is_failure() -> None:
    out = fuzz.run_inputs(_inputs(3), crash, workers=2, time_limit_s=20)
    assert len(out) == 3
    for _, res in out:
        assert res["outcome"] == "FAILURE"
        assert res["error"] == "ZeroDivisionError"
        assert res["stage"] == "crash"
        assert res["last_frame"].endswith(f"test_fuzz.py:crash:{crash.__code__.co_firstlineno + 2}")


def test_sleeping_stage_is_hang_and_the_worker_is_replaced() -> None:
    t0 = time.perf_counter()
    out = fuzz.run_inputs(_inputs(2), sleep, workers=1, time_limit_s=1.0)
    assert [r["outcome"] for _, r in out] == ["HANG", "HANG"]
    assert time.perf_counter() - t0 < 20


def test_dead_worker_lineless_parse_error_and_typed_errors() -> None:
    (_, r1), = fuzz.run_inputs(_inputs(1), die, workers=1, time_limit_s=20)
    assert r1["outcome"] == "FAILURE" and r1["error"].startswith("WorkerDied")
    (_, r2), = fuzz.run_inputs(_inputs(1), lineless_parse_error, workers=1, time_limit_s=20)
    assert r2["outcome"] == "FAILURE" and r2["error"] == "Violation"
    (_, r3), = fuzz.run_inputs(_inputs(1), typed, workers=1, time_limit_s=20)
    assert r3["outcome"] == "typed" and r3["error"] == "PlannerError"
    (_, r4), = fuzz.run_inputs(_inputs(1), ok, workers=1, time_limit_s=20)
    assert r4["outcome"] == "accepted"


def test_report_counts_failures(tmp_path: Path) -> None:
    rep = fuzz.campaign(n=4, per_kind=0, corpus=False, stage=crash, log=lambda s: None,
                        results_dir=tmp_path)
    assert rep["outcomes"]["FAILURE"] == 4 and not rep["ok"]
    assert len(rep["bugs"]) == 1 and rep["bugs"][0]["count"] == 4
    assert all((fuzz.REPO / f["reproducer"]).is_file() or Path(f["reproducer"]).is_file()
               for f in rep["failures"])
    assert "ZeroDivisionError" in fuzz.markdown(rep)


def test_inputs_are_seeded() -> None:
    src = fuzz.load_sources(corpus=False, log=lambda s: None)
    a = [i.rndf or "" for i in fuzz.mutated_inputs(src, 20, 7)]
    b = [i.rndf or "" for i in fuzz.mutated_inputs(src, 20, 7)]
    c = [i.rndf or "" for i in fuzz.mutated_inputs(src, 20, 8)]
    assert a == b and a != c
    kinds = {i.kind for i in fuzz.generated_inputs(1, 0)}
    assert kinds == set(fuzz.GENERATORS)


def test_campaign_finds_no_failure_and_no_hang(tmp_path: Path) -> None:
    """A few hundred inputs (every generator kind once, mutations of the embedded and the
    corpus files): 0 FAILURE, 0 HANG."""
    t0 = time.perf_counter()
    rep = fuzz.campaign(n=250, seed=1, per_kind=1, time_limit_s=10.0, workers=2,
                        log=lambda s: None, results_dir=tmp_path)
    bugs = "\n".join(f"{b['count']}x {b['error']} at {b['where']} [{b['stage']}] "
                     f"e.g. {b['example']} ({b['families']})" for b in rep["bugs"])
    assert rep["outcomes"]["FAILURE"] == 0 and rep["outcomes"]["HANG"] == 0, bugs
    assert time.perf_counter() - t0 < 120


@pytest.mark.parametrize("case", sorted(p.name for p in CASES.glob("*.rndf")))
def test_regression_case(case: str) -> None:
    """Each saved minimal reproducer (tests/fuzz/cases/NAME.rndf, with NAME.mdf when the
    mission matters) goes through the pipeline without a FAILURE or HANG."""
    rpath = CASES / case
    mpath = rpath.with_suffix(".mdf")
    inp = fuzz.FuzzInput(rpath.stem, "case", rpath.stem, "rndf",
                         rpath.read_text(encoding="utf-8"),
                         mpath.read_text(encoding="utf-8") if mpath.is_file() else None)
    (_, res), = fuzz.run_inputs([inp], fuzz.pipeline, workers=1, time_limit_s=10)
    assert res["outcome"] not in ("FAILURE", "HANG"), (
        f"{res['outcome']} {res.get('error')} at {res.get('where')} [{res.get('stage')}]: "
        f"{res.get('message', '')}")


def _allocate(inp, probe) -> str:
    """A stage that allocates the number of MiB named in the input's id."""
    block = bytearray(int(inp.id) << 20)
    return str(len(block))


def test_the_memory_limit_is_a_budget_beyond_what_the_worker_inherits() -> None:
    """A forked worker inherits its parent's address space (a pytest worker that has run the
    service and Ray tests maps GBs): the limit is a budget on top of it, so 64 MiB passes
    and a 512 MiB blow-up is a MemoryError FAILURE, whatever the parent had mapped (a fixed
    3 GB address-space cap made an ordinary long-lane plan fail in CI)."""
    from benchmarks.fuzz.inputs import FuzzInput
    from benchmarks.fuzz.pool import run_inputs

    ballast = bytearray(300 << 20)  # the parent maps more than the whole budget
    inputs = [FuzzInput(str(mib), "generated", "alloc", "rndf", "") for mib in (64, 512)]
    out = {inp.id: res for inp, res in run_inputs(inputs, _allocate, workers=1,
                                                  time_limit_s=30.0, memory_limit=256 << 20)}
    assert len(ballast) > 0
    assert out["64"]["outcome"] == "accepted", out["64"]
    assert out["512"]["outcome"] == "FAILURE" and out["512"]["error"] == "MemoryError", out
