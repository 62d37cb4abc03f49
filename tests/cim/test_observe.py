"""The one placement of objects on lanes (``cim.observe``) against known answers: on the
synthetic straight road of the CIM tests (stations = x, lanes 3.66 m apart, an object is in a
lane when |lateral| - its half width across the lane <= 1.83 - 0.3 m) every number below is
arithmetic; on a quarter-circle lane the station is the arc length R phi; on the DARPA sample
map an object at each waypoint lies on its own lane at the waypoint's station from the RNDF.
A hypothesis test checks random scenes against the closed form, and that moving and turning
the whole scene leaves every placement unchanged."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rndf import LaneId, WaypointId
from ssti_plan.cim import CimEgo, CimParams, SeenObject, observe
from ssti_plan.mlr import MlrLane, MultiLaneRoute
from ssti_plan.perception import ObstacleBox, TrackedObject
from ssti_plan.routing.lanes import LanePolyline
from tests.cim.conftest import LANE_W, straight_road

P = CimParams()
#: the in-lane bound on |lateral| - half width across the lane (half the lane less 0.3 m)
IN_LANE_M = 0.5 * LANE_W - 0.3


def placed(world, id_: str) -> dict[int, SeenObject]:
    """The placements of object ``id_`` by MLR lane."""
    return {o.lane: o for o in world.objects if o.id == id_}


# ---- the ego lane, beside, behind, opposing ---------------------------------------------------
def test_a_mover_ahead_in_the_ego_lane():
    mlr = straight_road(2, n_opp=1)
    car = ObstacleBox("a", 40.0, 0.2, 0.0, 4.5, 1.8, vx_mps=5.0)
    w = observe(mlr, CimEgo(0, 10.0, 8.0), [car], P, 10.0)
    (o,) = w.objects
    assert (o.id, o.lane) == ("a", 0)
    # centre 30 m ahead of the rear axle, 2.25 m either way
    assert (o.s_back_m, o.s_front_m) == pytest.approx((27.75, 32.25))
    assert o.speed_mps == pytest.approx(5.0) and o.moving
    assert w.next_entry == () and w.desired_speed_mps == 10.0


def test_a_car_beside_the_ego_is_abreast_in_the_next_lane_only():
    mlr = straight_road(2)
    w = observe(mlr, CimEgo(0, 50.0, 8.0), [ObstacleBox("b", 51.0, LANE_W, 0.0, 4.5, 1.8,
                                                        vx_mps=8.0)], P, 10.0)
    (o,) = w.objects
    assert o.lane == 1
    assert (o.s_back_m, o.s_front_m) == pytest.approx((-1.25, 3.25))  # spans the rear axle


def test_a_car_behind_has_negative_stations():
    mlr = straight_road(2)
    w = observe(mlr, CimEgo(1, 50.0, 8.0), [ObstacleBox("c", 30.0, LANE_W, 0.0, 4.5, 1.8)],
                P, 10.0)
    (o,) = w.objects
    assert o.lane == 1 and (o.s_back_m, o.s_front_m) == pytest.approx((-22.25, -17.75))


def test_opposing_lanes_are_in_route_coordinates():
    # two opposing lanes (y = 7.32 nearest, y = 10.98): their own stations run from x = 200
    # down, yet ahead of the ego is positive and a car coming towards it has negative speed
    mlr = straight_road(2, n_opp=2)
    cars = [ObstacleBox("on", 80.0, 2 * LANE_W, math.pi, 4.5, 1.8, vx_mps=-6.0),
            ObstacleBox("parked", 60.0, 3 * LANE_W, math.pi, 4.5, 1.8),
            ObstacleBox("wrong_way", 70.0, 3 * LANE_W, 0.0, 4.5, 1.8, vx_mps=4.0),
            ObstacleBox("passed", 5.0, 2 * LANE_W, math.pi, 4.5, 1.8, vx_mps=-6.0)]
    w = observe(mlr, CimEgo(0, 20.0, 8.0), cars, P, 10.0)
    got = {o.id: (o.lane, o.s_back_m, o.s_front_m, o.speed_mps, o.moving) for o in w.objects}
    assert got == {
        "on": (2, pytest.approx(57.75), pytest.approx(62.25), pytest.approx(-6.0), True),
        "parked": (3, pytest.approx(37.75), pytest.approx(42.25), 0.0, False),
        "wrong_way": (3, pytest.approx(47.75), pytest.approx(52.25), pytest.approx(4.0), True),
        "passed": (2, pytest.approx(-17.25), pytest.approx(-12.75), pytest.approx(-6.0), True),
    }


# ---- range and the route's exit ---------------------------------------------------------------
def test_objects_beyond_the_range_are_dropped_ahead_and_behind():
    mlr = straight_road(1, length_m=400.0, exit_x_m=400.0)
    ego = CimEgo(0, 150.0, 0.0)
    xs = {"in_front": 269.9, "out_front": 270.1, "in_back": 30.1, "out_back": 29.9}
    w = observe(mlr, ego, [ObstacleBox(k, x, 0.0, 0.0, 4.5, 1.8) for k, x in xs.items()],
                P, 10.0)
    assert sorted(o.id for o in w.objects) == ["in_back", "in_front"]
    w = observe(mlr, ego, [ObstacleBox("near", 200.0, 0.0, 0.0, 4.5, 1.8)], P, 10.0,
                range_m=49.9)
    assert w.objects == ()


def test_a_car_past_the_exit_is_not_on_the_way_but_still_seen_in_the_opposing_lane():
    # the route leaves the road abreast x = 100: 80 m ahead of the ego at 20; a car whose
    # rear is more than 1 m past that (centre beyond 103.25) is dropped from the
    # same-direction lanes, and not from the opposing lane
    mlr = straight_road(2, n_opp=1, exit_x_m=100.0)
    ego = CimEgo(0, 20.0, 8.0)
    cars = [ObstacleBox("before", 103.2, 0.0, 0.0, 4.5, 1.8),
            ObstacleBox("past", 103.3, LANE_W, 0.0, 4.5, 1.8),
            ObstacleBox("past_opp", 103.3, 2 * LANE_W, math.pi, 4.5, 1.8)]
    w = observe(mlr, ego, cars, P, 10.0)
    assert sorted((o.id, o.lane) for o in w.objects) == [("before", 0), ("past_opp", 2)]
    # once the ego itself is past the exit, nothing is dropped for it
    w = observe(mlr, CimEgo(0, 101.0, 8.0), cars, P, 10.0)
    assert sorted((o.id, o.lane) for o in w.objects) == [("before", 0), ("past", 1),
                                                         ("past_opp", 2)]


# ---- boxes turned against the lane, and boxes across two lanes --------------------------------
def test_a_box_across_the_lane_is_short_along_it_and_wide_across_it():
    mlr = straight_road(2)
    ego = CimEgo(0, 10.0, 0.0)
    # turned 90 degrees: 1.8 m along the lane, 4.5 m across; reaching 2.25 m from y = 0 it
    # overlaps the left lane too (3.66 - 2.25 = 1.41 <= 1.53)
    w = observe(mlr, ego, [ObstacleBox("x", 40.0, 0.0, math.pi / 2, 4.5, 1.8)], P, 10.0)
    assert {j: (o.s_back_m, o.s_front_m) for j, o in placed(w, "x").items()} == {
        0: pytest.approx((29.1, 30.9)), 1: pytest.approx((29.1, 30.9))}
    # turned 30 degrees: half extent along = (4.5 cos 30 + 1.8 sin 30) / 2
    half = 0.5 * (4.5 * math.cos(math.radians(30)) + 1.8 * math.sin(math.radians(30)))
    w = observe(mlr, ego, [ObstacleBox("t", 40.0, 0.0, math.radians(30), 4.5, 1.8)], P, 10.0)
    (o,) = w.objects
    assert (o.s_back_m, o.s_front_m) == pytest.approx((30.0 - half, 30.0 + half))
    # a box faces either way: turned 180 degrees it is the same box
    w = observe(mlr, ego, [ObstacleBox("r", 40.0, 0.0, math.pi, 4.5, 1.8)], P, 10.0)
    assert (w.objects[0].s_back_m, w.objects[0].s_front_m) == pytest.approx((27.75, 32.25))


@pytest.mark.parametrize(("y_m", "lanes"), [
    (1.20, [0]),        # 2.46 m from the left lane's centre: the right lane only
    (1.25, [0, 1]),     # within 2.43 m of both centres
    (1.83, [0, 1]),     # on the line between them
    (2.41, [0, 1]),
    (2.45, [1]),        # 2.45 m from the right lane's centre: the left lane only
])
def test_a_box_near_the_line_between_two_lanes(y_m, lanes):
    # half width across 0.9 m: in a lane when |lateral| <= 1.53 + 0.9 = 2.43 m
    mlr = straight_road(2)
    w = observe(mlr, CimEgo(0, 0.0, 0.0), [ObstacleBox("s", 30.0, y_m, 0.0, 4.5, 1.8)], P,
                10.0)
    assert sorted(placed(w, "s")) == lanes
    assert all(o.s_back_m == pytest.approx(27.75) for o in w.objects)


def test_lateral_slack_widens_or_narrows_the_lane():
    mlr = straight_road(1)
    box = ObstacleBox("k", 30.0, 2.6, 0.0, 4.5, 1.8)  # 1.7 m beyond the centre: 2.6 - 0.9
    assert observe(mlr, CimEgo(0, 0.0, 0.0), [box], P, 10.0).objects == ()
    assert len(observe(mlr, CimEgo(0, 0.0, 0.0), [box], P, 10.0,
                       lateral_slack_m=0.1).objects) == 1


# ---- movers and static objects ----------------------------------------------------------------
def bare(id_: str, x_m: float, vx_mps: float, vy_mps: float = 0.0) -> SimpleNamespace:
    """A car-sized box on y = 0 with a velocity and no static/moving class of its own."""
    return SimpleNamespace(id=id_, x_m=x_m, y_m=0.0, yaw_rad=0.0, length_m=4.5, width_m=1.8,
                           vx_mps=vx_mps, vy_mps=vy_mps)


def test_a_box_without_a_class_moves_from_moving_mps_on():
    mlr = straight_road(1)
    # "across" crosses the lane at exactly 0.5 m/s: a mover with no speed along the lane
    objs = [bare("slow", 30.0, 0.49), bare("across", 50.0, 0.0, 0.5), bare("back", 70.0, -3.0)]
    w = observe(mlr, CimEgo(0, 0.0, 0.0), objs, P, 10.0)
    assert {o.id: o.moving for o in w.objects} == {"slow": False, "across": True, "back": True}
    assert {o.id: o.speed_mps for o in w.objects} == pytest.approx(
        {"slow": 0.49, "across": 0.0, "back": -3.0})
    w = observe(mlr, CimEgo(0, 0.0, 0.0), objs, P, 10.0, moving_mps=5.0)
    assert not any(o.moving for o in w.objects)


def _track(id_: int, x: float, vx: float, moving: bool) -> TrackedObject:
    return TrackedObject(id_, x, 0.0, 0.0, 4.5, 1.8, vx, 0.0, abs(vx), moving, 2.0, 20, 0, 0.1)


def test_the_trackers_class_wins_over_the_speed():
    # a track classified static with 2 m/s of velocity noise stays static (and its speed is
    # still reported); a mover slower than moving_mps stays a mover; the ids become strings
    mlr = straight_road(1)
    w = observe(mlr, CimEgo(0, 0.0, 0.0), [_track(7, 30.0, 2.0, False),
                                            _track(8, 60.0, 0.2, True)], P, 10.0)
    assert [(o.id, o.moving) for o in w.objects] == [("7", False), ("8", True)]
    assert w.objects[0].speed_mps == pytest.approx(2.0)


def test_objects_are_listed_track_by_track_each_on_its_lanes_in_group_order():
    mlr = straight_road(2, n_opp=1)
    boxes = [ObstacleBox("late", 90.0, 1.83, 0.0, 4.5, 1.8),
             ObstacleBox("early", 30.0, 0.0, 0.0, 4.5, 1.8)]
    w = observe(mlr, CimEgo(0, 0.0, 0.0), boxes, P, 10.0)
    assert [(o.id, o.lane) for o in w.objects] == [("late", 0), ("late", 1), ("early", 0)]
    assert observe(mlr, CimEgo(0, 0.0, 0.0), [], P, 10.0).objects == ()


# ---- a curved lane: the station is the arc length ---------------------------------------------
def _arc_mlr(radius_m: float) -> MultiLaneRoute:
    """One lane on a quarter circle of radius R about the origin, counter-clockwise from
    (R, 0), 721 waypoints (chord error below 1e-3 R)."""
    th = np.linspace(0.0, math.pi / 2, 721)
    xy = np.column_stack((radius_m * np.cos(th), radius_m * np.sin(th)))
    ids = tuple(WaypointId(1, 1, i + 1) for i in range(len(th)))
    poly = LanePolyline(LaneId(1, 1), ids, xy, LANE_W)
    length = poly.length_m
    lane = MlrLane(index=0, group=0, visit=0, lane=LaneId(1, 1), zone=None, role="route",
                   s_start_m=0.0, s_end_m=length, exit_s_m=length, width_m=LANE_W,
                   polyline=poly, left=None, right=None, opposing=(), next=None, prev=None)
    return MultiLaneRoute((lane,), (0,), None)  # type: ignore[arg-type]


@settings(max_examples=40, deadline=None)
@given(phi=st.floats(0.05, 1.45), lateral=st.floats(-1.4, 1.4), radius=st.floats(20.0, 80.0),
       speed=st.floats(0.0, 15.0))
def test_on_a_curved_lane_the_station_is_the_arc_length(phi, lateral, radius, speed):
    mlr = _arc_mlr(radius)
    # a car at angle phi, lateral offset to the left (towards the centre), along the lane
    r = radius - lateral
    yaw = phi + math.pi / 2
    car = ObstacleBox("c", r * math.cos(phi), r * math.sin(phi), yaw, 4.5, 1.8,
                      speed * math.cos(yaw), speed * math.sin(yaw))
    (o,) = observe(mlr, CimEgo(0, 0.0, 0.0), [car], P, 10.0, range_m=1e3).objects
    centre = 0.5 * (o.s_back_m + o.s_front_m)
    assert centre == pytest.approx(radius * phi, abs=2e-3 * radius)
    # the box is aligned with the lane to the heading of a 1/8 degree chord: 2.25 m each way
    assert 0.5 * (o.s_front_m - o.s_back_m) == pytest.approx(2.25, abs=2e-3)
    assert o.speed_mps == pytest.approx(speed, abs=1e-3 * speed + 1e-9)


# ---- random scenes: the closed form, and the same answer wherever the road lies ---------------
def _expected(mlr: MultiLaneRoute, ego: CimEgo, box: ObstacleBox, range_m: float
              ) -> dict[int, tuple[float, float, float]] | None:
    """The closed-form placements of ``box`` on the straight road by MLR lane, or None when
    the box lies within 1e-6 m of a bound (in-lane, range, exit) and either answer is
    right."""
    c, s = abs(math.cos(box.yaw_rad)), abs(math.sin(box.yaw_rad))
    half_len = 0.5 * (box.length_m * c + box.width_m * s)
    half_wid = 0.5 * (box.length_m * s + box.width_m * c)
    along = box.x_m - ego.s_m
    out = {}
    for ml in mlr.lanes:
        y_lane = float(ml.polyline.xy[0, 1])
        margin = abs(box.y_m - y_lane) - half_wid - IN_LANE_M
        # on a same-direction lane, while the ego is before the exit: how far the rear lies
        # past the exit's slack
        exits = ml.role != "opposing" and ego.s_m < ml.exit_s_m
        past = along - half_len - (ml.exit_s_m - ego.s_m) - 1.0
        edges = [margin, abs(along) - range_m]
        if ml.role != "opposing":
            edges += [ego.s_m - ml.exit_s_m] + ([past] if exits else [])
        if min(abs(e) for e in edges) < 1e-6:
            return None
        if margin > 0 or abs(along) > range_m or (exits and past > 0):
            continue
        out[ml.index] = (along - half_len, along + half_len, box.vx_mps)
    return out


def _moved(mlr: MultiLaneRoute, theta: float, dx: float, dy: float) -> MultiLaneRoute:
    """The same road turned by ``theta`` about the origin and shifted by (dx, dy)."""
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    lanes = tuple(replace(ml, polyline=LanePolyline(
        ml.polyline.lane_id, ml.polyline.ids, ml.polyline.xy @ rot.T + (dx, dy), ml.width_m))
        for ml in mlr.lanes)
    return MultiLaneRoute(lanes, mlr.route_order, mlr.segments)


def _moved_box(b: ObstacleBox, theta: float, dx: float, dy: float) -> ObstacleBox:
    c, s = math.cos(theta), math.sin(theta)
    return ObstacleBox(b.id, c * b.x_m - s * b.y_m + dx, s * b.x_m + c * b.y_m + dy,
                       b.yaw_rad + theta, b.length_m, b.width_m, c * b.vx_mps - s * b.vy_mps,
                       s * b.vx_mps + c * b.vy_mps)


boxes = st.lists(st.builds(
    ObstacleBox, st.sampled_from("abcdefgh"), st.floats(1.0, 199.0), st.floats(-3.0, 12.0),
    st.floats(-math.pi, math.pi), st.floats(0.3, 6.0), st.floats(0.3, 3.0),
    st.floats(-12.0, 12.0), st.just(0.0)), max_size=6, unique_by=lambda b: b.id)


@settings(max_examples=150, deadline=None)
@given(objs=boxes, ego_lane=st.integers(0, 1), ego_s=st.floats(0.0, 200.0),
       exit_x=st.floats(20.0, 200.0), range_m=st.floats(20.0, 150.0),
       theta=st.floats(-math.pi, math.pi), dx=st.floats(-5e3, 5e3), dy=st.floats(-5e3, 5e3))
def test_random_scenes_match_the_closed_form_wherever_the_road_lies(
        objs, ego_lane, ego_s, exit_x, range_m, theta, dx, dy):
    mlr = straight_road(2, n_opp=2, exit_x_m=exit_x)
    ego = CimEgo(ego_lane, ego_s, 5.0)
    expected = {b.id: _expected(mlr, ego, b, range_m) for b in objs}
    assume(all(e is not None for e in expected.values()))
    moved = _moved(mlr, theta, dx, dy)
    for road, scene in ((mlr, objs), (moved, [_moved_box(b, theta, dx, dy) for b in objs])):
        w = observe(road, ego, scene, P, 10.0, range_m=range_m)
        got = {b.id: {o.lane: (o.s_back_m, o.s_front_m, o.speed_mps)
                      for o in w.objects if o.id == b.id} for b in objs}
        assert set(got) == set(expected)
        for k, per_lane in got.items():
            assert per_lane.keys() == expected[k].keys(), (k, per_lane, expected[k])
            for j, v in per_lane.items():
                assert v == pytest.approx(expected[k][j], abs=1e-6)
