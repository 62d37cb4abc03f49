"""Map fusion: lane placement, stations and offsets on synthetic straight and curved lanes
(closed-form answers), the WorldView the CIM reads, and lane assignment on the DARPA sample map
for objects placed at known waypoints."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import rndf
from rndf import network_geometry
from ssti_plan.perception import ObstacleBox, Pose2D
from ssti_plan.perception.fusion import EgoState, LaneMap
from ssti_plan.perception.lanes import LaneShape, lane_from_centerline
from ssti_plan.perception.map_adapter import lane_map_from_network, lane_shapes_from_network
from tests.conftest import shared_files

W = 3.66


def _road() -> LaneMap:
    """Three parallel 200 m lanes along +x: 1.1 (y = 0, eastbound), 1.3 (y = -W, eastbound),
    2.1 (y = +W, westbound)."""
    x = np.linspace(0.0, 200.0, 11)
    east = lane_from_centerline("1.1", np.column_stack((x, np.zeros_like(x))), W)
    right = lane_from_centerline("1.3", np.column_stack((x, np.full_like(x, -W))), W)
    west = lane_from_centerline("2.1", np.column_stack((x[::-1], np.full_like(x, W))), W)
    return LaneMap([east, right, west])


def test_straight_lane_station_and_offset() -> None:
    m = _road()
    box = ObstacleBox("a", 57.0, 0.4, 0.0, 4.0, 1.8, 3.0, 0.5)
    (obj,) = m.locate([box])
    assert obj.lane_ids == ("1.1",)
    p = obj.lanes[0]
    assert p.station_m == pytest.approx(57.0)
    assert p.lateral_m == pytest.approx(0.4)
    assert (p.s_min_m, p.s_max_m) == pytest.approx((55.0, 59.0))
    assert p.speed_along_mps == pytest.approx(3.0)
    assert p.centre_in_lane
    # on the westbound lane the station runs from x = 200 and the speed is reversed
    (obj,) = m.locate([ObstacleBox("b", 57.0, W - 0.3, math.pi, 4.0, 1.8, -5.0, 0.0)])
    p = obj.placement("2.1")
    assert p is not None
    assert p.station_m == pytest.approx(143.0)
    assert p.lateral_m == pytest.approx(0.3)
    assert p.speed_along_mps == pytest.approx(5.0)


def test_box_straddling_two_lanes_overlaps_both_nearest_first() -> None:
    m = _road()
    (obj,) = m.locate([ObstacleBox("c", 80.0, -W / 2 + 0.5, 0.2, 4.5, 1.8)])
    assert obj.lane_ids == ("1.1", "1.3")
    off_road = m.locate([ObstacleBox("d", 80.0, -30.0, 0.0, 4.5, 1.8)])[0]
    assert off_road.lanes == () and off_road.placement("1.1") is None


@settings(max_examples=50, deadline=None)
@given(st.floats(0.05, 1.45), st.floats(-1.5, 1.5), st.floats(20.0, 80.0))
def test_curved_lane_station_is_the_arc_length(phi: float, lateral: float, radius: float) -> None:
    """A quarter-circle lane of radius R (counter-clockwise): a point at angle phi and radius
    R - lateral has station R phi and lateral offset +lateral (left = towards the centre)."""
    th = np.linspace(0.0, math.pi / 2, 721)
    centre = np.column_stack((radius * np.cos(th), radius * np.sin(th)))
    lane = lane_from_centerline("arc", centre, W)
    x, y = (radius - lateral) * math.cos(phi), (radius - lateral) * math.sin(phi)
    s, lat, head = lane.project(np.array([[x, y]]))
    # the polyline chord error at this sampling is below 1e-3 m
    assert s[0] == pytest.approx(radius * phi, abs=2e-3 * radius)
    assert lat[0] == pytest.approx(lateral, abs=2e-3)
    assert math.remainder(head[0] - (phi + math.pi / 2), 2 * math.pi) == pytest.approx(0, abs=1e-2)


def test_world_view_ahead_behind_alongside_and_opposing() -> None:
    m = _road()
    ego = EgoState(Pose2D(20.0, 0.0, 0.0), speed_mps=8.0, length_m=4.8, rear_overhang_m=1.0)
    objects = [
        ObstacleBox("lead", 50.0, 0.2, 0.0, 4.5, 1.8, 5.0, 0.0),
        ObstacleBox("far_lead", 90.0, 0.0, 0.0, 4.5, 1.8, 5.0, 0.0),
        ObstacleBox("oncoming", 80.0, W, math.pi, 4.5, 1.8, -10.0, 0.0),
        ObstacleBox("parked_opp", 60.0, W, math.pi, 4.5, 1.8),
        ObstacleBox("passed_opp", 5.0, W, math.pi, 4.5, 1.8, -10.0, 0.0),
        ObstacleBox("behind", 10.0, -W, 0.0, 4.5, 1.8),
        ObstacleBox("beside", 21.0, -W, 0.0, 4.5, 1.8, 8.0, 0.0),
    ]
    wv = m.world_view(ego, objects, t_s=3.0, path_lane_ids=["1.1"])
    assert wv.ego_lane_id == "1.1" and wv.t_s == 3.0
    assert wv.opposing_lane_ids == ("2.1",)
    assert wv.lanes["1.3"].relation == "same_direction"
    assert [o.object_id for o in wv.ahead("1.1")] == ["lead", "far_lead"]
    lead = wv.lead("1.1")
    assert lead is not None
    # ego front bumper at 20 + 3.8 = 23.8 m; lead rear at 47.75 m
    assert lead.gap_m == pytest.approx(23.95)
    assert lead.speed_along_mps == pytest.approx(5.0)
    assert lead.closing_speed_mps == pytest.approx(3.0)
    assert [o.object_id for o in wv.behind("1.3")] == ["behind"]
    assert wv.behind("1.3")[0].gap_m == pytest.approx(19.0 - 12.25)
    assert [o.object_id for o in wv.alongside("1.3")] == ["beside"]
    # opposing: approaching = ahead of the ego and moving towards it
    appr = wv.opposing_approaching()
    assert [o.object_id for o in appr] == ["oncoming"]
    assert appr[0].gap_m == pytest.approx(77.75 - 23.8)
    assert appr[0].closing_speed_mps == pytest.approx(18.0)
    assert {o.object_id for o in wv.opposing_ahead()} == {"oncoming", "parked_opp"}
    assert [o.object_id for o in wv.behind("2.1")] == ["passed_opp"]
    # the path
    assert [o.object_id for o in wv.path] == ["lead", "far_lead"]
    assert wv.path[0].distance_m == pytest.approx(23.95)
    assert wv.ahead("9.9") == () and wv.lead("1.3") is None
    with pytest.raises(TypeError):
        wv.lanes["x"] = wv.lanes["1.1"]  # type: ignore[index]


def test_path_across_two_lanes_accumulates_distance() -> None:
    a = lane_from_centerline("1.1", np.array([[0.0, 0.0], [100.0, 0.0]]), W)
    b = lane_from_centerline("2.1", np.array([[100.0, 0.0], [100.0, 100.0]]), W)
    m = LaneMap([a, b])
    ego = EgoState(Pose2D(10.0, 0.0, 0.0))
    wv = m.world_view(ego, [ObstacleBox("x", 100.0, 30.0, math.pi / 2, 4.0, 1.8)],
                      path_lane_ids=["1.1", "2.1"])
    assert len(wv.path) == 1 and wv.path[0].path_index == 1
    # 90 m to the end of lane 1.1 from the rear axle, then 28 m up lane 2.1, minus 3.8 m
    assert wv.path[0].distance_m == pytest.approx(90.0 + 28.0 - 3.8)


def test_bad_input() -> None:
    x = np.array([[0.0, 0.0], [10.0, 0.0]])
    with pytest.raises(ValueError, match="duplicate lane ids"):
        LaneMap([lane_from_centerline("a", x, W), lane_from_centerline("a", x, W)])
    with pytest.raises(ValueError, match="at least 2 distinct points"):
        LaneShape("z", shapely.box(0, 0, 1, 1), np.array([[0.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="no lanes"):
        LaneMap([])
    m = LaneMap([lane_from_centerline("a", x, W)])
    with pytest.raises(KeyError, match="'nope'"):
        m.world_view(EgoState(Pose2D(1, 0, 0)), [], path_lane_ids=["nope"])


# -- the DARPA sample map ----------------------------------------------------------------


@pytest.fixture(scope="module")
def darpa() -> tuple[rndf.RoadNetwork, LaneMap]:
    net = rndf.load_builtin("darpa_sample")
    return net, lane_map_from_network(net)


def test_every_lane_of_the_sample_map_converts(darpa) -> None:
    net, m = darpa
    shapes = lane_shapes_from_network(net)
    assert shapes.skipped == ()
    assert {ln.lane_id for ln in shapes.lanes} == {str(la.id) for la in net.lanes()}
    assert len(shapes) == len(shapes.lanes) and list(shapes) == list(shapes.lanes)
    assert LaneMap(shapes).lanes == shapes.lanes
    # opposing relations come from rndf geometry: 3.1 and 3.2 run opposite ways
    assert "3.2" in m.lane("3.1").opposing


def test_objects_at_waypoints_are_assigned_to_their_lane(darpa) -> None:
    net, m = darpa
    geo = network_geometry(net)
    boxes = []
    expected = []
    for lane in net.lanes():
        wps = lane.waypoints
        for w in wps[1:-1]:  # interior waypoints (lane ends meet intersections)
            lg = geo.lane(lane.id)
            k = [x.id for x in wps].index(w.id)
            boxes.append(ObstacleBox(str(w.id), w.x_m, w.y_m, float(lg.headings_rad[k]), 4.5, 1.8))
            expected.append((str(lane.id), float(lg.stations_m[k])))
    assert len(boxes) > 50
    located = m.locate(boxes)
    for obj, (lane_id, station) in zip(located, expected, strict=True):
        assert obj.lanes, f"waypoint {obj.object_id} is in no lane"
        assert obj.lanes[0].lane_id == lane_id, (obj.object_id, obj.lane_ids)
        p = obj.lanes[0]
        assert p.station_m == pytest.approx(station, abs=1e-6)
        assert abs(p.lateral_m) < 1e-6


def test_world_view_on_the_sample_map(darpa) -> None:
    net, m = darpa
    geo = network_geometry(net)
    lid = rndf.LaneId(3, 1)
    lg = geo.lane(lid)
    wp = net.lane(lid).waypoints
    # the ego at waypoint 3.1.3 heading along the lane, a car at 3.1.5, an oncoming car in 3.2
    ego_w = wp[2]
    ego = EgoState(Pose2D(ego_w.x_m, ego_w.y_m, float(lg.headings_rad[2])), speed_mps=10.0)
    lead_w = wp[4]
    lead = ObstacleBox("lead", lead_w.x_m, lead_w.y_m, float(lg.headings_rad[4]), 4.5, 1.8)
    opp = geo.lane(rndf.LaneId(3, 2))
    # a point of lane 3.2 level with 3.1.5 (project 3.1.5 onto 3.2's centreline)
    s_opp, _, _ = m.lane("3.2").project(np.array([[lead_w.x_m, lead_w.y_m]]))
    ox, oy, oh = m.lane("3.2").point_at(float(s_opp[0]))
    speed = 8.0
    oncoming = ObstacleBox("oncoming", ox, oy, oh, 4.5, 1.8, speed * math.cos(oh),
                           speed * math.sin(oh))
    wv = m.world_view(ego, [lead, oncoming], path_lane_ids=["3.1"])
    assert wv.ego_lane_id == "3.1"
    assert "3.2" in wv.opposing_lane_ids
    lead_view = wv.lead("3.1")
    assert lead_view is not None and lead_view.object_id == "lead"
    gap = float(lg.stations_m[4] - lg.stations_m[2]) - 2.25 - ego.front_offset_m
    # the lead sits on a bend of the polyline (heading = bisector): its rear corners project
    # a little off 2.25 m behind the centre
    assert lead_view.gap_m == pytest.approx(gap, abs=0.05)
    appr = wv.opposing_approaching()
    assert [o.object_id for o in appr] == ["oncoming"]
    assert appr[0].closing_speed_mps == pytest.approx(18.0, abs=0.2)
    assert opp.length_m > 0


@pytest.mark.shared_data
@pytest.mark.parametrize("path", shared_files("*.rndf"), ids=lambda p: p.name)
def test_corpus_lane_midpoints_are_located_on_their_lane(path, shared_rndf_dir) -> None:
    """Every lane of every public RNDF converts, and a small object at each lane's mid-station
    overlaps that lane with the right station and zero offset."""
    net = rndf.load(path)
    shapes = lane_shapes_from_network(net)
    if not shapes.lanes:
        pytest.skip(f"{path.name}: no lanes")
    m = LaneMap(shapes.lanes)
    boxes = []
    for ln in shapes.lanes:
        x, y, h = ln.point_at(0.5 * ln.length_m)
        boxes.append(ObstacleBox(ln.lane_id, x, y, h, 0.5, 0.5))
    for ln, obj in zip(shapes.lanes, m.locate(boxes), strict=True):
        p = obj.placement(ln.lane_id)
        assert p is not None, f"{path.name}: lane {ln.lane_id} midpoint not on the lane"
        # a self-intersecting centreline may project elsewhere; the station is then shorter
        assert p.station_m <= 0.5 * ln.length_m + 1e-6
        assert abs(p.lateral_m) < 1e-6
