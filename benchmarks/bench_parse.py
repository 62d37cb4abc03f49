"""RNDF parsing and geometry benchmarks.

``parse_victorville``: parse + derived geometry (centrelines, headings, lengths, lane polygons,
same-direction/opposing relations) of the largest real file, cornell_victorville_1.2.rndf
(54,031 lines, 9,055 waypoints, 232 lanes) from the shared corpus; goal <= 150 ms. Its baseline
is the parse alone (``parse_victorville_nogeometry``), so the ratio is the cost of geometry.
Also informative: the tokenizer alone, geometry alone, the writer, and DARPA's sample map.
Without the shared corpus only the built-in sample cases run.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import rndf
from benchmarks.harness import Case
from rndf import network_geometry
from rndf.builtin import builtin_text
from rndf.geometry import NetworkGeometry
from rndf.lexer import tokenize
from rndf.writer import write_rndf

VICTORVILLE = "cornell_victorville_1.2.rndf"


def _corpus_dir() -> Path:
    env = os.environ.get("SSTI_SHARED_DATA")
    if env:
        return Path(env)
    return Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "rndf"


def _timed(fn: Callable[[], object], stats: dict[str, list[float]], key: str,
           warmup: int = 2) -> Callable[[int], list[float]]:
    """A ``measure`` callable: wall-clock samples for the harness, and the thread CPU time of
    each sample kept in ``stats[key]`` (CPU time excludes preemption by other processes on a
    shared machine, so it shows the parser's own cost)."""

    def measure(n: int) -> list[float]:
        for _ in range(warmup):
            fn()
        wall: list[float] = []
        cpu: list[float] = []
        for _ in range(n):
            c0 = time.thread_time()
            t0 = time.perf_counter()
            fn()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
        stats[key] = cpu
        return wall

    return measure


def _cpu_extra(stats: dict[str, list[float]], key: str,
               more: Callable[[], dict[str, object]] | None = None
               ) -> Callable[[], dict[str, object]]:
    def extra() -> dict[str, object]:
        cpu = stats.get(key, [])
        out: dict[str, object] = dict(more()) if more is not None else {}
        if cpu:
            out.update(thread_cpu_median_s=statistics.median(cpu), thread_cpu_min_s=min(cpu))
        return out

    return extra


def _full(text: str, name: str) -> rndf.RoadNetwork:
    net = rndf.parse_rndf(text, filename=name)
    network_geometry(net)
    return net


def cases(quick: bool) -> list[Case]:
    sample = builtin_text("darpa_sample")

    def check_sample() -> None:
        net = _full(sample, "darpa_sample")
        assert net.counts().waypoints == 146
        assert network_geometry(net).neighbors(rndf.LaneId(1, 1)).right == rndf.LaneId(1, 2)

    out = [
        Case(name="parse_sample", fn=lambda: _full(sample, "darpa_sample"),
             check=check_sample, repeats=100, quick_repeats=3,
             description="DARPA sample RNDF (146 waypoints): parse + geometry"),
    ]
    path = _corpus_dir() / VICTORVILLE
    if not path.is_file():
        return out
    text = path.read_text(encoding="utf-8")
    parsed = rndf.parse_rndf(text, filename=VICTORVILLE)
    counts = parsed.counts()
    n_lines = text.count("\n")

    def check() -> None:
        net = _full(text, VICTORVILLE)
        c = net.counts()
        assert (c.waypoints, c.lanes, c.segments, c.exits) == (9055, 232, 109, 772), c
        geo = network_geometry(net)
        assert len(geo.lanes()) == 232
        assert all(lg.length_m > 0 for lg in geo.lanes())

    def extra() -> dict[str, object]:
        return {"lines": n_lines, "waypoints": counts.waypoints, "lanes": counts.lanes}

    reps = 20
    stats: dict[str, list[float]] = {}
    out += [
        Case(name="parse_victorville_nogeometry",
             measure=_timed(lambda: rndf.parse_rndf(text, filename=VICTORVILLE), stats, "parse"),
             extra=_cpu_extra(stats, "parse"), repeats=reps,
             description="parse only (tokenize, structure, one pyproj call, model)"),
        Case(name="parse_victorville",
             measure=_timed(lambda: _full(text, VICTORVILLE), stats, "full"),
             baseline="parse_victorville_nogeometry", check=check,
             extra=_cpu_extra(stats, "full", extra), repeats=reps, goal_s=0.150,
             description="parse + all lane geometry, polygons and lane relations"),
        Case(name="tokenize_victorville",
             fn=lambda: tokenize(text, VICTORVILLE, lambda *a: None), repeats=reps,
             description="the line tokenizer alone"),
        Case(name="geometry_victorville",
             fn=lambda: NetworkGeometry(parsed, default_lane_width_m=3.66), repeats=reps,
             description="derived geometry alone on a parsed network"),
        Case(name="write_victorville", fn=lambda: write_rndf(parsed), repeats=reps,
             description="RNDF writer"),
    ]
    return out
