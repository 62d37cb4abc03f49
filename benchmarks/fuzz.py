"""The fuzz campaign (issue 14): hostile maps through the whole map pipeline.

``python -m benchmarks fuzz [--n N] [--seed S] [--time-limit-s T] [--workers W] [--json]``

Every input goes through parse (``rndf.parse_rndf`` / ``parse_mdf``, tolerant and strict, and
the writer round trip) -> :class:`ssti_plan.Planner` (``load_map``, ``load_mission``, the
route planner, ``mission`` / ``route``, the MLR, a route from a pose) -> the drive plan
(``Planner.start_drive``, ``start_pose`` and one ``step``), in a worker process with a hard
per-input time limit. Each input ends in one outcome class:

accepted  every stage ran
parse     rejected with ``rndf.ParseError`` naming ``FILE:LINE``
typed     rejected with one of the project's typed errors (:data:`TYPED_ERRORS`), or a route
          query answered "no route" (``RouteOutcome.ok`` False, the routing ``NoRoute``)
FAILURE   any other exception (IndexError, KeyError, GEOSException, ...), a ParseError that
          does not name the file and line, a strict parse that accepts with warnings, a writer
          round trip that changes the map, or a worker that died
HANG      over the time limit (the worker is killed and replaced)

Inputs: seeded line/token mutations of the embedded DARPA files and of the public corpus
(``SSTI_SHARED_DATA`` or ``../shared/data/rndf``; skipped with a message when absent), and
seeded generated degenerate-but-valid maps (:data:`GENERATORS`). Every FAILURE and HANG is
saved under ``benchmarks/results/fuzz/<run>/`` (the RNDF and, if any, the MDF) and listed with
its exception type and its last traceback frame; the report groups them into distinct bugs.
Exit status 1 when there is any FAILURE or HANG.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import multiprocessing.connection as mpc  # noqa: E402
import random  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from collections.abc import Callable, Iterable, Iterator  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from benchmarks import harness  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
RESULTS_DIR = harness.RESULTS_DIR / "fuzz"
EMBEDDED_DIR = REPO / "rndf" / "data"
DEFAULT_N = 10_000
DEFAULT_TIME_LIMIT_S = 10.0
MAX_DRIVE_LEGS = 3  # the drive plan is built for the first legs of a mission (cost)
MEMORY_LIMIT_BYTES = 3 << 30  # per worker (address space): a blow-up is a MemoryError
OUTCOMES = ("accepted", "parse", "typed", "FAILURE", "HANG")


# ---- inputs ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class FuzzInput:
    """One campaign input.

    family: ``mutated_rndf``, ``mutated_mdf`` or ``generated``; kind: the source file or the
    generator; target: which text is the fuzzed one (``rndf`` or ``mdf``); for an MDF input
    ``rndf`` is the unmutated map it belongs to; ops: the mutations applied.
    """

    id: str
    family: str
    kind: str
    target: str
    rndf: str | None
    mdf: str | None = None
    ops: tuple[str, ...] = ()
    seed: int = 0

    @property
    def filename(self) -> str:
        return f"{self.id}.{self.target}"


def shared_data_dir() -> Path | None:
    """``$SSTI_SHARED_DATA`` or ``../shared/data/rndf`` (None: absent)."""
    from ssti_plan.sim.maps import shared_dir

    return shared_dir()


def _read(p: Path) -> str:
    data = p.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


@dataclass
class Sources:
    """The real files: name -> text, and for each MDF the RNDF it belongs to."""

    rndf: dict[str, str] = field(default_factory=dict)
    mdf: dict[str, str] = field(default_factory=dict)
    mdf_map: dict[str, str] = field(default_factory=dict)  # mdf name -> rndf name
    notes: list[str] = field(default_factory=list)


def load_sources(corpus: bool = True, log: Callable[[str], None] = print) -> Sources:
    import rndf

    src = Sources()
    dirs = [("embedded", EMBEDDED_DIR)]
    if corpus:
        shared = shared_data_dir()
        if shared is None:
            msg = ("fuzz: public corpus not found (set SSTI_SHARED_DATA or provide "
                   "../shared/data/rndf): mutating the embedded DARPA files only")
            log(msg)
            src.notes.append(msg)
        else:
            dirs.append(("corpus", shared))
    for tag, d in dirs:
        for p in sorted(d.iterdir()):
            if p.suffix.lower() == ".rndf":
                src.rndf[f"{tag}/{p.name}"] = _read(p)
            elif p.suffix.lower() == ".mdf":
                src.mdf[f"{tag}/{p.name}"] = _read(p)
    # pair each MDF with an RNDF that defines all its checkpoints (same directory and team
    # prefix first)
    nets: dict[str, Any] = {}
    for name, text in src.rndf.items():
        try:
            nets[name] = rndf.parse_rndf(text, filename=name)
        except rndf.ParseError:
            pass
    for name, text in src.mdf.items():
        try:
            mission = rndf.parse_mdf(text, filename=name)
        except rndf.ParseError:
            continue
        prefix = name.split("/")[1].split("_")[0]
        cands = sorted(nets, key=lambda r: (r.split("/")[0] != name.split("/")[0],
                                            r.split("/")[1].split("_")[0] != prefix,
                                            len(src.rndf[r])))
        for r in cands:
            if rndf.check_mission(nets[r], mission).ok:
                src.mdf_map[name] = r
                break
    unpaired = sorted(set(src.mdf) - set(src.mdf_map))
    if unpaired:
        src.notes.append(f"{len(unpaired)} MDFs without a matching RNDF are mutated against "
                         "the DARPA sample map")
        for name in unpaired:
            src.mdf_map[name] = "embedded/darpa_sample_rndf_rev1.5.rndf"
    return src


# ---- mutation operators ---------------------------------------------------------------------
NUMBERS = ("0", "-1", "1", "2", "65535", "4294967297", "99999999999999999999", "1e308",
           "-1e308", "1e-320", "nan", "NaN", "inf", "-inf", "0.0", "-0", "1e400", "0x10",
           "1_0", "١", "+1", "1.5")
GARBAGE = ("\x00", "\x7f", "\ufeff", "\u202e", "\u00a0", "\u2028", "\ud7ff", "💥", "é",
           "/*", "*/", "/* x", "\t\t", " ", "\r", "\x1b[0m", "end_file", "\\", "\"", "%s")
KEYWORDS = ("end_lane", "end_segment", "end_zone", "end_perimeter", "end_spot", "end_file",
            "lane", "segment", "zone", "spot", "perimeter", "exit", "stop", "checkpoint",
            "checkpoints", "end_checkpoints", "speed_limits", "end_speed_limits",
            "num_waypoints", "lane_width", "num_lanes", "num_segments", "num_zones")


def _is_point_line(toks: list[str]) -> bool:
    return len(toks) >= 3 and toks[0].count(".") == 2 and toks[0].replace(".", "").isdigit()


def _point_lines(lines: list[str]) -> list[int]:
    return [i for i, ln in enumerate(lines) if _is_point_line(ln.split())]


def _retoken(line: str, toks: list[str]) -> str:
    return "\t".join(toks) + ("\n" if line.endswith("\n") else "")


def _num_variant(rng: random.Random, tok: str) -> str:
    try:
        v = float(tok)
    except ValueError:
        return rng.choice(NUMBERS)
    if not math.isfinite(v):
        return rng.choice(NUMBERS)
    r = rng.random()
    if r < 0.4:
        return rng.choice(NUMBERS)
    if r < 0.7 and v == int(v):
        return str(int(v) + rng.choice((-1, 1)))
    return repr(v * rng.choice((-1.0, 0.0, 1e-9, 1.0000001, 10.0, 1e6)))


def _ids_in(lines: list[str]) -> list[str]:
    return [ln.split()[0] for ln in lines if _is_point_line(ln.split())]


def op_delete(rng, lines):
    del lines[rng.randrange(len(lines))]


def op_duplicate(rng, lines):
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])


def op_swap(rng, lines):
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]


def op_move(rng, lines):
    ln = lines.pop(rng.randrange(len(lines)))
    lines.insert(rng.randrange(len(lines) + 1), ln)


def op_truncate_file(rng, lines):
    del lines[rng.randrange(len(lines)):]


def op_truncate_line(rng, lines):
    i = rng.randrange(len(lines))
    lines[i] = lines[i][: rng.randrange(max(len(lines[i]), 1))]


def op_garbage(rng, lines):
    i = rng.randrange(len(lines))
    junk = (rng.choice(GARBAGE) if rng.random() < 0.6
            else bytes(rng.randrange(256) for _ in range(rng.randint(1, 6))).decode("latin-1"))
    pos = rng.randrange(len(lines[i]) + 1)
    lines[i] = lines[i][:pos] + junk + lines[i][pos:]


def op_number(rng, lines):
    """Change one numeric token (coordinates, widths, counts, ids' parts, speeds)."""
    cands = [i for i, ln in enumerate(lines) if any(_is_num(t) for t in ln.split())]
    if not cands:
        return
    i = rng.choice(cands)
    toks = lines[i].split()
    k = rng.choice([k for k, t in enumerate(toks) if _is_num(t)])
    toks[k] = _num_variant(rng, toks[k])
    lines[i] = _retoken(lines[i], toks)


def _is_num(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


def op_id_offbyone(rng, lines):
    """Change a waypoint id (in a point, exit, stop or checkpoint line) by one in one part."""
    cands = [i for i, ln in enumerate(lines)
             if any(t.count(".") == 2 and t.replace(".", "").isdigit() for t in ln.split())]
    if not cands:
        return
    i = rng.choice(cands)
    toks = lines[i].split()
    k = rng.choice([k for k, t in enumerate(toks) if t.count(".") == 2
                    and t.replace(".", "").isdigit()])
    parts = [int(p) for p in toks[k].split(".")]
    j = rng.randrange(3)
    parts[j] = max(0, parts[j] + rng.choice((-1, 1, 1000)))
    toks[k] = ".".join(map(str, parts))
    lines[i] = _retoken(lines[i], toks)


def _same_block(lines: list[str], pts: list[int], i: int) -> tuple[str, list[int]]:
    """The id prefix of point line i (``seg.lane``) and the point lines sharing it."""
    prefix = lines[i].split()[0].rsplit(".", 1)[0]
    return prefix, [j for j in pts if lines[j].split()[0].rsplit(".", 1)[0] == prefix]


def op_renumber(rng, lines):
    """Renumber the waypoints of one lane/spot/perimeter non-sequentially (consistent ids)."""
    pts = _point_lines(lines)
    if not pts:
        return
    prefix, block = _same_block(lines, pts, rng.choice(pts))
    nums = list(range(1, len(block) + 1))
    style = rng.random()
    if style < 0.4:
        rng.shuffle(nums)
    elif style < 0.7:
        nums = [n * 2 for n in nums]
    else:
        nums = [n + 5 for n in nums]
    for j, n in zip(block, nums, strict=True):
        toks = lines[j].split()
        toks[0] = f"{prefix}.{n}"
        lines[j] = _retoken(lines[j], toks)


def op_copy_point(rng, lines):
    """Make a waypoint a copy of its predecessor's position (duplicate consecutive points),
    or make all points of a lane identical."""
    pts = _point_lines(lines)
    if len(pts) < 2:
        return
    k = rng.randrange(1, len(pts))
    src = lines[pts[k - 1]].split()
    if rng.random() < 0.3:
        targets = _same_block(lines, pts, pts[k - 1])[1]
    else:
        targets = [pts[k]]
    for j in targets:
        toks = lines[j].split()
        toks[1:3] = src[1:3]
        lines[j] = _retoken(lines[j], toks)


def op_outlier(rng, lines):
    """Move one point far: 0.01 to 20 degrees, or to the poles / the antimeridian."""
    pts = _point_lines(lines)
    if not pts:
        return
    j = rng.choice(pts)
    toks = lines[j].split()
    try:
        lat, lon = float(toks[1]), float(toks[2])
    except ValueError:
        return
    r = rng.random()
    if r < 0.15:
        lat, lon = rng.choice(((90.0, lon), (-90.0, lon), (lat, 180.0), (lat, -180.0),
                               (89.9999999, lon)))
    else:
        d = rng.choice((0.01, 0.5, 0.99, 1.01, 9.0, 20.0))
        lat, lon = lat + d * rng.choice((-1, 1)) * rng.random(), lon + d
    toks[1], toks[2] = repr(lat), repr(lon)
    lines[j] = _retoken(lines[j], toks)


def _blocks(lines: list[str], start: str, end: str) -> list[tuple[int, int]]:
    out, opened = [], None
    for i, ln in enumerate(lines):
        t = ln.split()
        if not t:
            continue
        if t[0] == start:
            opened = i
        elif t[0] == end and opened is not None:
            out.append((opened, i))
            opened = None
    return out


def op_dup_section(rng, lines):
    """Duplicate a whole lane / segment / zone / spot / checkpoints block."""
    kinds = [("lane", "end_lane"), ("segment", "end_segment"), ("zone", "end_zone"),
             ("spot", "end_spot"), ("perimeter", "end_perimeter"),
             ("checkpoints", "end_checkpoints"), ("speed_limits", "end_speed_limits")]
    rng.shuffle(kinds)
    for start, end in kinds:
        bl = _blocks(lines, start, end)
        if bl:
            a, b = rng.choice(bl)
            where = rng.choice((b + 1, a, len(lines)))
            lines[where:where] = lines[a: b + 1]
            return


def op_remove_end(rng, lines):
    cands = [i for i, ln in enumerate(lines) if ln.split()[:1]
             and ln.split()[0].startswith("end_")]
    if cands:
        del lines[rng.choice(cands)]


def op_exit(rng, lines):
    """Point an exit somewhere odd: a nonexistent id, itself, its own lane's first point, a
    perimeter point, or add an exit between two random points."""
    ids = _ids_in(lines)
    exits = [i for i, ln in enumerate(lines) if ln.split()[:1] == ["exit"]]
    if not ids:
        return
    r = rng.random()
    if exits and r < 0.7:
        i = rng.choice(exits)
        toks = lines[i].split()
        if len(toks) < 3:
            return
        choice = rng.random()
        if choice < 0.25:
            toks[2] = toks[1]
        elif choice < 0.5:
            a, b, _ = (toks[2].split(".") + ["1", "1"])[:3]
            toks[2] = f"{a}.{b}.{rng.choice((0, 999, 4294967296))}"
        elif choice < 0.75:
            toks[2] = rng.choice(ids)
        else:
            toks[1], toks[2] = toks[2], toks[1]
        lines[i] = _retoken(lines[i], toks)
    else:
        # a new exit, placed in the block of its from-point
        a, b = rng.choice(ids), rng.choice(ids)
        pos = next((k for k, ln in enumerate(lines) if ln.split()[:1] == [a]), None)
        if pos is not None:
            lines.insert(pos, f"exit\t{a}\t{b}\n")


def op_checkpoint(rng, lines):
    """Checkpoints and stops: to nonexistent waypoints, duplicated numbers, number 0/huge."""
    cands = [i for i, ln in enumerate(lines) if ln.split()[:1] in (["checkpoint"], ["stop"])]
    if not cands:
        return
    i = rng.choice(cands)
    toks = lines[i].split()
    if len(toks) < 2:
        return
    r = rng.random()
    if r < 0.4 and len(toks) >= 3:
        toks[2] = rng.choice(("0", "1", "-1", "4294967297", toks[2] + "0"))
    elif r < 0.7:
        ids = _ids_in(lines)
        if ids:
            toks[1] = rng.choice(ids)
    else:
        a = toks[1].split(".")
        toks[1] = ".".join(a[:-1] + ["9999"]) if len(a) == 3 else toks[1]
    lines[i] = _retoken(lines[i], toks)


def op_mdf_checkpoints(rng, lines):
    """MDF: reorder / repeat / drop checkpoint numbers, or set them to odd values."""
    bl = _blocks(lines, "checkpoints", "end_checkpoints")
    if not bl:
        return
    a, b = bl[0]
    rows = [i for i in range(a + 1, b) if lines[i].split()[:1]
            and lines[i].split()[0].lstrip("-").isdigit()]
    if not rows:
        return
    r = rng.random()
    if r < 0.3:
        vals = [lines[i] for i in rows]
        rng.shuffle(vals)
        for i, v in zip(rows, vals, strict=True):
            lines[i] = v
    elif r < 0.5:
        i = rng.choice(rows)
        lines[i + 1: i + 1] = [lines[i]] * rng.randint(1, 5)
    elif r < 0.7:
        keep = rng.choice(rows)
        for i in reversed(rows):
            if i != keep:
                del lines[i]
    else:
        i = rng.choice(rows)
        lines[i] = rng.choice(("0", "-1", "999", "4294967297", "1e3", "x")) + "\n"


def op_speed(rng, lines):
    """MDF: speed limits 0, negative, huge, min above max, for unknown ids."""
    bl = _blocks(lines, "speed_limits", "end_speed_limits")
    if not bl:
        return
    a, b = bl[0]
    rows = [i for i in range(a + 1, b) if len(lines[i].split()) >= 3
            and lines[i].split()[0].isdigit()]
    if not rows:
        return
    i = rng.choice(rows)
    toks = lines[i].split()
    k = rng.choice((0, 1, 2))
    toks[k] = rng.choice(("0", "-5", "1e9", "1e308", "0.001", "nan", "999", "1")) if k else \
        rng.choice(("0", "999", "-1"))
    lines[i] = _retoken(lines[i], toks)


def op_width(rng, lines):
    cands = [i for i, ln in enumerate(lines)
             if ln.split()[:1] in (["lane_width"], ["spot_width"])]
    if not cands:
        return
    i = rng.choice(cands)
    toks = lines[i].split()
    toks[1:] = [rng.choice(("0", "1", "0.01", "1e9", "1e308", "-1", "3.5"))]
    lines[i] = _retoken(lines[i], toks)


def op_count(rng, lines):
    cands = [i for i, ln in enumerate(lines) if ln.split()[:1]
             and ln.split()[0].startswith("num_")]
    if not cands:
        return
    i = rng.choice(cands)
    toks = lines[i].split()
    toks[1:] = [rng.choice(("0", "-1", "1000000000", "99999999999999999999", "1"))]
    lines[i] = _retoken(lines[i], toks)


def op_keyword(rng, lines):
    i = rng.randrange(len(lines))
    toks = lines[i].split() or [""]
    toks[rng.randrange(len(toks))] = rng.choice(KEYWORDS)
    lines[i] = _retoken(lines[i], toks)


def op_crlf(rng, lines):
    for i in range(len(lines)):
        if lines[i].endswith("\n") and rng.random() < 0.5:
            lines[i] = lines[i][:-1] + rng.choice(("\r\n", "\r", " \n", "\t\n"))


def op_long_token(rng, lines):
    i = rng.randrange(len(lines))
    toks = lines[i].split() or [""]
    k = rng.randrange(len(toks))
    toks[k] = rng.choice(("9" * 5000, "1.1." + "7" * 4000, "x" * 20000, "1" + "0" * 400))
    lines[i] = _retoken(lines[i], toks)


RNDF_OPS: dict[str, Callable[[random.Random, list[str]], None]] = {
    "delete": op_delete, "duplicate": op_duplicate, "swap": op_swap, "move": op_move,
    "truncate_file": op_truncate_file, "truncate_line": op_truncate_line,
    "garbage": op_garbage, "number": op_number, "id_offbyone": op_id_offbyone,
    "renumber": op_renumber, "copy_point": op_copy_point, "outlier": op_outlier,
    "dup_section": op_dup_section, "remove_end": op_remove_end, "exit": op_exit,
    "checkpoint": op_checkpoint, "width": op_width, "count": op_count, "keyword": op_keyword,
    "crlf": op_crlf, "long_token": op_long_token,
}
# the structural operators that keep the file parseable more often are drawn more often
RNDF_WEIGHTS = {"renumber": 3, "copy_point": 4, "outlier": 2, "exit": 4, "checkpoint": 2,
                "width": 2, "number": 3, "dup_section": 2, "id_offbyone": 2}
MDF_OPS: dict[str, Callable[[random.Random, list[str]], None]] = {
    "delete": op_delete, "duplicate": op_duplicate, "swap": op_swap, "move": op_move,
    "truncate_file": op_truncate_file, "truncate_line": op_truncate_line,
    "garbage": op_garbage, "number": op_number, "dup_section": op_dup_section,
    "remove_end": op_remove_end, "count": op_count, "keyword": op_keyword, "crlf": op_crlf,
    "mdf_checkpoints": op_mdf_checkpoints, "speed": op_speed, "long_token": op_long_token,
}
MDF_WEIGHTS = {"mdf_checkpoints": 5, "speed": 5}


def mutate(text: str, rng: random.Random, ops: dict, weights: dict,
           n_ops: int) -> tuple[str, tuple[str, ...]]:
    lines = text.splitlines(keepends=True)
    names = sorted(ops)
    w = [weights.get(n, 1) for n in names]
    applied = []
    for _ in range(n_ops):
        if not lines:
            break
        name = rng.choices(names, w)[0]
        ops[name](rng, lines)
        applied.append(name)
    return "".join(lines), tuple(applied)


def mutated_inputs(src: Sources, n: int, seed: int) -> Iterator[FuzzInput]:
    """n seeded mutations: three quarters RNDFs, one quarter MDFs (against their map)."""
    rnames, mnames = sorted(src.rndf), sorted(src.mdf)
    for i in range(n):
        rng = random.Random(f"{seed}:mut:{i}")
        n_ops = rng.choice((1, 1, 1, 2, 2, 3, 4))
        if mnames and rng.random() < 0.25:
            name = rng.choice(mnames)
            text, ops = mutate(src.mdf[name], rng, MDF_OPS, MDF_WEIGHTS, n_ops)
            yield FuzzInput(f"mut{i:06d}", "mutated_mdf", name, "mdf",
                            src.rndf[src.mdf_map[name]], text, ops, i)
        else:
            name = rng.choice(rnames)
            text, ops = mutate(src.rndf[name], rng, RNDF_OPS, RNDF_WEIGHTS, n_ops)
            yield FuzzInput(f"mut{i:06d}", "mutated_rndf", name, "rndf", text, None, ops, i)


# ---- generated degenerate-but-valid maps ----------------------------------------------------
M_PER_DEG = 111_320.0


@dataclass
class _Lane:
    pts: list[tuple[float, float]]  # local metres
    ids: list[int] | None = None  # waypoint numbers (default 1..n)
    width_ft: str | None = "12"
    checkpoints: list[tuple[int, int]] = field(default_factory=list)  # (waypoint k, number)
    stops: list[int] = field(default_factory=list)
    exits: list[tuple[int, str]] = field(default_factory=list)  # (waypoint k, to id)


@dataclass
class _Zone:
    perimeter: list[tuple[float, float]]
    exits: list[tuple[int, str]] = field(default_factory=list)
    spots: list[tuple[list[tuple[float, float]], list[tuple[int, int]]]] = field(
        default_factory=list)  # (two points, checkpoints)


class _Geo:
    def __init__(self, rng: random.Random) -> None:
        self.lat0 = rng.uniform(-60.0, 60.0)
        self.lon0 = rng.uniform(-170.0, 170.0)

    def ll(self, x: float, y: float) -> tuple[str, str]:
        lat = self.lat0 + y / M_PER_DEG
        lon = self.lon0 + x / (M_PER_DEG * math.cos(math.radians(self.lat0)))
        return f"{lat:.7f}", f"{lon:.7f}"


def rndf_text(geo: _Geo, segments: list[list[_Lane]], zones: list[_Zone] | None = None,
              name: str = "fuzz") -> str:
    zones = zones or []
    out = [f"RNDF_name\t{name}", f"num_segments\t{len(segments)}", f"num_zones\t{len(zones)}",
           "format_version\t1.0", "creation_date\t01-Jan-07"]
    for s, lanes in enumerate(segments, 1):
        out += [f"segment\t{s}", f"num_lanes\t{len(lanes)}", f"segment_name\tseg{s}"]
        for ln_no, lane in enumerate(lanes, 1):
            ids = lane.ids or list(range(1, len(lane.pts) + 1))
            out += [f"lane\t{s}.{ln_no}", f"num_waypoints\t{len(lane.pts)}"]
            if lane.width_ft is not None:
                out.append(f"lane_width\t{lane.width_ft}")
            out += [f"checkpoint\t{s}.{ln_no}.{k}\t{c}" for k, c in lane.checkpoints]
            out += [f"stop\t{s}.{ln_no}.{k}" for k in lane.stops]
            out += [f"exit\t{s}.{ln_no}.{k}\t{to}" for k, to in lane.exits]
            for k, (x, y) in zip(ids, lane.pts, strict=True):
                lat, lon = geo.ll(x, y)
                out.append(f"{s}.{ln_no}.{k}\t{lat}\t{lon}")
            out.append("end_lane")
        out.append("end_segment")
    for z, zone in enumerate(zones, len(segments) + 1):
        out += [f"zone\t{z}", f"num_spots\t{len(zone.spots)}", f"zone_name\tzone{z}",
                f"perimeter\t{z}.0", f"num_perimeterpoints\t{len(zone.perimeter)}"]
        out += [f"exit\t{z}.0.{k}\t{to}" for k, to in zone.exits]
        for k, (x, y) in enumerate(zone.perimeter, 1):
            lat, lon = geo.ll(x, y)
            out.append(f"{z}.0.{k}\t{lat}\t{lon}")
        out.append("end_perimeter")
        for sp, (pts, cps) in enumerate(zone.spots, 1):
            out += [f"spot\t{z}.{sp}", f"num_waypoints\t{len(pts)}", "spot_width\t12"]
            out += [f"checkpoint\t{z}.{sp}.{k}\t{c}" for k, c in cps]
            for k, (x, y) in enumerate(pts, 1):
                lat, lon = geo.ll(x, y)
                out.append(f"{z}.{sp}.{k}\t{lat}\t{lon}")
            out.append("end_spot")
        out.append("end_zone")
    out.append("end_file")
    return "\n".join(out) + "\n"


def mdf_text(checkpoints: Iterable[int | str], limits: Iterable[tuple[int, str, str]],
             rndf_name: str = "fuzz") -> str:
    cps = list(checkpoints)
    lims = list(limits)
    out = ["MDF_name\tfuzz_mission", f"RNDF\t{rndf_name}", "format_version\t1.0",
           "creation_date\t01-Jan-07", "checkpoints", f"num_checkpoints\t{len(cps)}"]
    out += [str(c) for c in cps]
    out += ["end_checkpoints", "speed_limits", f"num_speed_limits\t{len(lims)}"]
    out += [f"{i}\t{lo}\t{hi}" for i, lo, hi in lims]
    out += ["end_speed_limits", "end_file"]
    return "\n".join(out) + "\n"


def _line(rng: random.Random, n: int, step: float, x0: float = 0.0, y0: float = 0.0,
          heading: float | None = None, wiggle: float = 0.0) -> list[tuple[float, float]]:
    h = rng.uniform(-math.pi, math.pi) if heading is None else heading
    return [(x0 + i * step * math.cos(h) + rng.uniform(-wiggle, wiggle),
             y0 + i * step * math.sin(h) + rng.uniform(-wiggle, wiggle)) for i in range(n)]


def _loop_lane(rng: random.Random, n: int = 12, r: float = 60.0) -> list[tuple[float, float]]:
    return [(r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n))
            for i in range(n)]


def _two_lane_road(rng: random.Random, n: int, step: float) -> list[_Lane]:
    h = rng.uniform(-math.pi, math.pi)
    a = _line(rng, n, step, heading=h)
    nx, ny = -math.sin(h) * 4.0, math.cos(h) * 4.0
    b = [(x + nx, y + ny) for x, y in reversed(a)]
    return [_Lane(a, checkpoints=[(1, 1), (n, 2)], exits=[(n, "1.2.1")]),
            _Lane(b, checkpoints=[(n, 3)], exits=[(n, "1.1.1")])]


def _gen(kind: str, rng: random.Random) -> tuple[str, str | None]:
    """One generated map (and mission) of ``kind``; valid RNDF syntax, degenerate content."""
    geo = _Geo(rng)
    n = rng.randint(3, 12)
    step = rng.uniform(5.0, 40.0)
    mission = mdf_text([1, 2, 3], [(1, "0", "30")])
    if kind == "one_waypoint_lane":
        road = _two_lane_road(rng, n, step)
        lone = _Lane([(rng.uniform(-50, 50), rng.uniform(-50, 50))],
                     checkpoints=[(1, 4)] if rng.random() < 0.5 else [],
                     exits=[(1, "1.1.1")])
        road[0].exits.append((n, "2.1.1"))
        segs = [road, [lone]]
        cps = [1, 4, 2] if lone.checkpoints else [1, 2, 3]
        return rndf_text(geo, segs), mdf_text(cps, [(1, "0", "30"), (2, "0", "20")])
    if kind == "duplicate_consecutive":
        road = _two_lane_road(rng, n, step)
        k = rng.randrange(len(road[0].pts))
        road[0].pts.insert(k, road[0].pts[k])
        road[0].checkpoints = [(1, 1), (len(road[0].pts), 2)]
        road[0].exits = [(len(road[0].pts), "1.2.1")]
        return rndf_text(geo, [road]), mission
    if kind == "all_identical":
        p = (rng.uniform(-10, 10), rng.uniform(-10, 10))
        lanes = [_Lane([p] * n, checkpoints=[(1, 1), (n, 2)], exits=[(n, "1.2.1")]),
                 _Lane([p] * n, checkpoints=[(n, 3)], exits=[(n, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "nonsequential_ids":
        road = _two_lane_road(rng, n, step)
        ids = list(range(1, n + 1))
        style = rng.choice(("shuffle", "gap", "reverse", "start_at_5"))
        if style == "shuffle":
            rng.shuffle(ids)
        elif style == "gap":
            ids = [i if i < n // 2 else i + 3 for i in ids]
        elif style == "reverse":
            ids.reverse()
        else:
            ids = [i + 4 for i in ids]
        road[0].ids = ids
        road[0].checkpoints = [(ids[0], 1), (ids[-1], 2)]
        road[0].exits = [(ids[-1], "1.2.1")]
        road[1].exits = [(n, f"1.1.{ids[0]}")]
        return rndf_text(geo, [road]), mission
    if kind == "perimeter_only":
        per = _loop_lane(rng, rng.randint(3, 8), rng.uniform(20, 80))
        spots = [([(0.0, 0.0), (5.0, 0.0)], [(2, 1)]), ([(0.0, 10.0), (5.0, 10.0)], [(2, 2)])]
        zone = _Zone(per, spots=spots if rng.random() < 0.7 else [])
        if not zone.spots:  # no checkpoints at all: a route between two perimeter points
            return rndf_text(geo, [], [zone]), None
        return rndf_text(geo, [], [zone]), mdf_text([1, 2], [(1, "0", "10")])
    if kind == "zone_degenerate":
        # a zone whose perimeter is a line or a point, and spots with identical points
        per = rng.choice(([(0.0, 0.0)] * 4, _line(rng, 4, 10.0), [(0.0, 0.0), (1.0, 0.0)]))
        road = _two_lane_road(rng, n, step)
        road[0].exits.append((n, "2.0.1"))
        zone = _Zone(per, exits=[(1, "1.1.1")], spots=[([(0.0, 0.0), (0.0, 0.0)], [(2, 4)])])
        return rndf_text(geo, [road], [zone]), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "far_outlier":
        road = _two_lane_road(rng, n, step)
        k = rng.randrange(len(road[0].pts))
        dist = rng.choice((1.0e6, 1.2e5, 2.0e6))
        x, y = road[0].pts[k]
        road[0].pts[k] = (x + dist, y)
        return rndf_text(geo, [road]), mission
    if kind == "long_lane":
        length = rng.choice((166_000.0, 50_000.0, 166_000.0))
        m = rng.choice((2, 3, 50))
        a = _line(rng, m, length / (m - 1), heading=rng.choice((0.0, math.pi / 2)))
        lanes = [_Lane(a, checkpoints=[(1, 1), (m, 2)], exits=[(m, "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(a)], checkpoints=[(m, 3)],
                       exits=[(m, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "zero_length_exit":
        road = _two_lane_road(rng, n, step)
        # lane 2.1 starts exactly where lane 1.1 ends
        end = road[0].pts[-1]
        other = _line(rng, n, step, x0=end[0], y0=end[1])
        road[0].exits.append((n, "2.1.1"))
        segs = [road, [_Lane(other, checkpoints=[(n, 4)], exits=[(n, "1.1.1")])]]
        return rndf_text(geo, segs), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "exit_to_self":
        road = _two_lane_road(rng, n, step)
        k = rng.randint(1, n)
        road[0].exits.append((k, f"1.1.{k}"))
        road[1].exits.append((1, "1.2.1"))
        return rndf_text(geo, [road]), mission
    if kind == "exit_backwards":
        road = _two_lane_road(rng, n, step)
        road[0].exits.append((n, "1.1.1"))  # an exit back to the lane's own start
        road[0].exits.append((rng.randint(2, n), f"1.1.{rng.randint(1, n)}"))
        return rndf_text(geo, [road]), mission
    if kind == "isolated_checkpoint":
        road = _two_lane_road(rng, n, step)
        iso = _Lane(_line(rng, n, step, x0=500.0, y0=500.0), checkpoints=[(2, 4)])
        return rndf_text(geo, [road, [iso]]), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "mdf_unknown_checkpoint":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1, rng.choice((9, 0, 99999)), 2],
                                                [(1, "0", "30")])
    if kind == "mdf_speed_zero":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1, 2, 3], [(1, "0", "0")])
    if kind == "mdf_speed_huge":
        road = _two_lane_road(rng, n, step)
        hi = rng.choice(("1e9", "1e300", "99999", "0.001"))
        return rndf_text(geo, [road]), mdf_text([1, 2, 3], [(1, "0", hi), (7, "5", "10")])
    if kind == "mdf_repeated_checkpoint":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1] * rng.randint(2, 6) + [2],
                                                [(1, "0", "30")])
    if kind == "tiny_width":
        road = _two_lane_road(rng, n, step)
        w = rng.choice(("1", "0", "0.1", "1000", "100000"))
        for lane in road:
            lane.width_ft = w
        return rndf_text(geo, [road]), mission
    if kind == "tight_zigzag":
        pts = [(i * 0.5, (i % 2) * rng.uniform(0.1, 3.0)) for i in range(n * 3)]
        lanes = [_Lane(pts, checkpoints=[(1, 1), (len(pts), 2)], exits=[(len(pts), "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(pts)], checkpoints=[(3, 3)],
                       exits=[(len(pts), "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "reversal_lane":
        # a lane that goes out and straight back along itself
        out = _line(rng, n, step, heading=0.0)
        pts = out + list(reversed(out[:-1]))
        lanes = [_Lane(pts, checkpoints=[(1, 1), (len(pts), 2)], exits=[(len(pts), "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in out], checkpoints=[(n, 3)],
                       exits=[(n, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "many_lanes_one_segment":
        k = rng.randint(5, 12)
        h = rng.uniform(-math.pi, math.pi)
        base = _line(rng, n, step, heading=h)
        lanes = []
        for j in range(k):
            off = (-math.sin(h) * 3.66 * j, math.cos(h) * 3.66 * j)
            pts = [(x + off[0], y + off[1]) for x, y in base]
            lanes.append(_Lane(pts if j % 3 else pts, exits=[(n, f"1.{(j + 1) % k + 1}.1")]))
        lanes[0].checkpoints = [(1, 1)]
        lanes[-1].checkpoints = [(n, 2)]
        lanes[k // 2].checkpoints = [(2, 3)]
        return rndf_text(geo, [lanes]), mission
    if kind == "huge_counts":
        m = rng.choice((2000, 5000))
        pts = _line(rng, m, 2.0, heading=0.3)
        lanes = [_Lane(pts, checkpoints=[(1, 1), (m, 2)], exits=[(m, "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(pts)], checkpoints=[(m, 3)],
                       exits=[(m, "1.1.1")])]
        return rndf_text(geo, [lanes]), mdf_text([1, 2, 3, 1, 2], [(1, "0", "30")])
    if kind == "many_segments":
        segs = []
        k = rng.randint(50, 150)
        for s in range(1, k + 1):
            pts = _line(rng, 2, 10.0, x0=s * 20.0, heading=0.0)
            segs.append([_Lane(pts, exits=[(2, f"{s % k + 1}.1.1")])])
        segs[0][0].checkpoints = [(1, 1)]
        segs[k // 2][0].checkpoints = [(2, 2)]
        segs[-1][0].checkpoints = [(1, 3)]
        return rndf_text(geo, segs), mission
    if kind == "near_pole":
        geo.lat0 = rng.choice((89.99, -89.99, 84.0))
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mission
    if kind == "antimeridian":
        geo.lon0 = 179.9999
        geo.lat0 = rng.uniform(-10, 10)
        road = _two_lane_road(rng, n, 20.0)
        return rndf_text(geo, [road]), mission
    if kind == "two_point_lanes":
        road = _two_lane_road(rng, 2, rng.choice((0.01, 0.5, 5.0)))
        return rndf_text(geo, [road]), mission
    if kind == "close_points":
        road = _two_lane_road(rng, n, rng.choice((1e-4, 1e-3, 0.01)))
        return rndf_text(geo, [road]), mission
    raise KeyError(kind)


GENERATORS = ("one_waypoint_lane", "duplicate_consecutive", "all_identical",
              "nonsequential_ids", "perimeter_only", "zone_degenerate", "far_outlier",
              "long_lane", "zero_length_exit", "exit_to_self", "exit_backwards",
              "isolated_checkpoint", "mdf_unknown_checkpoint", "mdf_speed_zero",
              "mdf_speed_huge", "mdf_repeated_checkpoint", "tiny_width", "tight_zigzag",
              "reversal_lane", "many_lanes_one_segment", "huge_counts", "many_segments",
              "near_pole", "antimeridian", "two_point_lanes", "close_points")


def generated_inputs(per_kind: int, seed: int) -> Iterator[FuzzInput]:
    for kind in GENERATORS:
        for j in range(per_kind):
            rng = random.Random(f"{seed}:gen:{kind}:{j}")
            rtext, mtext = _gen(kind, rng)
            yield FuzzInput(f"gen_{kind}_{j:03d}", "generated", kind, "rndf", rtext, mtext,
                            (), j)


# ---- the pipeline and the classifier --------------------------------------------------------
def typed_errors() -> tuple[type[BaseException], ...]:
    """The errors a caller of the Planner API may see for bad input: a rejection with one of
    these is not a failure.

    The campaign drives the pipeline through the Planner, whose contract is one boundary error:
    ``ssti_plan.PlannerError`` (a bad map, mission, route or drive request, naming the field)
    and ``ConfigError``; "no route" is an answer (``RouteOutcome.ok`` False), counted as
    typed:NoRoute. ``rndf.ParseError`` is its own outcome class. Anything else escaping the
    Planner (the routing ``NoRoute`` or ``LocateError``, ``PlanError``, ``PathError``, ...)
    would be a 500 in the service and a traceback in the CLI, so it is a FAILURE here.
    """
    from ssti_plan.api import PlannerError
    from ssti_plan.config.loader import ConfigError

    return (PlannerError, ConfigError)


class Probe:
    """What a stage function tells the classifier: the stage it is in, and notes. The stage
    is mirrored into the worker's shared buffer, so a HANG names the stage it hung in."""

    def __init__(self, buf: Any = None) -> None:
        self._buf = buf
        self.notes: dict[str, Any] = {}
        self.stage = "start"

    @property
    def stage(self) -> str:
        return self._stage

    @stage.setter
    def stage(self, value: str) -> None:
        self._stage = value
        if self._buf is not None:
            self._buf.value = value.encode()[:63]


class Violation(Exception):  # noqa: N818 - a broken contract, counted as a FAILURE
    """A pipeline contract that does not hold (no exception of the code itself)."""


_WORKER_CACHE: dict[str, Any] = {}


def _planner() -> Any:
    from ssti_plan import Planner

    if "planner" not in _WORKER_CACHE:
        _WORKER_CACHE["planner"] = Planner()
    return _WORKER_CACHE["planner"]


def _check_parse_error(exc: Exception, filename: str) -> None:
    line = getattr(exc, "line", None)
    if not (str(exc).startswith(f"{filename}:") and isinstance(line, int) and line >= 1
            and str(exc).startswith(f"{filename}:{line}:")):
        raise Violation(f"ParseError without FILE:LINE: {str(exc)[:200]!r}") from exc


def _parse_both(kind: str, text: str, filename: str, probe: Probe) -> Any:
    """Tolerant and strict parse; the tolerant result (ParseError propagates)."""
    import rndf

    fn = rndf.parse_rndf if kind == "rndf" else rndf.parse_mdf
    probe.stage = f"parse_{kind}_strict"
    try:
        strict = fn(text, filename=filename, strict=True)
    except rndf.ParseError as exc:
        _check_parse_error(exc, filename)
        strict = None
    else:
        if strict.warnings:
            raise Violation(f"strict parse accepted with warnings: {strict.warnings[:2]}")
    probe.stage = f"parse_{kind}"
    try:
        obj = fn(text, filename=filename)
    except rndf.ParseError as exc:
        _check_parse_error(exc, filename)
        if strict is not None:
            raise Violation("tolerant parse rejects what strict parse accepts") from exc
        raise
    probe.stage = f"write_{kind}"
    again = (rndf.parse_rndf(rndf.write_rndf(obj)) if kind == "rndf"
             else rndf.parse_mdf(rndf.write_mdf(obj)))
    if again != obj:
        raise Violation("parse(write(parse(f))) != parse(f)")
    return obj


def pipeline(inp: FuzzInput, probe: Probe) -> str:
    """parse -> Planner (map, mission, routes, MLR, pose route) -> drive plan -> one step.

    Returns "accepted", or "typed:NoRoute" when the route query finds no route. Raises
    whatever the code raises.
    """
    import rndf
    from ssti_plan.api import WorldState
    from ssti_plan.routing import Pose

    rng = random.Random(f"{inp.id}:{inp.seed}")
    if inp.target == "mdf":
        key = "net:" + hashlib.sha1((inp.rndf or "").encode()).hexdigest()
        if key not in _WORKER_CACHE:
            _WORKER_CACHE.clear()
            _WORKER_CACHE[key] = rndf.parse_rndf(inp.rndf or "", filename="base.rndf")
        net = _WORKER_CACHE[key]
        mission = _parse_both("mdf", inp.mdf or "", inp.filename, probe)
    else:
        net = _parse_both("rndf", inp.rndf or "", inp.filename, probe)
        mission = None
        if inp.mdf is not None:
            probe.stage = "parse_mdf"
            mission = rndf.parse_mdf(inp.mdf, filename=f"{inp.id}.mdf")
    p = _planner()
    probe.stage = "load_map"
    p.load_map(net)
    probe.stage = "load_mission"
    if mission is not None:
        p.load_mission(mission)
    else:
        cps = sorted({int(c.checkpoint_id) for c in net.checkpoints()})
        if cps:
            p.load_mission([rng.choice(cps) for _ in range(min(4, len(cps) + 1))])
    probe.stage = "route_planner"
    graph = p.routes.graph
    probe.stage = "route"
    if p.checkpoints:
        out = p.mission()
    else:
        if not graph.ids:
            probe.notes["empty_graph"] = True
            return "accepted"
        a, b = rng.choice(graph.ids), rng.choice(graph.ids)
        out = p.route(str(b), start=str(a))
    if not out.ok:
        probe.notes["no_route"] = out.reason
        return "typed:NoRoute"
    route = out.route
    probe.stage = "mlr"
    p.mlr(route)
    probe.stage = "drive_plan"
    short = dataclasses.replace(route, legs=route.legs[:MAX_DRIVE_LEGS])
    p.start_drive(short)
    probe.stage = "start_pose"
    x, y, yaw = p.start_pose()
    probe.stage = "step"
    p.step(WorldState(0.0, x, y, yaw, 0.0))
    probe.stage = "pose_route"
    goal = route.legs[0].nodes[-1]
    out2 = p.route(str(goal), start=Pose(x + 0.3, y - 0.2, yaw))
    if not out2.ok:
        probe.notes["pose_no_route"] = out2.reason
    return "accepted"


def _project_frame(tb: list[traceback.FrameSummary]) -> traceback.FrameSummary | None:
    """The innermost frame in the project's own code (rndf, ssti_plan, maneuvers,
    controllers), not in the campaign or a library."""
    for fr in reversed(tb):
        rel = _rel(fr.filename)
        if rel.split("/")[0] in ("rndf", "ssti_plan", "maneuvers", "controllers"):
            return fr
    return None


def _rel(path: str) -> str:
    try:
        return Path(path).resolve().relative_to(REPO).as_posix()
    except ValueError:
        return path


def _where(fr: traceback.FrameSummary | None) -> str:
    return "-" if fr is None else f"{_rel(fr.filename)}:{fr.name}:{fr.lineno}"


def classify(stage: Callable[[FuzzInput, Probe], str], inp: FuzzInput,
             buf: Any = None) -> dict[str, Any]:
    """Run ``stage`` on ``inp`` and classify the outcome (see the module docstring)."""
    import rndf

    typed = typed_errors()
    probe = Probe(buf)
    t0 = time.perf_counter()
    res: dict[str, Any] = {"id": inp.id}
    try:
        result = stage(inp, probe)
        if isinstance(result, str) and result.startswith("typed:"):
            res.update(outcome="typed", error=result.split(":", 1)[1])
        else:
            res.update(outcome="accepted")
    except rndf.ParseError as exc:
        res.update(outcome="parse", error="ParseError", message=str(exc)[:300])
    except typed as exc:
        res.update(outcome="typed", error=type(exc).__name__, message=str(exc)[:300])
    except RecursionError as exc:
        res.update(_failure(exc))
    except BaseException as exc:  # noqa: BLE001 - everything else is the finding
        if isinstance(exc, KeyboardInterrupt):
            raise
        res.update(_failure(exc))
    res["stage"] = probe.stage
    res["elapsed_s"] = time.perf_counter() - t0
    if probe.notes:
        res["notes"] = {k: str(v)[:200] for k, v in probe.notes.items()}
    return res


def _failure(exc: BaseException) -> dict[str, Any]:
    tb = traceback.extract_tb(exc.__traceback__)
    cause = exc.__cause__ if isinstance(exc, Violation) else None
    name = type(exc).__name__
    if cause is not None:
        tb = traceback.extract_tb(cause.__traceback__) or tb
    last = tb[-1] if tb else None
    proj = _project_frame(tb)
    return {"outcome": "FAILURE", "error": name, "message": str(exc)[:300],
            "last_frame": _where(last), "where": _where(proj or last),
            "traceback": "".join(traceback.format_list(tb[-6:]))[-3000:]}


# ---- the worker pool ------------------------------------------------------------------------
def _worker_main(conn: Any, stage: Callable[[FuzzInput, Probe], str],
                 memory_limit: int | None, buf: Any) -> None:
    if memory_limit:
        try:
            import resource

            resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
        except (ImportError, ValueError, OSError):
            pass
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 1000))
    while True:
        try:
            inp = conn.recv()
        except EOFError:
            return
        if inp is None:
            return
        try:
            res = classify(stage, inp, buf)
        except MemoryError:
            res = {"id": inp.id, "outcome": "FAILURE", "error": "MemoryError",
                   "where": "-", "last_frame": "-", "stage": "?", "elapsed_s": 0.0}
        conn.send(res)


class _Worker:
    def __init__(self, ctx: Any, stage: Callable, memory_limit: int | None) -> None:
        self.conn, child = ctx.Pipe()
        self.stage = ctx.Array("c", 64, lock=False)
        self.proc = ctx.Process(target=_worker_main,
                                args=(child, stage, memory_limit, self.stage), daemon=True)
        self.proc.start()
        child.close()
        self.inp: FuzzInput | None = None
        self.t0 = 0.0

    def kill(self) -> None:
        self.proc.kill()
        self.proc.join(5)
        self.conn.close()


def run_inputs(inputs: Iterable[FuzzInput], stage: Callable[[FuzzInput, Probe], str] = pipeline,
               *, workers: int = 2, time_limit_s: float = DEFAULT_TIME_LIMIT_S,
               memory_limit: int | None = MEMORY_LIMIT_BYTES,
               on_result: Callable[[FuzzInput, dict[str, Any]], None] | None = None,
               ) -> list[tuple[FuzzInput, dict[str, Any]]]:
    """Run every input in a pool of worker processes (forked, reused); an input over the
    time limit is a HANG (its worker is killed and replaced), a worker that dies is a
    FAILURE. Returns (input, result) pairs in completion order."""
    ctx = mp.get_context("fork")
    pool = [_Worker(ctx, stage, memory_limit) for _ in range(max(1, workers))]
    it = iter(inputs)
    out: list[tuple[FuzzInput, dict[str, Any]]] = []
    exhausted = False

    def done(w: _Worker, res: dict[str, Any]) -> None:
        assert w.inp is not None
        out.append((w.inp, res))
        if on_result is not None:
            on_result(w.inp, res)
        w.inp = None

    try:
        while True:
            for i, w in enumerate(pool):
                if w.inp is None and not exhausted:
                    nxt = next(it, None)
                    if nxt is None:
                        exhausted = True
                        break
                    try:
                        w.conn.send(nxt)
                    except (BrokenPipeError, OSError):
                        w.kill()
                        pool[i] = w = _Worker(ctx, stage, memory_limit)
                        w.conn.send(nxt)
                    w.inp, w.t0 = nxt, time.perf_counter()
            busy = [w for w in pool if w.inp is not None]
            if not busy:
                break
            now = time.perf_counter()
            wait_s = max(0.0, min(w.t0 + time_limit_s for w in busy) - now)
            ready = mpc.wait([w.conn for w in busy], timeout=wait_s)
            for i, w in enumerate(pool):
                if w.inp is None:
                    continue
                if w.conn in ready:
                    try:
                        res = w.conn.recv()
                    except (EOFError, OSError):
                        w.proc.join(5)
                        code = w.proc.exitcode
                        res = {"id": w.inp.id, "outcome": "FAILURE",
                               "error": f"WorkerDied(exit {code})", "where": "-",
                               "last_frame": "-",
                               "stage": w.stage.value.decode(errors="replace") or "?",
                               "elapsed_s": time.perf_counter() - w.t0}
                        inp = w.inp
                        w.kill()
                        pool[i] = _Worker(ctx, stage, memory_limit)
                        pool[i].inp = inp
                        done(pool[i], res)
                        continue
                    done(w, res)
                elif time.perf_counter() - w.t0 >= time_limit_s:
                    inp = w.inp
                    hung_in = w.stage.value.decode(errors="replace") or "?"
                    w.kill()
                    pool[i] = _Worker(ctx, stage, memory_limit)
                    pool[i].inp = inp
                    done(pool[i], {"id": inp.id, "outcome": "HANG", "error": "Timeout",
                                   "message": f"over the {time_limit_s:g} s time limit",
                                   "where": "-", "last_frame": "-", "stage": hung_in,
                                   "elapsed_s": time.perf_counter() - w.t0})
    finally:
        for w in pool:
            try:
                w.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for w in pool:
            w.proc.join(2)
            if w.proc.is_alive():
                w.kill()
    return out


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
    return _rel(str(fuzzed if fuzzed in paths else paths[0]))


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
        "results_dir": _rel(str(run_dir)),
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
