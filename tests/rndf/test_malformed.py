"""Malformed input: every real error is a ParseError naming the file, the line and what was
expected; tolerated deviations become errors under strict=True."""

from __future__ import annotations

import re

import pytest

import rndf
from rndf import ParseError

# an edit is ("set", line, text) | ("del", line) | ("ins", line, text) | ("cut", n_lines)


def apply(text: str, edits: list[tuple]) -> str:
    ls = text.splitlines()
    for e in edits:
        if e[0] == "set":
            ls[e[1] - 1] = e[2]
        elif e[0] == "del":
            del ls[e[1] - 1]
        elif e[0] == "ins":
            ls.insert(e[1] - 1, e[2])
        elif e[0] == "cut":
            ls = ls[: e[1]]
        elif e[0] == "append":
            ls.append(e[1])
        else:  # pragma: no cover
            raise AssertionError(e)
    return "\n".join(ls) + "\n"


RNDF_CASES = [
    # (id, edits, strict, match)
    ("non_numeric_lat", [("set", 17, "1.1.1\tabc\t-77.0")], False, r":17: non-numeric latitude 'abc'"),
    ("nan_lon", [("set", 18, "1.1.2\t38.0\tnan")], False, r":18: non-numeric longitude 'nan'"),
    ("two_part_wp_id", [("set", 17, "1.1\t38.0\t-77.0")], False, r":17: malformed waypoint id '1.1'"),
    ("letter_in_wp_id", [("set", 17, "1.1.x\t38\t-77")], False, r":17: malformed waypoint id '1.1.x'"),
    ("huge_wp_index", [("set", 17, "1.1." + "9" * 5000 + "\t38\t-77")], False,
     r":17: malformed waypoint id '1\.1\.9999"),
    ("huge_count", [("set", 10, "num_waypoints\t" + "9" * 5000)], False,
     r":10: malformed num_waypoints '9999"),
    ("zero_wp_index", [("set", 17, "1.1.0\t38\t-77")], False, r":17: malformed waypoint id '1.1.0'"),
    # an empty part (found by the mutation test: an exit target '4.2.' used to raise a bare
    # ValueError from int(''))
    ("empty_wp_index", [("set", 17, "1.1.\t38\t-77")], False, r":17: malformed waypoint id '1\.1\.'"),
    ("empty_wp_lane", [("set", 17, "1..1\t38\t-77")], False, r":17: malformed waypoint id '1\.\.1'"),
    ("wp_of_other_lane", [("set", 17, "1.2.1\t38\t-77")], False,
     r":17: waypoint 1.2.1 does not belong to 1.1"),
    ("missing_end_lane", [("del", 20)], False, r":20: missing 'end_lane' for lane 1.1 \(opened at line 9\)"),
    ("truncated_in_lane", [("cut", 19)], False, r":9: missing 'end_lane' for lane 1.1"),
    ("lane_of_other_segment", [("set", 9, "lane\t2.1")], False, r":9: lane 2.1 does not belong to segment 1"),
    ("malformed_segment_id", [("set", 6, "segment\tone")], False, r":6: malformed segment id 'one'"),
    ("exit_one_value", [("set", 16, "exit\t1.1.3")], False, r":16: 'exit' takes 2 values, got 1"),
    ("stop_two_values", [("set", 15, "stop\t1.1.3\t1.1.2")], False, r":15: 'stop' takes 1 value, got 2"),
    ("exit_to_unknown_strict", [("set", 16, "exit\t1.1.3\t9.9.9")], True,
     r":16: exit in lane 1.1 refers to unknown waypoint 9.9.9"),
    ("checkpoint_unknown_strict", [("set", 14, "checkpoint\t1.1.9\t1")], True,
     r":14: checkpoint in lane 1.1 refers to unknown waypoint 1.1.9"),
    ("checkpoint_id_not_int", [("set", 14, "checkpoint\t1.1.3\tx")], False,
     r":14: malformed checkpoint id 'x'"),
    ("non_numeric_width", [("set", 11, "lane_width\twide")], False, r":11: non-numeric width 'wide'"),
    ("negative_width", [("set", 11, "lane_width\t-3")], False, r":11: negative width '-3'"),
    ("unknown_keyword_strict", [("ins", 6, "bogus_keyword\t1")], True,
     r":6: unknown keyword 'bogus_keyword'"),
    ("missing_end_segment", [("del", 28)], False, r":28: missing 'end_segment' for segment 1"),
    ("perimeter_of_other_zone", [("set", 42, "perimeter\t4.0")], False,
     r":42: perimeter 4.0 does not belong to zone 3"),
    ("lane_point_in_perimeter", [("set", 45, "3.1.1\t38.0011\t-76.9981")], False,
     r":45: perimeter point 3.1.1 does not belong to 3.0"),
    ("missing_end_perimeter", [("del", 49)], False, r":49: missing 'end_perimeter' for perimeter 3.0"),
    ("spot_of_other_zone", [("set", 50, "spot\t4.1")], False, r":50: spot 4.1 does not belong to zone 3"),
    ("missing_end_spot", [("del", 55)], False, r":55: missing 'end_spot' for spot 3.1"),
    ("duplicate_waypoint", [("set", 18, "1.1.1\t38.0\t-76.999")], False,
     r":18: duplicate point id 1.1.1 \(first at line 17\)"),
    ("duplicate_segment", [("set", 29, "segment\t1")], False, r":29: duplicate segment/zone id 1"),
    ("latitude_out_of_range", [("set", 17, "1.1.1\t95.0\t-77.0")], False,
     r":17: coordinate out of range at 1.1.1"),
    ("unterminated_comment", [("ins", 10, "/* open")], False, r":10: unterminated comment"),
    ("stray_comment_end", [("set", 10, "num_waypoints\t3 */")], False, r":10: '\*/' without a matching"),
    ("content_after_end_file", [("append", "segment\t9")], False, r":58: content after 'end_file'"),
    ("waypoint_at_top_level", [("ins", 6, "1.1.1\t38\t-77")], False, r":6: waypoint outside a lane"),
    ("lane_without_waypoints", [("del", 26), ("del", 25)], False, r":21: lane 1.2 has no waypoints"),
    ("space_delimited_strict", [("set", 2, "num_segments 2")], True, r":2: fields delimited by spaces"),
    ("count_mismatch_strict", [("set", 10, "num_waypoints\t4")], True,
     r":9: lane 1.1: num_waypoints says 4 but it has 3"),
    ("missing_width_strict", [("del", 11)], True, r":9: lane 1.1 has no lane_width"),
    ("header_count_strict", [("set", 2, "num_segments\t3")], True,
     r":2: num_segments says 3 but the file has 2 segments"),
    ("missing_end_file_strict", [("del", 57)], True, r":56: no 'end_file'"),
    ("crlf_strict", [("set", 4, "format_version\t1.0\r")], True, r":4: CRLF line endings"),
]


@pytest.mark.parametrize("edits,strict,match", [c[1:] for c in RNDF_CASES],
                         ids=[c[0] for c in RNDF_CASES])
def test_malformed_rndf(tiny_rndf_text: str, edits, strict: bool, match: str) -> None:
    text = apply(tiny_rndf_text, edits)
    with pytest.raises(ParseError, match=r"^bad\.rndf" + match):
        rndf.parse_rndf(text, filename="bad.rndf", strict=strict)


def test_tolerant_counterparts_only_warn(tiny_rndf_text: str) -> None:
    """The strict-only cases above parse in tolerant mode, each with its warning at the line."""
    expected = {
        "exit_to_unknown_strict": ("unknown_waypoint", 16),
        "checkpoint_unknown_strict": ("unknown_waypoint", 14),
        "unknown_keyword_strict": ("unknown_keyword", 6),
        "space_delimited_strict": ("space_delimited", 2),
        "count_mismatch_strict": ("count_mismatch", 9),
        "missing_width_strict": ("missing_lane_width", 9),
        "header_count_strict": ("count_mismatch", 2),
        "missing_end_file_strict": ("missing_end_file", 56),
        "crlf_strict": ("crlf_line_endings", 4),
    }
    cases = {c[0]: c for c in RNDF_CASES}
    for name, (code, line) in expected.items():
        net = rndf.parse_rndf(apply(tiny_rndf_text, cases[name][1]), filename="t.rndf")
        assert (code, line) in {(w.code, w.line) for w in net.warnings}, name


def test_dropped_reference_is_warned_not_kept(tiny_rndf_text: str) -> None:
    text = apply(tiny_rndf_text, [("set", 16, "exit\t1.1.3\t9.9.9")])
    net = rndf.parse_rndf(text)
    assert not net.lane("1.1").exits
    (w,) = [w for w in net.warnings if w.code == "unknown_waypoint"]
    assert w.line == 16 and "9.9.9" in w.message


MDF_CASES = [
    ("checkpoint_not_int", [("set", 8, "two")], False, r":8: malformed checkpoint id 'two'"),
    ("checkpoint_two_values", [("set", 8, "2\t3")], False, r":8: malformed checkpoint line"),
    ("speed_limit_two_values", [("set", 13, "1\t5")], False, r":13: malformed speed limit line"),
    ("negative_speed", [("set", 13, "1\t-5\t25")], False, r":13: negative speed limit"),
    ("non_numeric_speed", [("set", 13, "1\tfast\t25")], False, r":13: non-numeric min speed 'fast'"),
    ("missing_end_checkpoints", [("del", 10)], False,
     r":10: missing 'end_checkpoints' for the checkpoints section \(opened at line 5\)"),
    ("no_checkpoints_section", [("del", 10), ("del", 9), ("del", 8), ("del", 7), ("del", 6),
                                ("del", 5)], False, r":11: MDF has no 'checkpoints' section"),
    ("value_outside_sections", [("ins", 5, "7")], False, r":5: value outside the checkpoints"),
    ("rndf_name_keyword_strict", [("set", 2, "RNDF_name\ttiny")], True,
     r":2: 'RNDF_name' used instead of 'RNDF'"),
    ("num_checkpoints_strict", [("set", 6, "num_checkpoints\t4")], True,
     r":6: num_checkpoints says 4 but the section has 3"),
]


@pytest.mark.parametrize("edits,strict,match", [c[1:] for c in MDF_CASES],
                         ids=[c[0] for c in MDF_CASES])
def test_malformed_mdf(tiny_mdf_text: str, edits, strict: bool, match: str) -> None:
    text = apply(tiny_mdf_text, edits)
    with pytest.raises(ParseError, match=r"^bad\.mdf" + match):
        rndf.parse_mdf(text, filename="bad.mdf", strict=strict)


@pytest.mark.parametrize("text", ["hello world\n", "", "\x00\x01\x02", "segment\t1\nend_segment\n",
                                  "/* only a comment */\n"])
def test_not_an_rndf(text: str) -> None:
    with pytest.raises(ParseError, match=r"^x:\d+: not an RNDF"):
        rndf.parse_rndf(text, filename="x")
    with pytest.raises(ParseError, match=r"^x:\d+: not an"):
        rndf.parse(text, filename="x")


def test_mdf_is_not_an_rndf_and_back(tiny_rndf_text: str, tiny_mdf_text: str) -> None:
    with pytest.raises(ParseError, match=r"^m:1: not an RNDF.*looks like an MDF"):
        rndf.parse_rndf(tiny_mdf_text, filename="m")
    with pytest.raises(ParseError, match=r"^r:1: not an MDF.*looks like an RNDF"):
        rndf.parse_mdf(tiny_rndf_text, filename="r")


def test_error_attributes(tiny_rndf_text: str) -> None:
    text = apply(tiny_rndf_text, [("set", 18, "1.1.2\t38.0\tforty")])
    with pytest.raises(ParseError) as info:
        rndf.parse_rndf(text, filename="attrs.rndf")
    e = info.value
    assert (e.file, e.line, e.text) == ("attrs.rndf", 18, "forty")
    assert "decimal number" in e.expected
    assert str(e).startswith("attrs.rndf:18: non-numeric longitude 'forty'")
    assert isinstance(e, ValueError)


def test_load_missing_file(tmp_path) -> None:
    with pytest.raises(ParseError, match=re.escape(str(tmp_path / "nope.rndf")) + r":0: cannot read"):
        rndf.load(tmp_path / "nope.rndf")


def test_load_binary_file(tmp_path) -> None:
    p = tmp_path / "image.rndf"
    p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe")
    with pytest.raises(ParseError, match=r":\d+: not an RNDF or MDF"):
        rndf.load(p)


def test_check_mission_unknown_checkpoint(tiny_net, tiny_mdf_text: str) -> None:
    mission = rndf.parse_mdf(apply(tiny_mdf_text, [("set", 8, "9")]), filename="m.mdf")
    result = rndf.check_mission(tiny_net, mission)
    assert not result.ok
    assert [(p.line, p.code) for p in result.errors] == [(8, "unknown_checkpoint")]
    with pytest.raises(ParseError, match=r"^m\.mdf:8: checkpoint 9 is not defined"):
        rndf.check_mission(tiny_net, mission, strict=True)


def test_check_mission_speed_limit_ids(tiny_net, tiny_mdf_text: str) -> None:
    mission = rndf.parse_mdf(apply(tiny_mdf_text, [("set", 15, "7\t5\t10")]), filename="m.mdf")
    result = rndf.check_mission(tiny_net, mission)
    assert result.ok
    codes = {(p.code, p.line) for p in result.warnings}
    assert ("unknown_speed_limit_id", 15) in codes
    assert any(c == "missing_speed_limit" for c, _ in codes)   # zone 3 lost its limit


def test_local_xy_coordinate_out_of_range() -> None:
    text = ("RNDF_name\tl\nnum_segments\t1\nnum_zones\t0\nsegment\t1\nnum_lanes\t1\nlane\t1.1\n"
            "num_waypoints\t3\nlane_width\t12\n1.1.1\t0.0\t0.0\n1.1.2\t50.0\t0.0\n"
            "1.1.3\t1e300\t5.0\nend_lane\nend_segment\nend_file\n")
    with pytest.raises(ParseError, match=r"^l\.rndf:11: coordinate out of range at 1\.1\.3"):
        rndf.parse_rndf(text, filename="l.rndf")


def test_outlier_coordinate_is_warned(tiny_rndf_text: str) -> None:
    text = apply(tiny_rndf_text, [("set", 18, "1.1.2\t38.0\t-7.999")])    # a lost digit
    net = rndf.parse_rndf(text, filename="o.rndf")
    assert [(w.line, w.code) for w in net.warnings] == [(18, "outlier_coordinate")]
    with pytest.raises(ParseError, match=r"^o\.rndf:18: .*more than 1 degree"):
        rndf.parse_rndf(text, filename="o.rndf", strict=True)


def test_unprojectable_coordinate(tiny_rndf_text: str) -> None:
    # 90 degrees of longitude from the map: the transverse Mercator cannot represent it
    text = apply(tiny_rndf_text, [("set", 18, "1.1.2\t0.0\t13.0")])
    with pytest.raises(ParseError, match=r"^u\.rndf:18: coordinate of 1\.1\.2 cannot be projected"):
        rndf.parse_rndf(text, filename="u.rndf")
