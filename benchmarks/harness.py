"""The benchmark harness: discovery, timing, statistics, reports.

A benchmark module is any ``benchmarks/bench_*.py`` that defines::

    def cases(quick: bool) -> list[Case]: ...

Each :class:`Case` is either a callable the harness times (``fn``), or a ``measure``
callable that returns its own list of per-sample durations (for benchmarks such as
"200 warm solves along a moving initial state" where each solve is one sample). A case
may name a ``baseline`` case of the same module: the report then shows the ratio
``median_s / baseline.median_s``. ``extra`` returns additional JSON fields after the
run (e.g. ``real_time_factor``), and ``check`` asserts correctness before timing (a
benchmark that times a wrong answer is worthless).

Timing is ``time.perf_counter``. Timing never decides a test's pass or fail.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import pkgutil
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"

LIBRARIES = (
    "numpy",
    "scipy",
    "networkx",
    "shapely",
    "pyproj",
    "casadi",
    "osqp",
    "ruckig",
    "fcl",
    "pydantic",
)


@dataclass(frozen=True)
class Case:
    """One benchmark.

    name: the benchmark's name in reports and on the command line.
    fn: the timed call (one sample = one call), or None when ``measure`` is given.
    measure: ``measure(n) -> list[float]`` returns n per-sample durations in seconds.
    baseline: the name of another case in the same module to compare with.
    repeats / quick_repeats: samples in full and ``--quick`` mode.
    warmup: untimed calls of ``fn`` before timing.
    check: called once before timing; raises AssertionError if the result is wrong.
    extra: called once after timing; returns extra JSON fields for the record.
    goal_s: the issue's goal for the median, shown in the report (never asserted).
    """

    name: str
    fn: Callable[[], object] | None = None
    measure: Callable[[int], Sequence[float]] | None = None
    baseline: str | None = None
    repeats: int = 50
    quick_repeats: int = 3
    warmup: int = 2
    check: Callable[[], None] | None = None
    extra: Callable[[], dict[str, Any]] | None = None
    goal_s: float | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if (self.fn is None) == (self.measure is None):
            raise ValueError(f"benchmark {self.name!r}: give exactly one of fn or measure")


@dataclass(frozen=True)
class Record:
    """The statistics of one benchmark run (JSON-serialisable)."""

    name: str
    module: str
    n: int
    median_s: float
    p99_s: float
    min_s: float
    mean_s: float
    baseline: dict[str, Any] | None = None
    ratio: float | None = None
    goal_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        extra = d.pop("extra")
        d.update(extra)
        return d


def percentile(samples: Sequence[float], q: float) -> float:
    """Linear-interpolated percentile, q in [0, 100]."""
    if not samples:
        raise ValueError("no samples")
    xs = sorted(samples)
    if len(xs) == 1:
        return xs[0]
    pos = (len(xs) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def discover() -> dict[str, Any]:
    """Import every ``benchmarks/bench_*.py`` module; returns {module name: module}."""
    import benchmarks

    mods: dict[str, Any] = {}
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda i: i.name):
        if info.name.startswith("bench_"):
            mods[info.name] = importlib.import_module(f"benchmarks.{info.name}")
    return mods


def _samples(case: Case, quick: bool) -> list[float]:
    n = case.quick_repeats if quick else case.repeats
    if case.measure is not None:
        out = [float(x) for x in case.measure(n)]
        if not out:
            raise RuntimeError(f"benchmark {case.name!r}: measure returned no samples")
        return out
    assert case.fn is not None
    for _ in range(0 if quick else case.warmup):
        case.fn()
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        case.fn()
        out.append(time.perf_counter() - t0)
    return out


def run_case(case: Case, module: str, quick: bool) -> Record:
    if case.check is not None:
        case.check()
    xs = _samples(case, quick)
    extra = dict(case.extra()) if case.extra is not None else {}
    return Record(
        name=case.name,
        module=module,
        n=len(xs),
        median_s=statistics.median(xs),
        p99_s=percentile(xs, 99.0),
        min_s=min(xs),
        mean_s=statistics.fmean(xs),
        goal_s=case.goal_s,
        extra=extra,
    )


def library_versions() -> dict[str, str]:
    from importlib import metadata

    dists = {"fcl": "python-fcl"}
    out = {}
    for lib in LIBRARIES:
        try:
            out[lib] = metadata.version(dists.get(lib, lib))
        except metadata.PackageNotFoundError:
            out[lib] = "not installed"
    return out


def environment() -> dict[str, Any]:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "libraries": library_versions(),
    }


def select(
    mods: dict[str, Any], names: Iterable[str], quick: bool
) -> list[tuple[str, Case, list[Case]]]:
    """(module, case, all cases of that module) for every case matching ``names``.

    A name selects a benchmark by its case name or a whole module (with or without
    the ``bench_`` prefix). No names: everything.
    """
    wanted = set(names)
    out = []
    found: set[str] = set()
    for mod_name, mod in mods.items():
        cases = list(mod.cases(quick))
        short = mod_name.removeprefix("bench_")
        for case in cases:
            keys = {case.name, mod_name, short}
            if not wanted or keys & wanted:
                out.append((mod_name, case, cases))
                found |= keys & wanted
    missing = wanted - found
    if missing:
        known = sorted({c.name for m in mods.values() for c in m.cases(quick)})
        raise KeyError(f"unknown benchmark(s) {sorted(missing)}; known: {known}")
    return out


def run(
    names: Iterable[str] = (),
    quick: bool = False,
    log: Callable[[str], None] = lambda s: print(s, file=sys.stderr),
    on_case: Callable[[int, int, str], None] | None = None,
) -> dict[str, Any]:
    """Run the selected benchmarks; returns the JSON report (also written to disk).
    ``on_case(done, total, name)`` is called after each case (baselines included)."""
    mods = discover()
    chosen = select(mods, names, quick)
    n_total = len({c.name for _, c, _ in chosen} | {c.baseline for _, c, _ in chosen
                                                     if c.baseline is not None})
    records: dict[str, Record] = {}
    order: list[str] = []
    for mod_name, case, siblings in chosen:
        # the baseline must run in the same process and run, even if not selected
        todo = []
        if case.baseline is not None and case.baseline not in records:
            base = next((c for c in siblings if c.name == case.baseline), None)
            if base is None:
                raise KeyError(f"benchmark {case.name!r}: baseline {case.baseline!r} not in {mod_name}")
            todo.append(base)
        if case.name not in records:
            todo.append(case)
        for c in todo:
            log(f"bench: {c.name} ({'quick' if quick else 'full'}) ...")
            rec = run_case(c, mod_name, quick)
            records[c.name] = rec
            order.append(c.name)
            if on_case is not None:
                on_case(len(records), n_total, c.name)
            log(f"bench: {c.name}: median {rec.median_s * 1e3:.3f} ms, p99 {rec.p99_s * 1e3:.3f} ms, n={rec.n}")
    # attach baselines and ratios
    final = []
    by_name = {c.name: c for _, c, _ in chosen}
    for name in order:
        rec = records[name]
        case = by_name.get(name)
        if case is not None and case.baseline is not None:
            base = records[case.baseline]
            rec = dataclasses.replace(
                rec,
                baseline={"name": base.name, "median_s": base.median_s},
                ratio=rec.median_s / base.median_s if base.median_s > 0 else None,
            )
        final.append(rec)
    report = {
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "quick": quick,
        "environment": environment(),
        "benchmarks": [r.to_json() for r in final],
    }
    write(report)
    return report


def markdown(report: dict[str, Any]) -> str:
    env = report["environment"]
    libs = ", ".join(f"{k} {v}" for k, v in env["libraries"].items())
    lines = [
        f"# Benchmarks ({'quick' if report['quick'] else 'full'}) {report['created_utc']}",
        "",
        f"{env['cpu']} ({env['cpu_count']} cores), Python {env['python']}, {env['platform']}",
        "",
        f"Libraries: {libs}",
        "",
        "| benchmark | n | median | p99 | min | goal | baseline | ratio | other |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def ms(x: float | None) -> str:
        return "-" if x is None else f"{x * 1e3:.3f} ms"

    for b in report["benchmarks"]:
        base = b.get("baseline")
        lines.append(
            f"| {b['name']} | {b['n']} | {ms(b['median_s'])} | {ms(b['p99_s'])} | {ms(b['min_s'])} "
            f"| {ms(b.get('goal_s'))} | {base['name'] + ' ' + ms(base['median_s']) if base else '-'} "
            f"| {'-' if b.get('ratio') is None else format(b['ratio'], '.2f')} "
            f"| {_others(b)} |"
        )
    return "\n".join(lines) + "\n"


_STANDARD = {"name", "module", "n", "median_s", "p99_s", "min_s", "mean_s", "baseline",
             "ratio", "goal_s"}


def _others(b: dict[str, Any]) -> str:
    """A benchmark's extra fields (e.g. real_time_factor) for the Markdown table."""
    parts = []
    for k, v in b.items():
        if k in _STANDARD or isinstance(v, (dict, list)):
            continue
        parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
    return ", ".join(parts) if parts else "-"


def write(report: dict[str, Any], directory: Path = RESULTS_DIR) -> tuple[Path, Path]:
    directory.mkdir(parents=True, exist_ok=True)
    stamp = report["created_utc"].replace(":", "").replace("-", "")
    jpath = directory / f"bench-{stamp}.json"
    mpath = directory / f"bench-{stamp}.md"
    jpath.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    mpath.write_text(markdown(report), encoding="utf-8")
    (directory / "latest.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    (directory / "latest.md").write_text(markdown(report), encoding="utf-8")
    return jpath, mpath
