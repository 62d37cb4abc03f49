"""Seeded line/token mutation operators of RNDF and MDF text (delete, duplicate, swap, move,
truncate, garbage, numbers, ids off by one, renumbering, copied and far points, duplicated
sections, removed ``end_*``, odd exits, checkpoints, speeds, widths, counts, keywords, CRLF,
long tokens) and the mutated inputs."""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterator

from benchmarks.fuzz.inputs import FuzzInput, Sources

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
