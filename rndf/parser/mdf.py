"""The MDF parser: header, the checkpoint sequence and the speed limits into a
:class:`Mission`."""

from __future__ import annotations

from rndf.model import Mission, SpeedLimit
from rndf.parser.reader import _MDF_KEYWORDS, _Base, _not_a_file


class _MdfParser(_Base):
    def parse(self) -> Mission:
        header: dict[str, tuple[int, str]] = {}
        checkpoints: list[int] = []
        cp_lines: list[int] = []
        limits: list[SpeedLimit] = []
        sections: dict[str, int] = {}
        last_line = self.t[-1][0] if self.t else 1
        for line, toks in self.top_level():
            k = toks[0]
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
        self.warn_missing_end_file()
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
