"""Ids, the model's lookups and iterators, speed-limit units, built-in maps and the writer."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pytest

import rndf
from rndf import LaneId, ParseError, SpotId, WaypointId
from rndf.writer import write_mdf, write_rndf


def test_waypoint_id_parse_print_order() -> None:
    w = WaypointId.parse("1.2.3")
    assert w == WaypointId(1, 2, 3) and str(w) == "1.2.3"
    assert w.lane_id == LaneId(1, 2) and not w.is_perimeter
    assert WaypointId.parse("14.0.5").is_perimeter
    assert sorted([WaypointId(2, 1, 1), WaypointId(1, 10, 1), WaypointId(1, 2, 30)]) == [
        WaypointId(1, 2, 30), WaypointId(1, 10, 1), WaypointId(2, 1, 1)]
    assert {WaypointId(1, 1, 1): "x"}[WaypointId.parse("1.1.1")] == "x"
    with pytest.raises(AttributeError):
        w.a = 5  # type: ignore[misc]
    assert str(LaneId.parse("3.2")) == "3.2" and str(SpotId.parse("14.1")) == "14.1"


@pytest.mark.parametrize("text", ["1.2", "1.2.3.4", "a.b.c", "1..3", "0.1.1", "1.1.0", "",
                                  "+1.1.1", " 1.1.1", "1.1.1 ", "١.1.1", "1.1." + "9" * 5000])
def test_waypoint_id_malformed(text: str) -> None:
    with pytest.raises(ParseError, match="malformed waypoint id"):
        WaypointId.parse(text)


def test_lookups_and_iterators(tiny_net) -> None:
    net = tiny_net
    assert net.waypoint("1.1.2").lon_deg == pytest.approx(-76.999)
    assert net.waypoint(WaypointId(3, 0, 2)).lat_deg == pytest.approx(38.0011)   # perimeter
    assert net.waypoint("3.1.2").id == WaypointId(3, 1, 2)                       # spot waypoint
    assert net.lane("1.2").width_m == pytest.approx(12 * 0.3048)
    assert net.segment(1).name == "Main_St" and net.segment(1).lane(2).id == LaneId(1, 2)
    assert net.zone(3).name == "Lot" and net.spot("3.1").width_m == pytest.approx(3.048)
    assert net.checkpoint(1) == WaypointId(1, 1, 3)
    assert net.checkpoint(2) == WaypointId(3, 1, 2)
    assert [str(e.to_id) for e in net.exits()] == ["2.1.1", "3.0.1", "1.1.1"]
    assert list(net.stops()) == [WaypointId(1, 1, 3)]
    assert len(list(net.waypoints())) == 7 and len(list(net.all_points())) == 13
    assert net.is_segment_or_zone(3) and not net.is_segment_or_zone(4)
    assert net.lane("1.1").line == 9 and net.waypoint("1.1.1").line == 17
    for bad, call in [("9.9.9", net.waypoint), ("9.9", net.lane), (9, net.segment),
                      (9, net.zone), (9, net.checkpoint), ("9.9", net.spot)]:
        with pytest.raises(KeyError, match="9"):
            call(bad)
    with pytest.raises(dataclasses.FrozenInstanceError):
        net.name = "other"  # type: ignore[misc]


def test_speed_limit_units(tiny_mdf_text: str) -> None:
    m = rndf.parse_mdf(tiny_mdf_text)
    s1 = m.speed_limit(1)
    assert s1.max_mps == pytest.approx(25 * 0.44704) and s1.min_mps == pytest.approx(5 * 0.44704)
    assert m.speed_limit(2).min_mps is None                         # 0 means undefined
    assert m.checkpoints == (1, 2, 1) and m.rndf_name == "tiny"
    with pytest.raises(KeyError):
        m.speed_limit(9)


def test_builtin_maps() -> None:
    assert set(rndf.builtin_names()) == {"darpa_sample", "darpa_sample_mdf", "ucfe",
                                         "ucfe_mdf_1", "ucfe_mdf_2", "ucfe_mdf_3"}
    sample = rndf.load_builtin("darpa_sample")
    assert isinstance(sample, rndf.RoadNetwork) and sample.name == "Sample_RNDF_Rev_1.5"
    assert sample.source == "builtin:darpa_sample"
    ucfe = rndf.load_builtin("ucfe")
    for k in (1, 2, 3):
        mission = rndf.load_builtin(f"ucfe_mdf_{k}")
        assert isinstance(mission, rndf.Mission)
        assert rndf.check_mission(ucfe, mission).ok
    assert rndf.check_mission(sample, rndf.load_builtin("darpa_sample_mdf")).ok
    with pytest.raises(ParseError, match="unknown built-in map 'nope'"):
        rndf.load_builtin("nope")


def test_builtin_loads_without_shared_corpus(tmp_path) -> None:
    """Package data only: a fresh interpreter with the shared corpus hidden."""
    code = ("import rndf; n = rndf.load_builtin('ucfe'); "
            "print(n.counts().waypoints, n.counts().spots)")
    env = {"SSTI_SHARED_DATA": str(tmp_path / "absent"), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["628", "114"]


def test_written_rndf_is_clean(tiny_net, sample_net) -> None:
    text = write_rndf(tiny_net)
    again = rndf.parse_rndf(text, strict=True)     # the tiny map is strictly valid
    assert again == tiny_net
    assert "\r" not in text and text.endswith("end_file\n")
    sample_again = rndf.parse_rndf(write_rndf(sample_net))
    assert sample_again == sample_net
    # the writer output only keeps the *content* deviations (missing widths)
    assert {w.code for w in sample_again.warnings} == {"missing_lane_width"}


def test_written_mdf_is_clean(tiny_mdf_text: str) -> None:
    m = rndf.parse_mdf(tiny_mdf_text)
    assert rndf.parse_mdf(write_mdf(m), strict=True) == m


def test_equality_ignores_lines_and_warnings(tiny_rndf_text: str) -> None:
    a = rndf.parse_rndf(tiny_rndf_text)
    b = rndf.parse_rndf("/* moved */\n\n" + tiny_rndf_text.replace("\t", "  "))
    assert b.warnings and not a.warnings
    assert a == b and a.lane("1.1").line != b.lane("1.1").line


def test_stanford_extensions_are_kept() -> None:
    text = (
        "RNDF_name\ts\nnum_segments\t1\nnum_zones\t0\nnum_intersections\t1\n"
        "segment\t1\nnum_lanes\t1\nnum_crosswalks\t1\nlane\t1.1\nnum_waypoints\t2\n"
        "lane_width\t12\ncross\t1.1.2\t1.1\tstop\n1.1.1\t37.1\t-122.1\n1.1.2\t37.1\t-122.0999\n"
        "end_lane\ncrosswalk\t1.1\ncrosswalk_width\t15\ncrosswalk_p1\t37.1\t-122.1\n"
        "crosswalk_p2\t37.1001\t-122.1\nend_crosswalk\nend_segment\n"
        "intersection\t2\nnum_trafficlights\t1\ntrafficlight\t2.1\ngroup_id\t1\n"
        "position\t37.1\t-122.1\t5.0\nend_trafficlight\nend_intersection\nend_file\n"
    )
    net = rndf.parse_rndf(text)
    assert [e.keyword for e in net.extensions] == ["num_intersections", "intersection"]
    inter = net.extensions[1]
    assert inter.children[1].keyword == "trafficlight"
    assert inter.children[1].children[1].values == ("37.1", "-122.1", "5.0")
    assert net.lane("1.1").extensions[0].values == ("1.1.2", "1.1", "stop")
    assert [e.keyword for e in net.segment(1).extensions] == ["num_crosswalks", "crosswalk"]
    assert sum(w.code == "nonstandard_keyword" for w in net.warnings) == 12   # once per keyword
    assert rndf.parse_rndf(write_rndf(net)) == net
    with pytest.raises(ParseError, match=r":4: non-DARPA keyword 'num_intersections'"):
        rndf.parse_rndf(text, strict=True)
    json.dumps([w.to_json() for w in net.warnings])


def test_gc_state_is_restored(tiny_rndf_text: str) -> None:
    import gc

    assert gc.isenabled()
    rndf.parse_rndf(tiny_rndf_text)
    assert gc.isenabled()
    with pytest.raises(ParseError):
        rndf.parse_rndf("RNDF_name\tx\nsegment\tbad\n")
    assert gc.isenabled()
    gc.disable()
    try:
        rndf.parse_rndf(tiny_rndf_text)
        assert not gc.isenabled()          # a caller's disabled GC stays disabled
    finally:
        gc.enable()


def test_load_encodings(tmp_path, tiny_rndf_text: str) -> None:
    bom = tmp_path / "bom.rndf"
    bom.write_bytes(b"\xef\xbb\xbf" + tiny_rndf_text.encode())
    assert rndf.load(bom, strict=True).name == "tiny"
    latin = tmp_path / "latin.rndf"
    latin.write_bytes(tiny_rndf_text.replace("Main_St", "Stra\xdfe").encode("latin-1"))
    net = rndf.load(latin)
    assert net.segment(1).name == "Stra\xdfe"
    assert ("non_utf8", 1) in {(w.code, w.line) for w in net.warnings}
    with pytest.raises(ParseError, match=r"latin\.rndf:1: file is not UTF-8"):
        rndf.load(latin, strict=True)
    with pytest.raises(ParseError, match=r":0: not a regular file"):
        rndf.load(tmp_path)                                   # a directory
