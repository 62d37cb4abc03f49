"""Property: mutated real files (deleted, duplicated, swapped lines, truncated tokens, random
bytes, truncation) either parse, or raise ParseError; never another exception, never a hang.
A successful parse also survives the writer and the geometry."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rndf
from rndf import network_geometry
from rndf.builtin import builtin_text
from rndf.writer import write_mdf, write_rndf

SOURCES = {
    "darpa_sample": builtin_text("darpa_sample"),
    "darpa_sample_mdf": builtin_text("darpa_sample_mdf"),
}
# a Stanford-style file with extension blocks, and a local x/y file, built from the sample
SOURCES["stanford_like"] = SOURCES["darpa_sample"].replace(
    "segment 1\nnum_lanes 2\n",
    "segment 1\nnum_lanes 2\nnum_crosswalks 1\n",
).replace(
    "end_segment\nsegment 2\n",
    "crosswalk 1.1\ncrosswalk_width 15\ncrosswalk_p1 38.1 -77.2\ncrosswalk_p2 38.2 -77.2\n"
    "end_crosswalk\nend_segment\nsegment 2\n",
    1,
)

SETTINGS = settings(max_examples=120, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def mutated(draw) -> str:
    name = draw(st.sampled_from(sorted(SOURCES)))
    lines = SOURCES[name].splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "truncate_token", "bytes",
                                   "truncate_file", "replace_token"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "truncate_token":
            line = lines[i]
            cut = draw(st.integers(0, max(len(line) - 1, 0)))
            lines[i] = line[:cut] + ("\n" if line.endswith("\n") else "")
        elif op == "bytes":
            junk = draw(st.binary(min_size=1, max_size=8)).decode("latin-1")
            pos = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:pos] + junk + lines[i][pos:]
        elif op == "truncate_file":
            lines = lines[:i]
        else:
            toks = lines[i].split()
            if toks:
                k = draw(st.integers(0, len(toks) - 1))
                toks[k] = draw(st.sampled_from(["0", "-1", "1.2", "1.2.3", "x", "1e400", "",
                                                "end_lane", "lane", "1.0.1", "99.99.99",
                                                "9" * 5000, "1.1." + "7" * 5000, "1" * 10]))
                lines[i] = "\t".join(toks) + "\n"
    return "".join(lines)


def _check_success(obj) -> None:
    if isinstance(obj, rndf.RoadNetwork):
        assert rndf.parse_rndf(write_rndf(obj)) == obj
        geo = network_geometry(obj)
        for lg in geo.lanes():
            assert np.isfinite(lg.headings_rad).all()
            assert np.isfinite(lg.length_m) and lg.length_m >= 0
        for lane in obj.lanes():
            geo.neighbors(lane.id)
    else:
        assert rndf.parse_mdf(write_mdf(obj)) == obj


@SETTINGS
@given(mutated())
def test_mutated_files_raise_only_parse_error(text: str) -> None:
    try:
        obj = rndf.parse(text, filename="mutated")
    except rndf.ParseError as e:
        assert str(e).startswith("mutated:")
        return
    _check_success(obj)


@SETTINGS
@given(mutated())
def test_mutated_files_strict_mode(text: str) -> None:
    try:
        obj = rndf.parse(text, filename="mutated", strict=True)
    except rndf.ParseError as e:
        assert str(e).startswith("mutated:")  # names the file and the line
        return
    assert not obj.warnings  # strict mode tolerates nothing silently
    _check_success(obj)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes(data: bytes) -> None:
    try:
        obj = rndf.parse("RNDF_name\tx\n" + data.decode("latin-1"), filename="bytes")
    except rndf.ParseError:
        return
    _check_success(obj)
