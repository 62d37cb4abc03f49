"""RNDF and MDF parsers (DARPA Urban Challenge formats, 2006/2007 spec, plus real-file deviations).

Tolerant by default: every deviation listed in docs/rndf.md becomes a :class:`ParseWarning`
(line, code, message) on the result; ``strict=True`` raises the first one as a
:class:`ParseError`. Real errors always raise :class:`ParseError` (file, line, offending text,
what was expected); no other exception type escapes and nothing is silently dropped without a
warning.

Parsing is two-phase: a structural pass over the token lines collects raw values into plain lists;
then all coordinates are projected in one vectorised pyproj call and the frozen model is built.
"""

from __future__ import annotations

import math
from math import isfinite
from pathlib import Path

import numpy as np

from rndf._gc import gc_paused
from rndf.errors import ParseError, ParseWarning
from rndf.frame import LOCAL_XY_RADIUS, LocalFrame, looks_local_xy
from rndf.ids import LaneId, SpotId, WaypointId
from rndf.lexer import TokenLine, tokenize
from rndf.model import (
    BOUNDARY_TYPES,
    FEET_TO_M,
    Checkpoint,
    Exit,
    Extension,
    Lane,
    Mission,
    Perimeter,
    RoadNetwork,
    Segment,
    SpeedLimit,
    Spot,
    Zone,
    make_waypoints,
)

#: Stanford "RNDF 1.1" keywords kept as :class:`Extension` (code ``nonstandard_keyword``)
STANFORD_KEYWORDS = frozenset(
    {
        "num_intersections", "num_crosswalks", "num_trafficlights", "speed_limit", "lane_type",
        "cross", "light", "crosswalk_width", "crosswalk_p1", "crosswalk_p2", "group_id",
        "position",
    }
)
#: Stanford block keywords and their terminators
STANFORD_BLOCKS = {
    "crosswalk": "end_crosswalk",
    "intersection": "end_intersection",
    "trafficlight": "end_trafficlight",
}

_STRUCTURE = frozenset(
    {
        "segment", "end_segment", "lane", "end_lane", "zone", "end_zone", "perimeter",
        "end_perimeter", "spot", "end_spot", "end_file",
    }
)

_MDF_KEYWORDS = frozenset(
    {
        "MDF_name", "RNDF", "RNDF_name", "format_version", "creation_date", "checkpoints",
        "num_checkpoints", "end_checkpoints", "speed_limits", "num_speed_limits",
        "end_speed_limits", "end_file",
    }
)

_HEADER_SCAN_LINES = 50
MAX_WARNINGS_PER_CODE = 1000
"""Warnings listed per code; one more says the rest are not (a file repeating one deviation
100,000 times must not hold 100,000 warning objects)."""
_MAX_DIGITS = 9
"""Longest accepted integer token (ids and counts); longer ones are malformed, which also keeps
Python's int() digit limit from ever raising."""
LOCAL_XY_LIMIT_M = 1e7
"""Largest coordinate accepted in a local x/y map [m] (beyond it differences lose precision)."""
_new_tuple = tuple.__new__  # builds an id named tuple without the Python-level __new__


def _decode(data: bytes, filename: str) -> tuple[str, bool]:
    """UTF-8 (with or without BOM), falling back to Latin-1; returns (text, was_fallback)."""
    try:
        return data.decode("utf-8-sig"), False
    except UnicodeDecodeError:
        return data.decode("latin-1"), True


def _detect(tokens: list[TokenLine]) -> str | None:
    """``"rndf"``, ``"mdf"`` or None from the first keywords of the file."""
    for _, toks in tokens[:_HEADER_SCAN_LINES]:
        k = toks[0]
        if k == "RNDF_name":
            return "rndf"
        if k == "MDF_name":
            return "mdf"
        if k in ("segment", "lane", "checkpoints", "speed_limits"):
            return None
    return None


def _not_a_file(kind: str, filename: str, tokens: list[TokenLine]) -> ParseError:
    line, text = (tokens[0][0], " ".join(tokens[0][1])) if tokens else (1, "")
    other = _detect(tokens)
    if other is not None and other != kind:
        hint = f"; this looks like an {other.upper()}"
    else:
        hint = ""
    first_kw = "RNDF_name" if kind == "rndf" else "MDF_name"
    return ParseError(
        f"not an {kind.upper()}: no {first_kw!r} header{hint}",
        file=filename, line=line, text=text[:80], expected=f"{first_kw!r} near the start",
        code="not_" + kind,
    )


class _Base:
    """Shared token-walking and diagnostics."""

    def __init__(self, tokens: list[TokenLine], filename: str, strict: bool,
                 warnings: list[ParseWarning]) -> None:
        self.t = tokens
        self.i = 0
        self.n = len(tokens)
        self.file = filename
        self.strict = strict
        self.warnings = warnings
        self._once: set[str] = set()
        self._per_code: dict[str, int] = {}

    # -- diagnostics -----------------------------------------------------------------------
    def err(self, line: int, message: str, text: str = "", expected: str = "",
            code: str = "error") -> ParseError:
        return ParseError(message, file=self.file, line=line, text=text, expected=expected,
                          code=code)

    def warn(self, line: int, code: str, message: str) -> None:
        if self.strict:
            raise ParseError(f"{message} [{code}]", file=self.file, line=line, code=code,
                             expected="strict DARPA RNDF/MDF syntax")
        n = self._per_code.get(code, 0) + 1
        self._per_code[code] = n
        if n <= MAX_WARNINGS_PER_CODE:
            self.warnings.append(ParseWarning(line, code, message))
        elif n == MAX_WARNINGS_PER_CODE + 1:
            self.warnings.append(ParseWarning(
                line, code, f"more {code} warnings from this line on are not listed (the "
                f"first {MAX_WARNINGS_PER_CODE} are)"))

    def element_count(self, owner: str, key: str, declared: tuple[int, int] | None,
                      actual: int, line: int, unit: str = "") -> None:
        """Warn when a header count (``declared``: its line and value) is missing or disagrees
        with the ``actual`` number of elements of ``owner`` (opened at ``line``)."""
        if declared is None:
            self.warn(line, "missing_header", f"{owner} has no '{key}'")
        elif declared[1] != actual:
            tail = f" {unit}" if unit else ""
            self.warn(declared[0], "count_mismatch",
                      f"{owner}: {key} says {declared[1]} but it has {actual}{tail}")

    def warn_once(self, line: int, code: str, key: str, message: str) -> None:
        if key not in self._once:
            self._once.add(key)
            self.warn(line, code, message)

    # -- values ----------------------------------------------------------------------------
    def need(self, line: int, toks: list[str], n: int, what: str) -> None:
        if len(toks) != n:
            raise self.err(
                line,
                f"{toks[0]!r} takes {n - 1} value{'s' if n != 2 else ''}, got {len(toks) - 1}",
                text=" ".join(toks), expected=what,
            )

    def integer(self, line: int, tok: str, what: str, minimum: int = 1) -> int:
        if not (tok.isascii() and tok.isdigit() and len(tok) <= _MAX_DIGITS):
            raise self.err(line, f"malformed {what} {tok!r}", text=tok,
                           expected=f"an integer >= {minimum}")
        v = int(tok)
        if v < minimum:
            raise self.err(line, f"{what} {tok!r} out of range", text=tok,
                           expected=f"an integer >= {minimum}")
        return v

    def number(self, line: int, tok: str, what: str) -> float:
        try:
            v = float(tok)
        except ValueError:
            raise self.err(line, f"non-numeric {what} {tok!r}", text=tok,
                           expected="a decimal number") from None
        if not math.isfinite(v) or "_" in tok:
            raise self.err(line, f"non-numeric {what} {tok!r}", text=tok,
                           expected="a finite decimal number")
        return v

    def wid(self, line: int, tok: str) -> WaypointId:
        parts = tok.split(".")
        if (len(parts) == 3 and tok.isascii() and all(p.isdigit() for p in parts)
                and max(map(len, parts)) <= _MAX_DIGITS):
            w = _new_tuple(WaypointId, (int(parts[0]), int(parts[1]), int(parts[2])))
            if w.a > 0 and w.c > 0:
                return w
        raise self.err(line, f"malformed waypoint id {tok!r}", text=tok,
                       expected="a waypoint id M.N.P of positive integers (Z.0.P for a "
                       "perimeter point)")

    def pair_id(self, line: int, tok: str, what: str) -> tuple[int, int]:
        parts = tok.split(".")
        if (len(parts) == 2 and tok.isascii() and parts[0].isdigit() and parts[1].isdigit()
                and max(map(len, parts)) <= _MAX_DIGITS):
            a, b = int(parts[0]), int(parts[1])
            if a > 0:
                return a, b
        raise self.err(line, f"malformed {what} id {tok!r}", text=tok,
                       expected=f"a {what} id M.N of positive integers")

    def text_value(self, line: int, toks: list[str]) -> str:
        if len(toks) == 1:
            self.warn(line, "empty_value", f"{toks[0]!r} has no value")
            return ""
        return " ".join(toks[1:])

    def extension(self, line: int, toks: list[str], where: str) -> Extension:
        """A non-DARPA keyword (a Stanford block is read up to its terminator)."""
        k = toks[0]
        if k in STANFORD_KEYWORDS or k in STANFORD_BLOCKS:
            self.warn_once(line, "nonstandard_keyword", k,
                           f"non-DARPA keyword {k!r} (Stanford RNDF 1.1 extension) kept verbatim")
        else:
            if self.strict:
                raise self.err(line, f"unknown keyword {k!r} in {where}", text=" ".join(toks),
                               expected="a DARPA RNDF/MDF keyword", code="unknown_keyword")
            self.warn(line, "unknown_keyword", f"unknown keyword {k!r} in {where}, kept verbatim")
        end = STANFORD_BLOCKS.get(k)
        if end is None:
            return Extension(k, tuple(toks[1:]), (), line)
        children: list[Extension] = []
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing {end!r} for {k} {' '.join(toks[1:])}",
                               text=" ".join(toks), expected=end)
            ln, ts = self.t[self.i]
            self.i += 1
            if ts[0] == end:
                return Extension(k, tuple(toks[1:]), tuple(children), line)
            if ts[0] in _STRUCTURE:
                raise self.err(ln, f"missing {end!r} for {k} {' '.join(toks[1:])} "
                               f"(opened at line {line})", text=" ".join(ts), expected=end)
            if ts[0] in STANFORD_BLOCKS:
                children.append(self.extension(ln, ts, f"{k} block"))
            else:
                self.warn_once(ln, "nonstandard_keyword", ts[0],
                               f"non-DARPA keyword {ts[0]!r} kept verbatim")
                children.append(Extension(ts[0], tuple(ts[1:]), (), ln))


# ================================================================================ RNDF


class _RawLane:
    __slots__ = ("id", "line", "pts", "width_ft", "left", "right", "cps", "stops", "exits",
                 "ext", "declared")

    def __init__(self, lid: LaneId, line: int) -> None:
        self.id = lid
        self.line = line
        self.pts: list[int] = []
        self.width_ft: float | None = None
        self.left: str | None = None
        self.right: str | None = None
        self.cps: list[tuple[int, WaypointId, int]] = []
        self.stops: list[tuple[WaypointId, int]] = []
        self.exits: list[tuple[WaypointId, WaypointId, int]] = []
        self.ext: list[Extension] = []
        self.declared: int | None = None


class _RndfParser(_Base):
    def __init__(self, tokens, filename, strict, warnings) -> None:
        super().__init__(tokens, filename, strict, warnings)
        # all coordinates, in file order
        self.ids: list[WaypointId] = []
        self.c1: list[float] = []
        self.c2: list[float] = []
        self.lines: list[int] = []

    # -- points ----------------------------------------------------------------------------
    def point(self, line: int, toks: list[str], owner: tuple[int, int], what: str) -> int:
        """Record a point line ``ID LAT LON`` (fast path; anything odd goes to
        :meth:`point_error`). Returns the point's index."""
        if len(toks) == 3:
            tok = toks[0]
            p = tok.split(".")
            if len(p) == 3:
                try:
                    a = int(p[0])
                    b = int(p[1])
                    c = int(p[2])
                    v1 = float(toks[1])
                    v2 = float(toks[2])
                except ValueError:
                    pass
                else:
                    if (a == owner[0] and b == owner[1] and c > 0 and isfinite(v1 + v2)
                            and tok.isascii() and tok.replace(".", "").isdigit()):
                        self.ids.append(_new_tuple(WaypointId, (a, b, c)))
                        self.c1.append(v1)
                        self.c2.append(v2)
                        self.lines.append(line)
                        return len(self.lines) - 1
        raise self.point_error(line, toks, owner, what)

    def points(self, raw: list[TokenLine], owner: tuple[int, int], what: str) -> list[int]:
        """Record the point lines ``ID LAT LON`` of one lane/perimeter/spot in bulk.

        The common case (well-formed ids ``a.b.P`` and finite numbers) is checked with a few
        C-level operations per list; anything else falls back to :meth:`point`, line by line,
        which accepts or raises the precise error. Returns the points' indices.
        """
        if not raw:
            return []
        n0 = len(self.ids)
        toks = [ts for _, ts in raw]
        fast = False
        if set(map(len, toks)) == {3}:
            prefix = f"{owner[0]}.{owner[1]}."
            cut = len(prefix)
            ids_tok = [ts[0] for ts in toks]
            rests = [t[cut:] for t in ids_tok]
            joined = "".join(rests)
            if ([t[:cut] for t in ids_tok].count(prefix) == len(ids_tok)
                    and joined.isascii() and joined.isdigit() and min(map(len, rests)) > 0
                    and max(map(len, rests)) <= _MAX_DIGITS):
                try:
                    v1 = list(map(float, [ts[1] for ts in toks]))
                    v2 = list(map(float, [ts[2] for ts in toks]))
                except ValueError:
                    pass
                else:
                    cs = list(map(int, rests))
                    fast = min(cs) > 0 and isfinite(sum(v1) + sum(v2))
        if not fast:
            return [self.point(ln, ts, owner, what) for ln, ts in raw]
        a, b = owner
        self.ids.extend([_new_tuple(WaypointId, (a, b, c)) for c in cs])
        self.c1.extend(v1)
        self.c2.extend(v2)
        self.lines.extend([ln for ln, _ in raw])
        return list(range(n0, len(self.ids)))

    def point_error(self, line: int, toks: list[str], owner: tuple[int, int],
                    what: str) -> ParseError:
        """The precise error for a point line that failed the fast path."""
        if len(toks) != 3:
            return self.err(line, f"malformed {what} line", text=" ".join(toks),
                            expected=f"{what} id, latitude and longitude")
        try:
            w = self.wid(line, toks[0])
            if (w.a, w.b) != owner:
                return self.err(line, f"{what} {w} does not belong to {owner[0]}.{owner[1]}",
                                text=toks[0], expected=f"an id {owner[0]}.{owner[1]}.P")
            self.number(line, toks[1], "latitude")
            self.number(line, toks[2], "longitude")
        except ParseError as e:
            return e
        return self.err(line, f"malformed {what} line", text=" ".join(toks),  # pragma: no cover
                        expected=f"{what} id, latitude and longitude")

    def check_unique(self) -> set[WaypointId]:
        """The set of all point ids; ParseError naming the line of a duplicate."""
        known = set(self.ids)
        if len(known) != len(self.ids):
            first: dict[WaypointId, int] = {}
            for w, ln in zip(self.ids, self.lines, strict=True):
                if w in first:
                    raise self.err(ln, f"duplicate point id {w} (first at line {first[w]})",
                                   text=str(w), expected="a unique waypoint id")
                first[w] = ln
        return known

    def check_sequence(self, idxs: list[int], label: str, line: int) -> None:
        for k, idx in enumerate(idxs, 1):
            if self.ids[idx].c != k:
                self.warn(self.lines[idx], "ids_not_sequential",
                          f"{label}: point {self.ids[idx]} is number {k} in the list")
                return

    def check_distinct(self, idxs: list[int], label: str, line: int) -> None:
        """A lane needs two distinct positions (a direction and a length): ParseError naming
        the lane's line otherwise. A waypoint at the same position as the one before it is
        kept and warned ``duplicate_consecutive_points`` (later stages skip the empty piece)."""
        c1, c2 = self.c1, self.c2
        dup = [k for k in range(1, len(idxs))
               if c1[idxs[k]] == c1[idxs[k - 1]] and c2[idxs[k]] == c2[idxs[k - 1]]]
        if len(idxs) - len(dup) < 2:
            n = len(idxs)
            what = "a single waypoint" if n == 1 else f"{n} waypoints all at one position"
            raise self.err(line, f"{label} has {what}: a lane needs two distinct positions "
                           "to have a direction and a length", text=f"lane {label[5:]}",
                           expected="at least two waypoints at different positions",
                           code="degenerate_lane")
        if dup:
            first = idxs[dup[0]]
            self.warn(self.lines[first], "duplicate_consecutive_points",
                      f"{label}: {len(dup)} waypoint(s) at the same position as the one before "
                      f"(first {self.ids[first]}); the empty piece is skipped")

    # -- structure -------------------------------------------------------------------------
    def parse(self) -> RoadNetwork:
        header: dict[str, tuple[int, str]] = {}
        top_ext: list[Extension] = []
        segments: list[tuple] = []
        zones: list[tuple] = []
        ended = False
        seg_ids: dict[int, int] = {}
        start_line = self.t[0][0] if self.t else 1
        while self.i < self.n:
            line, toks = self.t[self.i]
            self.i += 1
            k = toks[0]
            if ended:
                raise self.err(line, "content after 'end_file'", text=" ".join(toks),
                               expected="nothing after end_file")
            if k == "segment" or k == "zone":
                self.need(line, toks, 2, f"a {k} id")
                number = self.integer(line, toks[1], f"{k} id")
                if number in seg_ids:
                    raise self.err(line, f"duplicate segment/zone id {number} "
                                   f"(first at line {seg_ids[number]})", text=toks[1],
                                   expected="unique segment and zone ids")
                seg_ids[number] = line
                if k == "segment":
                    segments.append(self.segment(line, toks))
                else:
                    zones.append(self.zone(line, toks))
            elif k == "end_file":
                ended = True
            elif k in ("RNDF_name", "num_segments", "num_zones", "format_version",
                       "creation_date"):
                if segments or zones:
                    self.warn(line, "misplaced_header",
                              f"header keyword {k!r} after the first segment/zone")
                if k in header:
                    raise self.err(line, f"duplicate header keyword {k!r} "
                                   f"(first at line {header[k][0]})", text=" ".join(toks),
                                   expected="each header keyword once")
                header[k] = (line, self.text_value(line, toks))
            elif k in _STRUCTURE:
                raise self.err(line, f"unexpected {k!r} at top level", text=" ".join(toks),
                               expected="segment, zone or end_file")
            elif k[0].isdigit():
                raise self.err(line, "waypoint outside a lane, perimeter or spot",
                               text=" ".join(toks), expected="segment, zone or end_file")
            else:
                top_ext.append(self.extension(line, toks, "the file header"))
        last_line = self.t[-1][0] if self.t else 1
        if "RNDF_name" not in header:
            raise _not_a_file("rndf", self.file, self.t)
        if not ended:
            self.warn(last_line, "missing_end_file", "no 'end_file' at the end of the file")
        for k in ("num_segments", "num_zones"):
            if k not in header:
                self.warn(start_line, "missing_header", f"header has no {k!r}")
        self.check_count(header, "num_segments", len(segments), "segments")
        self.check_count(header, "num_zones", len(zones), "zones")
        return self.build(header, segments, zones, top_ext)

    def check_count(self, header, key: str, actual: int, what: str) -> None:
        if key in header:
            line, value = header[key]
            declared = self.integer(line, value, key, minimum=0) if value else None
            if declared is not None and declared != actual:
                self.warn(line, "count_mismatch",
                          f"{key} says {declared} but the file has {actual} {what}")

    def segment(self, line: int, toks: list[str]) -> tuple:
        self.need(line, toks, 2, "a segment id")
        sid = self.integer(line, toks[1], "segment id")
        name: str | None = None
        declared: tuple[int, int] | None = None
        lanes: list[_RawLane] = []
        ext: list[Extension] = []
        lane_ids: dict[LaneId, int] = {}
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_segment' for segment {sid}",
                               text=" ".join(toks), expected="end_segment")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k == "end_segment":
                break
            if k == "lane":
                lane = self.lane(ln, ts, sid)
                if lane.id in lane_ids:
                    raise self.err(ln, f"duplicate lane {lane.id} (first at line "
                                   f"{lane_ids[lane.id]})", text=ts[1],
                                   expected="a unique lane id")
                lane_ids[lane.id] = ln
                lanes.append(lane)
            elif k == "num_lanes":
                self.need(ln, ts, 2, "the number of lanes")
                declared = (ln, self.integer(ln, ts[1], "num_lanes", minimum=0))
            elif k == "segment_name":
                name = self.text_value(ln, ts)
            elif k in _STRUCTURE or k[0].isdigit():
                what = "waypoint" if k[0].isdigit() else repr(k)
                raise self.err(ln, f"missing 'end_segment' for segment {sid} (opened at line "
                               f"{line}) before {what}", text=" ".join(ts),
                               expected="lane, end_segment")
            else:
                ext.append(self.extension(ln, ts, f"segment {sid}"))
        self.element_count(f"segment {sid}", "num_lanes", declared, len(lanes), line, "lanes")
        if not lanes:
            self.warn(line, "empty_segment", f"segment {sid} has no lanes")
        return (sid, name, lanes, ext, line)

    def lane(self, line: int, toks: list[str], sid: int) -> _RawLane:
        self.need(line, toks, 2, "a lane id")
        a, b = self.pair_id(line, toks[1], "lane")
        if a != sid or b == 0:
            raise self.err(line, f"lane {toks[1]} does not belong to segment {sid}",
                           text=toks[1], expected=f"a lane id {sid}.N with N >= 1")
        lane = _RawLane(LaneId(a, b), line)
        owner = (a, b)
        praw: list[TokenLine] = []
        t = self.t
        label = f"lane {lane.id}"
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_lane' for lane {lane.id}",
                               text=" ".join(toks), expected="end_lane")
            ln, ts = t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                # take the whole run of point lines at once (they are the bulk of a file)
                j = start = self.i - 1
                n = self.n
                while j < n and t[j][1][0][0].isdigit():
                    j += 1
                praw.extend(t[start:j])
                self.i = j
            elif k == "end_lane":
                break
            elif k == "exit":
                self.need(ln, ts, 3, "exit waypoint id and entry waypoint id")
                lane.exits.append((self.wid(ln, ts[1]), self.wid(ln, ts[2]), ln))
            elif k == "checkpoint":
                self.need(ln, ts, 3, "waypoint id and checkpoint number")
                lane.cps.append((self.integer(ln, ts[2], "checkpoint id"), self.wid(ln, ts[1]),
                                 ln))
            elif k == "stop":
                self.need(ln, ts, 2, "a waypoint id")
                lane.stops.append((self.wid(ln, ts[1]), ln))
            elif k == "lane_width":
                self.need(ln, ts, 2, "the lane width in feet")
                lane.width_ft = self.width(ln, ts[1], label)
            elif k == "left_boundary" or k == "right_boundary":
                self.need(ln, ts, 2, "a boundary type")
                if ts[1] not in BOUNDARY_TYPES:
                    self.warn(ln, "unknown_boundary",
                              f"{label}: unknown boundary type {ts[1]!r} kept verbatim")
                if k == "left_boundary":
                    lane.left = ts[1]
                else:
                    lane.right = ts[1]
            elif k == "num_waypoints":
                self.need(ln, ts, 2, "the number of waypoints")
                lane.declared = self.integer(ln, ts[1], "num_waypoints", minimum=0)
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_lane' for lane {lane.id} (opened at line "
                               f"{line}) before {k!r}", text=" ".join(ts),
                               expected="a waypoint or end_lane")
            else:
                lane.ext.append(self.extension(ln, ts, label))
        pts = lane.pts = self.points(praw, owner, "waypoint")
        self.element_count(label, "num_waypoints",
                           None if lane.declared is None else (line, lane.declared), len(pts), line)
        if not pts:
            raise self.err(line, f"{label} has no waypoints", text=" ".join(toks),
                           expected="at least one waypoint line M.N.P LAT LON")
        if lane.width_ft is None:
            self.warn(line, "missing_lane_width",
                      f"{label} has no lane_width (the default width is used)")
        self.check_sequence(pts, label, line)
        self.check_distinct(pts, label, line)
        return lane

    def width(self, line: int, tok: str, label: str) -> float:
        v = self.number(line, tok, "width")
        if v < 0:
            raise self.err(line, f"negative width {tok!r}", text=tok, expected="a width >= 0 ft")
        if v != int(v):
            self.warn_once(line, "non_integer_width", "non_integer_width",
                           f"{label}: width {tok} ft is not an integer")
        if v == 0:
            self.warn(line, "zero_width", f"{label}: width 0 means unknown; the default is used")
        return v

    def zone(self, line: int, toks: list[str]) -> tuple:
        self.need(line, toks, 2, "a zone id")
        zid = self.integer(line, toks[1], "zone id")
        name: str | None = None
        declared: tuple[int, int] | None = None
        perimeter: tuple | None = None
        spots: list[tuple] = []
        ext: list[Extension] = []
        spot_ids: dict[int, int] = {}
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_zone' for zone {zid}", text=" ".join(toks),
                               expected="end_zone")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k == "end_zone":
                break
            if k == "perimeter":
                if perimeter is not None:
                    raise self.err(ln, f"zone {zid} has a second perimeter (first at line "
                                   f"{perimeter[3]})", text=" ".join(ts),
                                   expected="one perimeter per zone")
                perimeter = self.perimeter(ln, ts, zid)
            elif k == "spot":
                s = self.spot(ln, ts, zid)
                if s[0].spot in spot_ids:
                    raise self.err(ln, f"duplicate spot {s[0]} (first at line "
                                   f"{spot_ids[s[0].spot]})", text=ts[1],
                                   expected="a unique spot id")
                spot_ids[s[0].spot] = ln
                spots.append(s)
            elif k == "num_spots":
                self.need(ln, ts, 2, "the number of spots")
                declared = (ln, self.integer(ln, ts[1], "num_spots", minimum=0))
            elif k == "zone_name":
                name = self.text_value(ln, ts)
            elif k in _STRUCTURE or k[0].isdigit():
                what = "a point" if k[0].isdigit() else repr(k)
                raise self.err(ln, f"missing 'end_zone' for zone {zid} (opened at line {line}) "
                               f"before {what}", text=" ".join(ts),
                               expected="perimeter, spot or end_zone")
            else:
                ext.append(self.extension(ln, ts, f"zone {zid}"))
        self.element_count(f"zone {zid}", "num_spots", declared, len(spots), line, "spots")
        if perimeter is None:
            self.warn(line, "zone_without_perimeter", f"zone {zid} has no perimeter")
            perimeter = (zid, [], [], line, [])
        return (zid, name, perimeter, spots, ext, line)

    def perimeter(self, line: int, toks: list[str], zid: int) -> tuple:
        self.need(line, toks, 2, "a perimeter id Z.0")
        a, b = self.pair_id(line, toks[1], "perimeter")
        if a != zid or b != 0:
            raise self.err(line, f"perimeter {toks[1]} does not belong to zone {zid}",
                           text=toks[1], expected=f"perimeter id {zid}.0")
        praw: list[TokenLine] = []
        exits: list[tuple[WaypointId, WaypointId, int]] = []
        ext: list[Extension] = []
        declared: int | None = None
        owner = (zid, 0)
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_perimeter' for perimeter {zid}.0",
                               text=" ".join(toks), expected="end_perimeter")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                praw.append((ln, ts))
            elif k == "end_perimeter":
                break
            elif k == "exit":
                self.need(ln, ts, 3, "exit perimeter point id and entry waypoint id")
                exits.append((self.wid(ln, ts[1]), self.wid(ln, ts[2]), ln))
            elif k == "num_perimeterpoints":
                self.need(ln, ts, 2, "the number of perimeter points")
                declared = self.integer(ln, ts[1], "num_perimeterpoints", minimum=0)
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_perimeter' for perimeter {zid}.0 (opened at "
                               f"line {line}) before {k!r}", text=" ".join(ts),
                               expected="a perimeter point or end_perimeter")
            else:
                ext.append(self.extension(ln, ts, f"perimeter {zid}.0"))
        label = f"perimeter {zid}.0"
        pts = self.points(praw, owner, "perimeter point")
        self.element_count(label, "num_perimeterpoints",
                           None if declared is None else (line, declared), len(pts), line)
        self.check_sequence(pts, label, line)
        return (zid, pts, exits, line, ext)

    def spot(self, line: int, toks: list[str], zid: int) -> tuple:
        self.need(line, toks, 2, "a spot id Z.S")
        a, b = self.pair_id(line, toks[1], "spot")
        if a != zid or b == 0:
            raise self.err(line, f"spot {toks[1]} does not belong to zone {zid}", text=toks[1],
                           expected=f"a spot id {zid}.S with S >= 1")
        sid = SpotId(a, b)
        label = f"spot {sid}"
        praw: list[TokenLine] = []
        cps: list[tuple[int, WaypointId, int]] = []
        ext: list[Extension] = []
        width_ft: float | None = None
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_spot' for {label}", text=" ".join(toks),
                               expected="end_spot")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                praw.append((ln, ts))
            elif k == "end_spot":
                break
            elif k == "spot_width":
                self.need(ln, ts, 2, "the spot width in feet")
                width_ft = self.width(ln, ts[1], label)
            elif k == "checkpoint":
                self.need(ln, ts, 3, "waypoint id and checkpoint number")
                cps.append((self.integer(ln, ts[2], "checkpoint id"), self.wid(ln, ts[1]), ln))
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_spot' for {label} (opened at line {line}) "
                               f"before {k!r}", text=" ".join(ts),
                               expected="a spot waypoint or end_spot")
            else:
                ext.append(self.extension(ln, ts, label))
        pts = self.points(praw, (a, b), "spot waypoint")
        if len(pts) != 2:
            if not pts:
                raise self.err(line, f"{label} has no waypoints", text=" ".join(toks),
                               expected="two spot waypoints")
            self.warn(line, "spot_waypoint_count",
                      f"{label} has {len(pts)} waypoints (the spec says 2)")
        self.check_sequence(pts, label, line)
        return (sid, width_ft, pts, cps, ext, line)

    # -- build -----------------------------------------------------------------------------
    def build(self, header, segments, zones, top_ext) -> RoadNetwork:
        c1 = np.asarray(self.c1, dtype=float)
        c2 = np.asarray(self.c2, dtype=float)
        local = looks_local_xy(c1, c2)
        if local:
            frame = LocalFrame.local_xy()
            self.warn(self.lines[0] if self.lines else 1, "local_xy_coordinates",
                      "coordinates are local x/y metres, not latitude/longitude "
                      "(first column = x east, second = y north)")
            xs, ys = c1, c2
            big = (np.abs(c1) > LOCAL_XY_LIMIT_M) | (np.abs(c2) > LOCAL_XY_LIMIT_M)
            if big.any():
                j = int(np.argmax(big))
                raise self.err(self.lines[j], f"coordinate out of range at {self.ids[j]}: "
                               f"{self.c1[j]} {self.c2[j]}", text=f"{self.c1[j]} {self.c2[j]}",
                               expected=f"local x/y within +-{LOCAL_XY_LIMIT_M:g} m")
        else:
            bad = (np.abs(c1) > 90.0) | (np.abs(c2) > 180.0)
            if bad.any():
                j = int(np.argmax(bad))
                raise self.err(self.lines[j], f"coordinate out of range at {self.ids[j]}: "
                               f"{self.c1[j]} {self.c2[j]}", text=f"{self.c1[j]} {self.c2[j]}",
                               expected="latitude in [-90, 90] and longitude in [-180, 180]")
            far = np.zeros(c1.shape, dtype=bool)
            if c1.size:
                m1, m2 = np.median(c1), np.median(c2)
                far = (np.abs(c1 - m1) > LOCAL_XY_RADIUS) | (np.abs(c2 - m2) > LOCAL_XY_RADIUS)
            # centre on the map proper: outliers (warned below) must not move the frame
            frame = LocalFrame.centred_on(c1[~far], c2[~far])
            xs, ys = frame.to_local(c1, c2)
            if c1.size:
                bad = ~(np.isfinite(xs) & np.isfinite(ys))
                if bad.any():
                    j = int(np.argmax(bad))
                    raise self.err(self.lines[j], f"coordinate of {self.ids[j]} cannot be "
                                   f"projected: {self.c1[j]} {self.c2[j]}",
                                   text=f"{self.c1[j]} {self.c2[j]}",
                                   expected="a point within a few degrees of the map")
                for j in np.nonzero(far)[0][:20].tolist():
                    self.warn(self.lines[j], "outlier_coordinate",
                              f"{self.ids[j]} at {self.c1[j]} {self.c2[j]} is more than 1 degree "
                              "from the rest of the map")
        if local:
            pts = make_waypoints(self.ids, None, None, xs.tolist(), ys.tolist(), self.lines)
        else:
            pts = make_waypoints(self.ids, self.c1, self.c2, xs.tolist(), ys.tolist(),
                                 self.lines)
        known = self.check_unique()
        cp_seen: dict[int, int] = {}

        def exits_of(raw, label: str) -> tuple[Exit, ...]:
            out = []
            for f, t, ln in raw:
                missing = [w for w in (f, t) if w not in known]
                if missing:
                    self.ref_warn(ln, "exit", label, missing)
                    continue
                out.append(Exit(f, t, ln))
            return tuple(out)

        def cps_of(raw, label: str) -> tuple[Checkpoint, ...]:
            out = []
            for cid, w, ln in raw:
                if w not in known:
                    self.ref_warn(ln, "checkpoint", label, [w])
                    continue
                if cid in cp_seen:
                    self.warn(ln, "duplicate_checkpoint",
                              f"checkpoint {cid} is defined again (first at line {cp_seen[cid]})")
                else:
                    cp_seen[cid] = ln
                out.append(Checkpoint(cid, w, ln))
            return tuple(out)

        segs = []
        for sid, name, lanes, ext, line in segments:
            out_lanes = []
            for rl in lanes:
                label = f"lane {rl.id}"
                stops = []
                for w, ln in rl.stops:
                    if w not in known:
                        self.ref_warn(ln, "stop", label, [w])
                        continue
                    stops.append(w)
                width_m = rl.width_ft * FEET_TO_M if rl.width_ft else None
                out_lanes.append(Lane(
                    id=rl.id, waypoints=tuple(pts[j] for j in rl.pts), width_m=width_m,
                    left_boundary=rl.left, right_boundary=rl.right,
                    checkpoints=cps_of(rl.cps, label), stops=tuple(stops),
                    exits=exits_of(rl.exits, label), width_ft=rl.width_ft,
                    extensions=tuple(rl.ext), line=rl.line,
                ))
            segs.append(Segment(sid, name, tuple(out_lanes), tuple(ext), line))
        out_zones = []
        for zid, name, per, spots, ext, line in zones:
            pzid, ppts, pexits, pline, pext = per
            perimeter = Perimeter(pzid, tuple(pts[j] for j in ppts),
                                  exits_of(pexits, f"perimeter {zid}.0"), tuple(pext), pline)
            out_spots = []
            for sid, width_ft, spts, cps, sext, sline in spots:
                out_spots.append(Spot(
                    id=sid, width_m=width_ft * FEET_TO_M if width_ft else None,
                    waypoints=tuple(pts[j] for j in spts), checkpoints=cps_of(cps, f"spot {sid}"),
                    width_ft=width_ft, extensions=tuple(sext), line=sline,
                ))
            out_zones.append(Zone(zid, name, perimeter, tuple(out_spots), tuple(ext), line))
        return RoadNetwork(
            name=header["RNDF_name"][1],
            format_version=header.get("format_version", (0, None))[1],
            creation_date=header.get("creation_date", (0, None))[1],
            segments=tuple(segs),
            zones=tuple(out_zones),
            frame=frame,
            warnings=tuple(self.warnings),
            source=self.file,
            extensions=tuple(top_ext),
        )

    def ref_warn(self, line: int, what: str, label: str, missing: list[WaypointId]) -> None:
        names = ", ".join(str(w) for w in missing)
        if self.strict:
            raise self.err(line, f"{what} in {label} refers to unknown waypoint {names}",
                           text=names, expected="an existing waypoint or perimeter point id",
                           code="unknown_waypoint")
        self.warn(line, "unknown_waypoint",
                  f"{what} in {label} refers to unknown waypoint {names}; dropped")


# ================================================================================= MDF


class _MdfParser(_Base):
    def parse(self) -> Mission:
        header: dict[str, tuple[int, str]] = {}
        checkpoints: list[int] = []
        cp_lines: list[int] = []
        limits: list[SpeedLimit] = []
        sections: dict[str, int] = {}
        ended = False
        last_line = self.t[-1][0] if self.t else 1
        while self.i < self.n:
            line, toks = self.t[self.i]
            self.i += 1
            k = toks[0]
            if ended:
                raise self.err(line, "content after 'end_file'", text=" ".join(toks),
                               expected="nothing after end_file")
            if k in ("MDF_name", "RNDF", "RNDF_name", "format_version", "creation_date"):
                key = "RNDF" if k == "RNDF_name" else k
                if k == "RNDF_name":
                    self.warn(line, "rndf_name_keyword",
                              "'RNDF_name' used instead of 'RNDF' (Cornell MDFs)")
                if key in header:
                    raise self.err(line, f"duplicate header keyword {k!r} (first at line "
                                   f"{header[key][0]})", text=" ".join(toks),
                                   expected="each header keyword once")
                if sections:
                    raise self.err(line, f"header keyword {k!r} after the checkpoints",
                                   text=" ".join(toks), expected="speed_limits or end_file")
                header[key] = (line, self.text_value(line, toks))
            elif k == "checkpoints":
                if "checkpoints" in sections:
                    raise self.err(line, "second 'checkpoints' section", text=k,
                                   expected="one checkpoints section")
                sections[k] = line
                self.checkpoints(line, checkpoints, cp_lines)
            elif k == "speed_limits":
                if "speed_limits" in sections:
                    raise self.err(line, "second 'speed_limits' section", text=k,
                                   expected="one speed_limits section")
                sections[k] = line
                self.speed_limits(line, limits)
            elif k == "end_file":
                ended = True
            elif k[0].isdigit():
                raise self.err(line, "value outside the checkpoints/speed_limits sections",
                               text=" ".join(toks), expected="checkpoints, speed_limits or "
                               "end_file")
            elif k.startswith("end_") or k.startswith("num_"):
                raise self.err(line, f"unexpected {k!r}", text=" ".join(toks),
                               expected="checkpoints, speed_limits or end_file")
            else:
                self.extension(line, toks, "the MDF")
        if "MDF_name" not in header:
            raise _not_a_file("mdf", self.file, self.t)
        if "RNDF" not in header:
            self.warn(header["MDF_name"][0], "missing_header", "MDF has no 'RNDF' line")
        if "checkpoints" not in sections:
            raise self.err(last_line, "MDF has no 'checkpoints' section", text="",
                           expected="checkpoints ... end_checkpoints")
        if "speed_limits" not in sections:
            self.warn(last_line, "missing_speed_limits", "MDF has no 'speed_limits' section")
        if not ended:
            self.warn(last_line, "missing_end_file", "no 'end_file' at the end of the file")
        return Mission(
            name=header["MDF_name"][1],
            rndf_name=header.get("RNDF", (0, ""))[1],
            checkpoints=tuple(checkpoints),
            speed_limits=tuple(limits),
            format_version=header.get("format_version", (0, None))[1],
            creation_date=header.get("creation_date", (0, None))[1],
            warnings=tuple(self.warnings),
            source=self.file,
            checkpoint_lines=tuple(cp_lines),
        )

    def section(self, line: int, name: str, count_kw: str, end_kw: str):
        """Yields the value lines of a section; checks the count line and the terminator."""
        declared: tuple[int, int] | None = None
        while True:
            if self.i >= self.n:
                # real MDFs (UT Austin) end without the terminator; the count line still
                # catches a truncated section
                self.warn(self.t[-1][0], "missing_section_end",
                          f"the {name} section (opened at line {line}) has no {end_kw!r}")
                return declared
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k == end_kw:
                return declared
            if k == count_kw:
                self.need(ln, ts, 2, f"the number of {name}")
                declared = (ln, self.integer(ln, ts[1], count_kw, minimum=0))
                continue
            if k in _MDF_KEYWORDS:
                raise self.err(ln, f"missing {end_kw!r} for the {name} section (opened at line "
                               f"{line}) before {k!r}", text=" ".join(ts), expected=end_kw)
            yield ln, ts

    def checkpoints(self, line: int, out: list[int], lines: list[int]) -> None:
        gen = self.section(line, "checkpoints", "num_checkpoints", "end_checkpoints")
        declared = None
        try:
            while True:
                ln, ts = next(gen)
                if len(ts) != 1:
                    raise self.err(ln, "malformed checkpoint line", text=" ".join(ts),
                                   expected="one checkpoint id per line")
                cid = self.integer(ln, ts[0], "checkpoint id", minimum=0)
                if cid == 0:
                    self.warn(ln, "nonpositive_id", "checkpoint id 0 (ids are 1-based)")
                out.append(cid)
                lines.append(ln)
        except StopIteration as stop:
            declared = stop.value
        self.section_count(line, declared, "num_checkpoints", len(out), "checkpoints")

    def speed_limits(self, line: int, out: list[SpeedLimit]) -> None:
        gen = self.section(line, "speed_limits", "num_speed_limits", "end_speed_limits")
        declared = None
        seen: dict[int, int] = {}
        try:
            while True:
                ln, ts = next(gen)
                if len(ts) != 3:
                    raise self.err(ln, "malformed speed limit line", text=" ".join(ts),
                                   expected="id, min_speed and max_speed [mph]")
                sid = self.integer(ln, ts[0], "speed-limit id")
                lo = self.number(ln, ts[1], "min speed")
                hi = self.number(ln, ts[2], "max speed")
                if lo < 0 or hi < 0:
                    raise self.err(ln, "negative speed limit", text=" ".join(ts),
                                   expected="speeds >= 0 mph")
                if 0 < hi < lo:
                    self.warn(ln, "min_above_max",
                              f"speed limit {sid}: min {lo} mph above max {hi} mph")
                if sid in seen:
                    self.warn(ln, "duplicate_speed_limit",
                              f"second speed limit for {sid} (first at line {seen[sid]}); "
                              "both kept")
                seen[sid] = ln
                out.append(SpeedLimit(sid, lo, hi, ln))
        except StopIteration as stop:
            declared = stop.value
        self.section_count(line, declared, "num_speed_limits", len(out), "speed limits")

    def section_count(self, line: int, declared, key: str, actual: int, what: str) -> None:
        if declared is None:
            self.warn(line, "missing_header", f"the {what} section has no {key!r}")
        elif declared[1] != actual:
            self.warn(declared[0], "count_mismatch",
                      f"{key} says {declared[1]} but the section has {actual} {what}")


# ============================================================================= public




def _tokens(text: str, filename: str, strict: bool,
            warnings: list[ParseWarning]) -> list[TokenLine]:
    def warn(line: int, code: str, message: str) -> None:
        if strict:
            raise ParseError(f"{message} [{code}]", file=filename, line=line, code=code,
                             expected="strict DARPA RNDF/MDF syntax")
        warnings.append(ParseWarning(line, code, message))

    if not isinstance(text, str):
        raise ParseError(f"expected text, got {type(text).__name__}", file=filename, line=0)
    return tokenize(text, filename, warn, strict)


def parse_rndf(text: str, *, filename: str = "<string>", strict: bool = False) -> RoadNetwork:
    """Parse RNDF text into a :class:`RoadNetwork`.

    filename: used in messages and kept as ``RoadNetwork.source``.
    strict: raise the first tolerated deviation as a :class:`ParseError`.
    Raises :class:`ParseError` for malformed input (never another exception).
    """
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        if _detect(tokens) != "rndf":
            raise _not_a_file("rndf", filename, tokens)
        return _RndfParser(tokens, filename, strict, warnings).parse()


def parse_mdf(text: str, *, filename: str = "<string>", strict: bool = False) -> Mission:
    """Parse MDF text into a :class:`Mission` (see :func:`parse_rndf` for the arguments)."""
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        if _detect(tokens) != "mdf":
            raise _not_a_file("mdf", filename, tokens)
        return _MdfParser(tokens, filename, strict, warnings).parse()


def parse(text: str, *, filename: str = "<string>", strict: bool = False
          ) -> RoadNetwork | Mission:
    """Parse RNDF or MDF text, deciding by content (``RNDF_name`` vs ``MDF_name``)."""
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        kind = _detect(tokens)
        if kind == "rndf":
            return _RndfParser(tokens, filename, strict, warnings).parse()
        if kind == "mdf":
            return _MdfParser(tokens, filename, strict, warnings).parse()
    line, first = (tokens[0][0], " ".join(tokens[0][1])) if tokens else (1, "")
    raise ParseError("not an RNDF or MDF file: no 'RNDF_name' or 'MDF_name' header",
                     file=filename, line=line, text=first[:80],
                     expected="'RNDF_name' or 'MDF_name' near the start", code="not_rndf")


MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest RNDF/MDF file :func:`read_text` reads (the biggest real one is under 1 MB)."""


def read_bounded(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; ParseError (code ``io_error``,
    line 0) otherwise.

    A device (``/dev/zero``), a FIFO or a directory is refused at once, without blocking or
    reading forever, and so is a larger file. The file is opened non-blocking and read with a
    bound, so a file that changes after the check is still read no further than the limit.
    """
    import os
    import stat

    name = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(name, flags)
    except (OSError, ValueError) as e:
        msg = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise ParseError(f"cannot read file: {msg}", file=name, line=0, code="io_error") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ParseError("not a regular file (a device, FIFO or directory)", file=name,
                             line=0, code="io_error")
        if st.st_size > max_bytes:
            raise ParseError(f"file is {st.st_size:,} bytes; at most {max_bytes:,} are read",
                             file=name, line=0, code="io_error")
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            data = fh.read(max_bytes + 1)
    except OSError as e:
        raise ParseError(f"cannot read file: {e.strerror or e}", file=name, line=0,
                         code="io_error") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > max_bytes:
        raise ParseError(f"file is larger than {max_bytes:,} bytes", file=name, line=0,
                         code="io_error")
    return data


def read_text(path: str | Path, *, max_bytes: int = MAX_FILE_BYTES
              ) -> tuple[str, list[ParseWarning]]:
    """Read a map file as text (UTF-8, falling back to Latin-1 with a warning); only a
    regular file of at most ``max_bytes`` (see :func:`read_bounded`)."""
    name = str(path)
    text, fallback = _decode(read_bounded(path, max_bytes), name)
    extra = [ParseWarning(1, "non_utf8", "file is not UTF-8; decoded as Latin-1")] if fallback \
        else []
    return text, extra


def load(path: str | Path, *, strict: bool = False) -> RoadNetwork | Mission:
    """Load an RNDF or MDF file, deciding by content. Raises :class:`ParseError`."""
    text, extra = read_text(path)
    if extra and strict:
        w = extra[0]
        raise ParseError(w.message, file=str(path), line=w.line, code=w.code)
    result = parse(text, filename=str(path), strict=strict)
    if extra:
        import dataclasses

        result = dataclasses.replace(result, warnings=tuple(extra) + result.warnings)
    return result
