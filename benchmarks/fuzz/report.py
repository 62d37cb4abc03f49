"""The campaign (mutated and generated inputs through the pool), its reproducers, its report
(JSON and Markdown) and its command line."""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from benchmarks import harness
from benchmarks.fuzz.generated import GENERATORS, generated_inputs
from benchmarks.fuzz.inputs import (
    DEFAULT_N,
    DEFAULT_TIME_LIMIT_S,
    OUTCOMES,
    REPO,
    RESULTS_DIR,
    FuzzInput,
    Sources,
    load_sources,
)
from benchmarks.fuzz.mutate import mutated_inputs
from benchmarks.fuzz.pipeline import Probe, pipeline, rel_path
from benchmarks.fuzz.pool import run_inputs


# ---- the campaign and its report ------------------------------------------------------------
def save_reproducer(run_dir: Path, inp: FuzzInput, res: dict[str, Any]) -> str:
    sig = _signature(res)
    d = run_dir / hashlib.sha1(sig.encode()).hexdigest()[:10]
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    if inp.rndf is not None:
        (d / f"{inp.id}.rndf").write_text(inp.rndf, encoding="utf-8", errors="surrogatepass")
        paths.append(d / f"{inp.id}.rndf")
    if inp.mdf is not None:
        (d / f"{inp.id}.mdf").write_text(inp.mdf, encoding="utf-8", errors="surrogatepass")
        paths.append(d / f"{inp.id}.mdf")
    (d / "signature.txt").write_text(sig + "\n", encoding="utf-8")
    fuzzed = d / f"{inp.id}.{inp.target}"
    return rel_path(str(fuzzed if fuzzed in paths else paths[0]))


def _signature(res: dict[str, Any]) -> str:
    if res["outcome"] == "HANG":
        return f"HANG in stage {res.get('stage', '?')} ({res.get('family', '?')})"
    where = res.get("where", "-")  # file:function:line -> file:function (one bug, any line)
    return f"{res['error']} at {where.rsplit(':', 1)[0] if where.count(':') >= 2 else where}"


def _stats(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {"median_s": 0.0, "p99_s": 0.0, "max_s": 0.0, "mean_s": 0.0}
    return {"median_s": statistics.median(xs), "p99_s": harness.percentile(xs, 99.0),
            "max_s": max(xs), "mean_s": statistics.fmean(xs)}


def campaign(n: int = DEFAULT_N, seed: int = 0, time_limit_s: float = DEFAULT_TIME_LIMIT_S,
             workers: int = 2, per_kind: int | None = None, corpus: bool = True,
             stage: Callable[[FuzzInput, Probe], str] = pipeline,
             log: Callable[[str], None] = lambda s: print(s, file=sys.stderr),
             results_dir: Path = RESULTS_DIR) -> dict[str, Any]:
    """Run ``n`` mutated inputs plus the generated maps; returns the JSON report."""
    t_start = time.perf_counter()
    _preload()
    src = load_sources(corpus, log)
    for note in src.notes:
        log(f"fuzz: {note}")
    if per_kind is None:
        per_kind = 1 if n <= 500 else max(4, min(40, n // 500))
    n_gen = per_kind * len(GENERATORS)
    log(f"fuzz: {n} mutations of {len(src.rndf)} RNDFs and {len(src.mdf)} MDFs, "
        f"{n_gen} generated maps ({len(GENERATORS)} kinds), seed {seed}, "
        f"time limit {time_limit_s:g} s, {workers} workers")
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    run_dir = results_dir / f"run-{stamp}-s{seed}"
    total = n + n_gen
    counter: Counter[str] = Counter()
    progress = {"done": 0, "last": time.perf_counter()}
    failures: list[dict[str, Any]] = []

    def on_result(inp: FuzzInput, res: dict[str, Any]) -> None:
        res["family"], res["kind"], res["ops"] = inp.family, inp.kind, list(inp.ops)
        counter[res["outcome"]] += 1
        progress["done"] += 1
        if res["outcome"] in ("FAILURE", "HANG"):
            res["reproducer"] = save_reproducer(run_dir, inp, res)
            failures.append(res)
            log(f"fuzz: {res['outcome']} {inp.id} ({inp.family} {inp.kind}) "
                f"{res.get('error')} at {res.get('where')} [{res.get('stage')}] "
                f"-> {res['reproducer']}")
        now = time.perf_counter()
        if now - progress["last"] > 10.0 or progress["done"] == total:
            el = now - t_start
            rate = progress["done"] / el if el > 0 else 0.0
            eta = (total - progress["done"]) / rate if rate > 0 else float("inf")
            log(f"fuzz: {progress['done']}/{total} ({rate:.1f}/s, eta {eta:.0f} s) "
                + ", ".join(f"{k} {counter[k]}" for k in OUTCOMES if counter[k]))
            progress["last"] = now

    def inputs() -> Iterator[FuzzInput]:
        # the generated maps first (the expensive ones start early), then the mutations
        yield from generated_inputs(per_kind, seed)
        yield from mutated_inputs(src, n, seed)

    results = run_inputs(inputs(), stage, workers=workers, time_limit_s=time_limit_s,
                         on_result=on_result)
    wall = time.perf_counter() - t_start
    return _report(results, failures, wall, n, n_gen, seed, time_limit_s, workers, src,
                   run_dir)


def _report(results: list[tuple[FuzzInput, dict[str, Any]]], failures: list[dict[str, Any]],
            wall: float, n: int, n_gen: int, seed: int, time_limit_s: float, workers: int,
            src: Sources, run_dir: Path) -> dict[str, Any]:
    by_family: dict[str, Counter[str]] = defaultdict(Counter)
    typed: Counter[str] = Counter()
    stage_reached: Counter[str] = Counter()
    times: dict[str, list[float]] = defaultdict(list)
    gen_kinds: dict[str, Counter[str]] = defaultdict(Counter)
    for inp, res in results:
        by_family[inp.family][res["outcome"]] += 1
        times[inp.family].append(res["elapsed_s"])
        if res["outcome"] == "typed":
            typed[f"{res['error']} ({res['stage']})"] += 1
        if res["outcome"] == "accepted":
            stage_reached["fully processed"] += 1
        if inp.family == "generated":
            gen_kinds[inp.kind][res["outcome"]] += 1
    all_times = [t for xs in times.values() for t in xs]
    bugs: dict[str, dict[str, Any]] = {}
    for f in failures:
        sig = _signature(f)
        b = bugs.setdefault(sig, {"signature": sig, "outcome": f["outcome"],
                                  "error": f["error"], "where": f.get("where"),
                                  "last_frame": f.get("last_frame"), "stage": f.get("stage"),
                                  "count": 0, "families": Counter(), "example": f["id"],
                                  "message": f.get("message", ""),
                                  "reproducer": f.get("reproducer")})
        b["count"] += 1
        b["families"][f"{f['family']}:{f['kind'] if f['family'] == 'generated' else 'x'}"] += 1
    bug_list = sorted(bugs.values(), key=lambda b: -b["count"])
    for b in bug_list:
        b["families"] = dict(b["families"])
    totals = Counter()
    for c in by_family.values():
        totals.update(c)
    return {
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "seed": seed, "n_mutated": n, "n_generated": n_gen, "time_limit_s": time_limit_s,
        "workers": workers, "wall_s": wall,
        "throughput_per_s": len(results) / wall if wall > 0 else 0.0,
        "sources": {"rndf": len(src.rndf), "mdf": len(src.mdf), "notes": src.notes},
        "environment": harness.environment(),
        "outcomes": {k: totals.get(k, 0) for k in OUTCOMES},
        "by_family": {f: {k: c.get(k, 0) for k in OUTCOMES} for f, c in sorted(by_family.items())},
        "generated_kinds": {k: {o: c.get(o, 0) for o in OUTCOMES}
                            for k, c in sorted(gen_kinds.items())},
        "typed_errors": dict(typed.most_common()),
        "time": {"all": _stats(all_times), **{f: _stats(xs) for f, xs in sorted(times.items())}},
        "bugs": bug_list,
        "failures": failures,
        "results_dir": rel_path(str(run_dir)),
        "ok": totals.get("FAILURE", 0) == 0 and totals.get("HANG", 0) == 0,
    }


def _preload() -> None:
    """Import the pipeline in the parent, so forked workers start warm."""
    import rndf  # noqa: F401
    import ssti_plan.api  # noqa: F401
    import ssti_plan.behaviors.navigator  # noqa: F401
    import ssti_plan.drive_plan  # noqa: F401
    import ssti_plan.nodes.vehicle_controller  # noqa: F401
    import ssti_plan.pipeline  # noqa: F401


def markdown(rep: dict[str, Any]) -> str:
    env = rep["environment"]
    libs = ", ".join(f"{k} {v}" for k, v in env["libraries"].items())
    lines = [f"# Fuzz campaign {rep['created_utc']} (seed {rep['seed']})", "",
             f"{env['cpu']} ({env['cpu_count']} cores), Python {env['python']}; {libs}", "",
             f"{rep['n_mutated']} mutated + {rep['n_generated']} generated inputs in "
             f"{rep['wall_s']:.1f} s ({rep['throughput_per_s']:.1f} inputs/s, "
             f"{rep['workers']} workers, time limit {rep['time_limit_s']:g} s)", "",
             "| family | " + " | ".join(OUTCOMES) + " | median | p99 | max |",
             "|---|" + "---|" * (len(OUTCOMES) + 3)]
    for fam, c in rep["by_family"].items():
        t = rep["time"][fam]
        lines.append(f"| {fam} | " + " | ".join(str(c[k]) for k in OUTCOMES)
                     + f" | {t['median_s'] * 1e3:.1f} ms | {t['p99_s'] * 1e3:.1f} ms "
                     f"| {t['max_s']:.2f} s |")
    t = rep["time"]["all"]
    lines.append("| **all** | " + " | ".join(f"**{rep['outcomes'][k]}**" for k in OUTCOMES)
                 + f" | {t['median_s'] * 1e3:.1f} ms | {t['p99_s'] * 1e3:.1f} ms "
                 f"| {t['max_s']:.2f} s |")
    if rep["generated_kinds"]:
        lines += ["", "| generated kind | " + " | ".join(OUTCOMES) + " |",
                  "|---|" + "---|" * len(OUTCOMES)]
        for k, c in rep["generated_kinds"].items():
            lines.append(f"| {k} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    if rep["typed_errors"]:
        lines += ["", "Typed rejections (error (stage)): "
                  + ", ".join(f"{k} {v}" for k, v in rep["typed_errors"].items())]
    lines += ["", f"## Distinct bugs ({len(rep['bugs'])}, "
              f"{rep['outcomes']['FAILURE']} FAILURE, {rep['outcomes']['HANG']} HANG)", ""]
    if rep["bugs"]:
        lines += ["| # | count | error | raised at (project frame) | last frame | stage "
                  "| example |", "|---|---|---|---|---|---|---|"]
        for i, b in enumerate(rep["bugs"], 1):
            lines.append(f"| {i} | {b['count']} | {b['error']} | {b['where']} "
                         f"| {b['last_frame']} | {b['stage']} | {b['reproducer']} |")
    lines += ["", f"Reproducers: {rep['results_dir']}/"]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks fuzz", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=DEFAULT_N, help="mutated inputs (default %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time-limit-s", type=float, default=DEFAULT_TIME_LIMIT_S,
                   help="per-input limit; over it = HANG (default %(default)s)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--per-kind", type=int, default=None,
                   help="generated maps per generator kind (default: from --n)")
    p.add_argument("--no-corpus", action="store_true", help="embedded DARPA files only")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    args = p.parse_args(argv)
    if args.n < 0 or args.time_limit_s <= 0 or args.workers < 1:
        p.error("--n >= 0, --time-limit-s > 0, --workers >= 1")
    rep = campaign(args.n, args.seed, args.time_limit_s, args.workers, args.per_kind,
                   corpus=not args.no_corpus)
    run_dir = REPO / rep["results_dir"]
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "report.json").write_text(json.dumps(rep, indent=2) + "\n", encoding="utf-8")
    (run_dir / "report.md").write_text(markdown(rep), encoding="utf-8")
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    (RESULTS_DIR / "latest.json").write_text(json.dumps(rep, indent=2) + "\n", encoding="utf-8")
    (RESULTS_DIR / "latest.md").write_text(markdown(rep), encoding="utf-8")
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(markdown(rep), end="")
    return 0 if rep["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
