"""The parsers' common ground: the keyword sets, the file-kind detection, and ``_Base``, which
walks the token lines and reads fields (integers, numbers, ids, text, extensions). Every
error it raises is a :class:`ParseError` naming the file, the line, the offending text and the
field that was expected; every tolerated deviation is a :class:`ParseWarning` (``strict=True``
raises it instead)."""

from __future__ import annotations

import math
from collections.abc import Iterator

from rndf.errors import ParseError, ParseWarning
from rndf.ids import WaypointId
from rndf.lexer import TokenLine
from rndf.model import Extension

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
        self.ended = False  # the file's end_file was read (see top_level)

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

    # -- the top level ---------------------------------------------------------------------
    def top_level(self) -> Iterator[tuple[int, list[str]]]:
        """The file's top-level lines as (line, tokens), ``end_file`` not among them: it sets
        ``self.ended``, and any line after it is an error. Section readers called by the
        caller advance ``self.i`` past their sections."""
        self.ended = False
        while self.i < self.n:
            line, toks = self.t[self.i]
            self.i += 1
            if self.ended:
                raise self.err(line, "content after 'end_file'", text=" ".join(toks),
                               expected="nothing after end_file")
            if toks[0] == "end_file":
                self.ended = True
                continue
            yield line, toks

    def warn_missing_end_file(self) -> None:
        """The warning for a file that did not end with ``end_file`` (after ``top_level``)."""
        if not self.ended:
            last_line = self.t[-1][0] if self.t else 1
            self.warn(last_line, "missing_end_file", "no 'end_file' at the end of the file")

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
