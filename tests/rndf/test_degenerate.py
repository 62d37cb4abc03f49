"""Degenerate but parseable maps (issue 14.3), both layers: what the parser rejects with
``FILE:LINE`` (a lane without two distinct positions), and what it accepts with a warning
that every later stage must then handle (repeated waypoints, ids not numbered 1..N, a very
long lane): parse -> lane graph -> route -> MLR -> drive plan."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from rndf.writer import write_rndf
from ssti_plan.api import Planner

LAT0, LON0 = 38.0, -77.0
DLAT_PER_M = 1.0 / 111_000.0


def one_lane(points: list[tuple[int, float, float]], cps: tuple[tuple[int, int], ...],
             name: str = "t") -> str:
    """A one-segment, one-lane RNDF: ``points`` (waypoint number, north [m], east [m])."""
    lines = [f"RNDF_name\t{name}", "num_segments\t1", "num_zones\t0", "segment\t1",
             "num_lanes\t1", "lane\t1.1", f"num_waypoints\t{len(points)}", "lane_width\t12"]
    lines += [f"checkpoint\t1.1.{w}\t{c}" for w, c in cps]
    for n, north, east in points:
        lat = LAT0 + north * DLAT_PER_M
        lon = LON0 + east * DLAT_PER_M / math.cos(math.radians(LAT0))
        lines.append(f"1.1.{n}\t{lat:.7f}\t{lon:.7f}")
    lines += ["end_lane", "end_segment", "end_file"]
    return "\n".join(lines) + "\n"


def drive(text: str) -> tuple[Planner, object]:
    """Parse, build the graph, route the mission (checkpoints 1..K) and build the drive plan."""
    net = rndf.parse_rndf(text, filename="case.rndf")
    p = Planner(map=net)
    p.load_mission(list(range(1, p.map_info().checkpoints + 1)))
    out = p.mission()
    assert out.ok, out.reason
    p.start_drive(out.route)
    assert p._drive is not None
    return p, p._drive.plan


# ---- rejected by the parser, with the file and the lane's line ---------------------------

@pytest.mark.parametrize("points", [
    [(1, 0.0, 0.0)],
    [(1, 0.0, 0.0), (2, 0.0, 0.0), (3, 0.0, 0.0)],
], ids=["one_waypoint", "all_at_one_point"])
def test_a_lane_without_two_distinct_positions_is_a_parse_error(points) -> None:
    with pytest.raises(rndf.ParseError) as e:
        rndf.parse_rndf(one_lane(points, ((1, 1),)), filename="case.rndf")
    assert e.value.line == 6 and e.value.code == "degenerate_lane"
    assert str(e.value).startswith("case.rndf:6:") and "lane 1.1" in str(e.value)


# ---- accepted with a warning; the later stages handle it ---------------------------------

def test_repeated_waypoints_are_warned_and_driven_through() -> None:
    text = one_lane([(1, 0, 0), (2, 50, 0), (3, 50, 0), (4, 50, 0), (5, 120, 0)],
                    ((1, 1), (5, 2)))
    net = rndf.parse_rndf(text, filename="case.rndf")
    dup = [w for w in net.warnings if w.code == "duplicate_consecutive_points"]
    assert len(dup) == 1 and dup[0].line == 13 and "2 waypoint(s)" in dup[0].message
    with pytest.raises(rndf.ParseError, match="duplicate_consecutive_points"):
        rndf.parse_rndf(text, filename="case.rndf", strict=True)
    p, plan = drive(text)
    run = plan.runs[0]
    assert abs(run.path.length_m - 120.0) < 1.0
    # the empty pieces take their neighbour's heading (north), not atan2(0, 0) = east
    poly = p.routes.graph.lanes.polyline(rndf.LaneId(1, 1))
    assert np.allclose(poly.piece_heading, math.pi / 2, atol=1e-3)


def test_repeated_first_waypoints_take_the_heading_of_the_first_real_piece() -> None:
    text = one_lane([(1, 0, 0), (2, 0, 0), (3, 0, 80)], ((1, 1), (3, 2)))
    p, plan = drive(text)
    poly = p.routes.graph.lanes.polyline(rndf.LaneId(1, 1))
    assert np.allclose(poly.piece_heading, 0.0, atol=1e-3)  # east
    assert abs(plan.runs[0].path.length_m - 80.0) < 1.0


@pytest.mark.parametrize("numbers", [(1, 5, 9), (1, 3, 2), (7, 8, 9)],
                         ids=["gaps", "out_of_order", "offset"])
def test_waypoint_numbers_need_not_be_1_to_n(numbers) -> None:
    pts = [(n, d, 0.0) for n, d in zip(numbers, (0.0, 60.0, 130.0), strict=True)]
    text = one_lane(pts, ((numbers[0], 1), (numbers[-1], 2)))
    net = rndf.parse_rndf(text, filename="case.rndf")
    assert any(w.code == "ids_not_sequential" for w in net.warnings)
    p, plan = drive(text)
    assert abs(plan.runs[0].path.length_m - 130.0) < 1.0
    # the MLR's stretch is that of the lane's list order (positions, not numbers - 1)
    mlr = p.mlr()
    seg = mlr.lanes[0]
    assert seg.s_start_m == pytest.approx(0.0) and seg.s_end_m == pytest.approx(130.0, abs=0.5)


@pytest.mark.parametrize("numbers,stretch,inside", [
    ((1, 5, 9), "1.1.5-1.1.9", {"1.1.5", "1.1.9"}),
    ((1, 3, 2), "1.1.3-1.1.2", {"1.1.3", "1.1.2"}),
], ids=["gaps", "out_of_order"])
def test_an_excluded_stretch_is_the_waypoints_between_its_ends_in_the_list(
        numbers, stretch, inside) -> None:
    """Not the id numbers between them: 1.1.5-1.1.9 on a lane numbered 1, 5, 9 used to ask
    for 1.1.6 (KeyError); on one numbered 1, 3, 2 the stretch 1.1.3-1.1.2 is the last two."""
    pts = [(n, d, 0.0) for n, d in zip(numbers, (0.0, 60.0, 130.0), strict=True)]
    p, _ = drive(one_lane(pts, ((numbers[0], 1), (numbers[-1], 2))))
    out = p.route(f"1.1.{numbers[-1]}", start="1.1.1", exclude=[stretch])
    assert not out.ok
    excluded = p.routes._stretch_nodes(rndf_stretch(stretch))
    assert {str(w) for w in excluded} == inside


def rndf_stretch(text: str):
    from ssti_plan.routing import Exclusion

    return Exclusion.of(text).stretches[0]


def test_a_long_lane_plans_in_linear_time() -> None:
    """A 40 km lane (the drive plan used to sample it point by point through the scalar
    interpolation): the plan holds every metre and ends where the lane ends."""
    text = one_lane([(1, 0, 0), (2, 40_000, 0)], ((1, 1), (2, 2)))
    _, plan = drive(text)
    path = plan.runs[0].path
    assert abs(path.length_m - 40_000.0) < 5.0
    assert np.all(np.diff(path.s_m) > 0)


def test_an_orphan_block_terminator_keeps_its_place_in_a_round_trip() -> None:
    """Found by the mutation test: a stray ``end_crosswalk`` after a crosswalk block was
    written into the segment header, before the block, so the round trip reordered them."""
    text = one_lane([(1, 0, 0), (2, 50, 0)], ((1, 1),)).replace(
        "end_segment",
        "crosswalk\t1.1\ncrosswalk_width\t15\nend_crosswalk\nend_crosswalk\nend_segment")
    net = rndf.parse_rndf(text, filename="case.rndf")
    kws = [e.keyword for e in net.segments[0].extensions]
    assert kws == ["crosswalk", "end_crosswalk"]
    assert rndf.parse_rndf(write_rndf(net)) == net
