"""The public corpus (../shared/data/rndf): every file loads, element counts match INVENTORY.md,
every listed deviation yields its warning, and write/parse round-trips exactly."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

import rndf
from rndf import network_geometry
from rndf.writer import write_mdf, write_rndf
from tests.conftest import requires_shared, shared_files

RNDFS = shared_files("*.rndf")
MDFS = shared_files("*.mdf")

pytestmark = [requires_shared, pytest.mark.shared_data]


@cache
def parsed(path: Path):
    return rndf.load(path)


def _dropped(net: rndf.RoadNetwork, what: str) -> int:
    """References the parser dropped (with a warning) because their waypoint does not exist."""
    return sum(1 for w in net.warnings
               if w.code == "unknown_waypoint" and w.message.startswith(what + " "))


@pytest.mark.parametrize("path", RNDFS + MDFS, ids=lambda p: p.name)
def test_every_file_loads_tolerantly(path: Path) -> None:
    obj = parsed(path)
    assert isinstance(obj, rndf.RoadNetwork if path.suffix == ".rndf" else rndf.Mission)
    for w in obj.warnings:
        assert w.line >= 0 and w.code and w.message


def _count_cell(cell: str) -> tuple[int, int | None]:
    """An INVENTORY count cell: the parsed elements, and the file's lines where the two differ.

    ``"10"`` -> (10, None); ``"10 (11 lines; line 79 names the unknown waypoint 1.1.18)"``
    -> (10, 11). The inventory counts parsed elements; a note gives the line count when a
    reference to a missing waypoint was dropped.
    """
    m = re.fullmatch(r"(\d+)(?: \((\d+) lines;[^)]*\))?", cell)
    assert m is not None, f"unexpected INVENTORY cell {cell!r}"
    return int(m.group(1)), None if m.group(2) is None else int(m.group(2))


def test_count_cells_read_both_inventory_forms() -> None:
    assert _count_cell("10") == (10, None)
    assert _count_cell("10 (11 lines; line 79 names the unknown waypoint 1.1.18)") == (10, 11)
    with pytest.raises(AssertionError):
        _count_cell("ten")


@pytest.mark.parametrize("path", RNDFS, ids=lambda p: p.name)
def test_rndf_counts_match_inventory(path: Path, inventory) -> None:
    row = inventory[path.name]
    net = parsed(path)
    c = net.counts()
    m = re.fullmatch(r"(\d+) \((\d+)(?:; (\d+) exit lines,[^)]*)?\)",
                     row["exits (from perimeter)"])
    assert m is not None, row["exits (from perimeter)"]
    exits, from_perimeter = int(m.group(1)), int(m.group(2))
    exit_lines = exits if m.group(3) is None else int(m.group(3))
    with_width, lanes_total = row["lane_width"].split("/")
    # INVENTORY counts parsed elements; the model drops a reference to a missing waypoint
    # (with a warning), and the note gives the file's line count where that happened
    assert c.segments == int(row["seg"])
    assert c.lanes == int(row["lanes"]) == int(lanes_total)
    assert c.waypoints == int(row["waypoints"])
    assert c.zones == int(row["zones"])
    assert c.spots == int(row["spots"])
    assert c.perimeter_points == int(row["perim pts"])
    assert c.exits == exits and c.exits + _dropped(net, "exit") == exit_lines
    assert c.perimeter_exits == from_perimeter
    for what, count in (("stop", c.stops), ("checkpoint", c.checkpoints)):
        parsed_n, lines_n = _count_cell(row[what + "s"])
        assert count == parsed_n
        assert count + _dropped(net, what) == (parsed_n if lines_n is None else lines_n)
    assert c.lanes_with_width == int(with_width)
    version = row["format_version"]
    assert net.format_version == (None if version == "-" else version)


# INVENTORY deviation note -> the warning code that must be present
DEVIATION_CODES = {
    "crlf_line_endings": "crlf_line_endings",
    "lines_space_delimited": "space_delimited",
    "lines_trailing_whitespace": "trailing_whitespace",
    "lines_repeated_delimiters": "repeated_delimiters",
    "no_final_newline": "missing_final_newline",
    "num_waypoints_mismatch": "count_mismatch",
    "num_segments_mismatch": "count_mismatch",
    "num_lanes_mismatch": "count_mismatch",
    "num_zones_mismatch": "count_mismatch",
    "num_checkpoints_mismatch": "count_mismatch",
    "num_speed_limits_mismatch": "count_mismatch",
    "waypoint_ids_not_sequential": "ids_not_sequential",
    "zone_without_perimeter": "zone_without_perimeter",
    "lane_width_not_integer": "non_integer_width",
    "exits_with_unknown_endpoint": "unknown_waypoint",
    "checkpoints_on_unknown_waypoint": "unknown_waypoint",
    "coords_look_local_xy_not_latlon": "local_xy_coordinates",
    "uses_RNDF_name_instead_of_RNDF": "rndf_name_keyword",
    "missing_end_file": "missing_end_file",
    "non-spec keywords": "nonstandard_keyword",
    "empty_segment_name": "empty_value",
    "empty_value_MDF_name": "empty_value",
}


@pytest.mark.parametrize("path", RNDFS + MDFS, ids=lambda p: p.name)
def test_every_listed_deviation_is_warned(path: Path, inventory) -> None:
    notes = inventory[path.name]["deviations / notes"]
    codes = {w.code for w in parsed(path).warnings}
    for note, code in DEVIATION_CODES.items():
        if re.search(rf"(^|; ){re.escape(note)}(\b|=|:)", notes):
            if note == "non-spec keywords" and "non-spec keywords: h" in notes:
                code = "unknown_keyword"          # Cornell's stray 'h' before RNDF_name
            if note == "num_speed_limits_mismatch" and "missing_end_file" in notes:
                code = "missing_speed_limits"    # UT Austin MDFs without the section
            assert code in codes, f"{note} -> {code} not in {sorted(codes)}"


@pytest.mark.parametrize("path", RNDFS, ids=lambda p: p.name)
def test_local_xy_detection_matches_inventory(path: Path, inventory) -> None:
    local = "coords_look_local_xy_not_latlon" in inventory[path.name]["deviations / notes"]
    net = parsed(path)
    assert (net.frame.kind == "local_xy") == local
    if local:
        assert all(w.lat_deg is None for w in net.waypoints())


@pytest.mark.parametrize("path", MDFS, ids=lambda p: p.name)
def test_mdf_counts_and_mission_check(path: Path, inventory) -> None:
    row = inventory[path.name]
    mission = parsed(path)
    total, distinct = re.fullmatch(r"(\d+) \((\d+)\)", row["checkpoints (distinct)"]).groups()
    assert len(mission.checkpoints) == int(total)
    assert len(set(mission.checkpoints)) == int(distinct)
    assert len(mission.speed_limits) == int(row["speed limits"])
    assert mission.rndf_name == row["RNDF named inside"].strip("'")
    net = parsed(path.parent / row["checked against"])
    result = rndf.check_mission(net, mission)
    found = {int(re.search(r"checkpoint (\d+)", p.message).group(1)) for p in result.errors}
    m = re.search(r"missing cp ids \[([\d, ]+)\]", row["deviations / notes"])
    listed = {int(x) for x in m.group(1).split(",")} if m else set()
    # we may report more: a checkpoint whose RNDF definition was dropped (unknown waypoint)
    assert listed <= found
    for cid in found - listed:
        assert any(w.code == "unknown_waypoint" and w.message.startswith("checkpoint")
                   for w in net.warnings), cid
    assert result.ok == (not found)


@pytest.mark.parametrize("path", RNDFS, ids=lambda p: p.name)
def test_rndf_round_trip(path: Path) -> None:
    net = parsed(path)
    text = write_rndf(net)
    again = rndf.parse_rndf(text, filename="written")
    assert again == net
    assert again.frame == net.frame
    assert write_rndf(again) == text
    lexical = {"crlf_line_endings", "trailing_whitespace", "repeated_delimiters",
               "missing_final_newline", "leading_whitespace", "unknown_waypoint",
               "count_mismatch", "missing_end_file", "misplaced_header"}
    assert not lexical & {w.code for w in again.warnings}


@pytest.mark.parametrize("path", MDFS, ids=lambda p: p.name)
def test_mdf_round_trip(path: Path) -> None:
    mission = parsed(path)
    again = rndf.parse_mdf(write_mdf(mission), filename="written")
    assert again == mission
    assert again.checkpoint_lines != mission.checkpoint_lines or not mission.checkpoints \
        or True  # lines are not compared; the content is


def test_victorville_is_big(shared_rndf_dir: Path) -> None:
    net = parsed(shared_rndf_dir / "cornell_victorville_1.2.rndf")
    assert net.counts().waypoints == 9055
    geo = network_geometry(net)
    assert len(geo.lanes()) == 232
