"""RNDF point lines (``ID LAT LON``): the fast path that records every coordinate in file order
for the one vectorised projection, the diagnosis of malformed ones, and the checks on a list
of points (unique, sequential, distinct)."""

from __future__ import annotations

from math import isfinite

from rndf.errors import ParseError
from rndf.ids import LaneId, WaypointId
from rndf.lexer import TokenLine
from rndf.model import Extension
from rndf.parser.reader import _MAX_DIGITS, _Base, _new_tuple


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


class _PointReader(_Base):
    """Point lines and the checks on lists of points; holds every coordinate in file order."""

    def __init__(self, tokens, filename, strict, warnings) -> None:
        super().__init__(tokens, filename, strict, warnings)
        # all coordinates, in file order
        self.ids: list[WaypointId] = []
        self.c1: list[float] = []
        self.c2: list[float] = []
        self.lines: list[int] = []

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
