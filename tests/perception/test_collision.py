"""Collision checker: fcl against shapely, swept contact between samples, moving obstacles,
road edge, bad input."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    RoadEdgeChecker,
    ShapelyCollisionChecker,
    Trajectory,
    VehicleDims,
    swept_boxes,
)
from ssti_plan.perception.types import ObstacleBox, ObstaclePolygon, box_corners_xy


def _fcl_box(x: float, y: float, yaw: float, length: float, width: float) -> fcl.CollisionObject:
    o = fcl.CollisionObject(fcl.Box(length, width, 1.0))
    o.setTranslation(np.array([x, y, 0.0]))
    o.setQuatRotation(np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]))
    return o


def test_fcl_matches_shapely_on_10000_random_box_pairs() -> None:
    rng = np.random.default_rng(20240606)
    n = 10_000
    a = np.column_stack((rng.uniform(-5, 5, (n, 2)), rng.uniform(-math.pi, math.pi, n),
                         rng.uniform(0.2, 6.0, (n, 2))))
    b = np.column_stack((rng.uniform(-5, 5, (n, 2)), rng.uniform(-math.pi, math.pi, n),
                         rng.uniform(0.2, 6.0, (n, 2))))
    pa = shapely.polygons(box_corners_xy(*a.T))
    pb = shapely.polygons(box_corners_xy(*b.T))
    ref_hit = shapely.intersects(pa, pb)
    ref_d = shapely.distance(pa, pb)
    # how close the pair is to touching, from either side
    near_touch = shapely.distance(shapely.boundary(pa), shapely.boundary(pb)) < 1e-6
    req = fcl.CollisionRequest()
    dreq = fcl.DistanceRequest()
    disagree = 0
    checked_dist = 0
    for k in range(n):
        oa = _fcl_box(*a[k])
        ob = _fcl_box(*b[k])
        hit = fcl.collide(oa, ob, req, fcl.CollisionResult()) > 0
        if not near_touch[k] and hit != bool(ref_hit[k]):
            disagree += 1
        if not ref_hit[k]:
            d = fcl.distance(oa, ob, dreq, fcl.DistanceResult())
            assert abs(d - ref_d[k]) <= 1e-4, (k, d, ref_d[k])
            checked_dist += 1
    assert disagree == 0
    assert checked_dist > 3000  # both outcomes are well represented
    assert ref_hit.sum() > 2000


def _straight(n: int = 50, dt: float = 0.1, v: float = 10.0, y: float = 0.0) -> Trajectory:
    t = np.arange(n) * dt
    return Trajectory(t, v * t, np.full(n, y), np.zeros(n))


def test_contact_between_samples_is_caught() -> None:
    # 1 s steps at 10 m/s: the car jumps 10 m per sample. A thin pole at x = 15 m lies between
    # the footprints at samples 1 (front at 13.8 m, rear at 9 m) and 2 (rear at 19 m).
    dims = VehicleDims(4.8, 1.9, 1.0)
    traj = Trajectory(np.arange(5.0), 10.0 * np.arange(5.0), np.zeros(5), np.zeros(5))
    pole = ObstacleBox("pole", 15.0, 0.0, 0.0, 0.2, 0.2)
    checker = CollisionChecker(dims, safety_margin_m=0.0)
    checker.set_obstacles([pole])
    # the samples alone do not touch the pole
    for k in range(5):
        fx = traj.x_m[k] + dims.centre_offset_m
        fp = shapely.Polygon(box_corners_xy(fx, 0.0, 0.0, dims.length_m, dims.width_m))
        assert not fp.intersects(shapely.Polygon(pole.corners_xy()))
    res = checker.check(traj)
    assert res.collides
    assert res.first_contact is not None
    assert res.first_contact.obstacle_id == "pole"
    assert res.first_contact.interval_index == 1
    assert res.first_contact.between_samples
    # the front bumper (rear axle + 3.8 m) reaches the pole face at 14.9 m at t = 1.11 s
    assert res.first_contact.time_s == pytest.approx(1.11, abs=1e-3)
    assert res.min_distance_m == 0.0


def test_turning_sweep_catches_corner_contact() -> None:
    # a quarter turn in 2 samples: the outer front corner sweeps an arc beyond the chord
    r = 6.0
    ang = np.array([0.0, math.pi / 4, math.pi / 2])
    traj = Trajectory(np.array([0.0, 1.0, 2.0]), r * np.sin(ang), r * (1 - np.cos(ang)), ang)
    boxes = swept_boxes(traj.x_m, traj.y_m, traj.yaw_rad, 4.8, 1.9, 1.4)
    # every footprint along the dense arc lies inside the swept boxes
    union = shapely.union_all(shapely.polygons(box_corners_xy(*boxes.T)))
    th = np.linspace(0, math.pi / 2, 400)
    cs = box_corners_xy(r * np.sin(th) + 1.4 * np.cos(th), r * (1 - np.cos(th)) + 1.4 * np.sin(th),
                        th, 4.8, 1.9).reshape(-1, 2)
    assert shapely.contains_xy(union.buffer(1e-9), cs[:, 0], cs[:, 1]).all()


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-0.8, 0.8)),
             min_size=2, max_size=6),
    st.floats(-1.0, 2.5),
    st.floats(0.0, 0.5),
)
def test_swept_boxes_cover_the_interpolated_footprint(
    steps: list[tuple[float, float, float]], offset: float, pad: float
) -> None:
    d = np.array(steps)
    x, y, yaw = np.cumsum(d[:, 0]), np.cumsum(d[:, 1]), np.cumsum(d[:, 2])
    boxes = swept_boxes(x, y, yaw, 4.0, 1.8, offset, pad)
    assert np.all(np.isfinite(boxes))
    f = np.linspace(0.0, 1.0, 41)
    for k in range(len(x) - 1):
        poly = shapely.Polygon(box_corners_xy(*boxes[k])).buffer(1e-9)
        dyaw = math.remainder(yaw[k + 1] - yaw[k], 2 * math.pi)
        py = yaw[k] + f * dyaw
        px = x[k] + f * (x[k + 1] - x[k]) + offset * np.cos(py)
        pyy = y[k] + f * (y[k + 1] - y[k]) + offset * np.sin(py)
        cs = box_corners_xy(px, pyy, py, 4.0 + 2 * pad, 1.8 + 2 * pad).reshape(-1, 2)
        assert shapely.contains_xy(poly, cs[:, 0], cs[:, 1]).all()


def _random_scene(rng: np.random.Generator, n_static: int, n_moving: int, t: np.ndarray):
    static = [
        ObstacleBox(f"s{i}", rng.uniform(0, 60), rng.uniform(-12, 12), rng.uniform(-3, 3),
                    rng.uniform(0.5, 6), rng.uniform(0.5, 2.5))
        for i in range(n_static)
    ]
    moving = [
        PredictedObstacle.constant_velocity(
            ObstacleBox(f"m{i}", rng.uniform(0, 60), rng.uniform(-12, 12), rng.uniform(-3, 3),
                        4.5, 1.8, rng.uniform(-10, 10), rng.uniform(-3, 3)),
            t,
        )
        for i in range(n_moving)
    ]
    return static, moving


def test_fcl_checker_agrees_with_shapely_checker_on_random_scenes() -> None:
    rng = np.random.default_rng(7)
    t = np.arange(30) * 0.1
    agree_hits = 0
    for _ in range(40):
        static, moving = _random_scene(rng, 8, 3, t)
        yaw = np.cumsum(rng.uniform(-0.05, 0.05, t.size))
        x = np.concatenate(([0.0], np.cumsum(8.0 * 0.1 * np.cos(yaw[:-1]))))
        y = rng.uniform(-3, 3) + np.concatenate(([0.0], np.cumsum(0.8 * np.sin(yaw[:-1]))))
        traj = Trajectory(t, x, y, yaw)
        for margin in (0.0, 0.4):
            a = CollisionChecker(VehicleDims(), margin)
            b = ShapelyCollisionChecker(VehicleDims(), margin)
            a.set_obstacles(static, moving, t)
            b.set_obstacles(static, moving, t)
            ra, rb = a.check(traj), b.check(traj)
            assert ra.collides == rb.collides
            if ra.collides:
                agree_hits += 1
                assert ra.first_contact_index == rb.first_contact_index
                assert ra.first_contact is not None and rb.first_contact is not None
                assert ra.first_contact.obstacle_id == rb.first_contact.obstacle_id
            assert ra.min_distance_m == pytest.approx(rb.min_distance_m, abs=1e-4)
    assert agree_hits >= 5  # the scenes exercise both verdicts


def test_safety_margin_turns_a_near_miss_into_a_contact() -> None:
    traj = _straight()
    # lateral gap between the car side (y = 0.95) and the box side (y = 1.45): 0.5 m
    box = ObstacleBox("parked", 30.0, 2.35, 0.0, 4.5, 1.8)
    loose = CollisionChecker(VehicleDims(), 0.4)
    loose.set_obstacles([box])
    r = loose.check(traj)
    assert not r.collides
    assert r.min_distance_m == pytest.approx(0.5, abs=1e-6)
    assert r.closest_obstacle_id == "parked"
    assert r.first_contact is None and r.first_contact_index == -1
    assert math.isinf(r.first_contact_time_s)
    tight = CollisionChecker(VehicleDims(), 0.6)
    tight.set_obstacles([box])
    r = tight.check(traj)
    assert r.collides and r.first_contact is not None
    assert r.first_contact.obstacle_id == "parked"
    assert r.min_distance_m == pytest.approx(0.5, abs=1e-6)


def test_moving_obstacle_is_checked_at_the_same_time_only() -> None:
    t = np.arange(50) * 0.1
    traj = _straight()
    # a car crossing the ego path at x = 20 m: it passes y = 0 at t = 1 s, when the ego is at
    # x = 10 m (front at 13.8 m) -> no contact; the same car crossing at t = 2 s hits.
    early = ObstacleBox("early", 20.0, -10.0, math.pi / 2, 4.5, 1.8, 0.0, 10.0)
    late = ObstacleBox("late", 20.0, -20.0, math.pi / 2, 4.5, 1.8, 0.0, 10.0)
    checker = CollisionChecker(VehicleDims(), 0.0)
    checker.set_obstacles([], [PredictedObstacle.constant_velocity(early, t)], t)
    r = checker.check(traj)
    assert not r.collides
    assert r.min_distance_m > 0.5
    checker.set_obstacles([], [PredictedObstacle.constant_velocity(late, t)], t)
    r = checker.check(traj)
    assert r.collides and r.first_contact is not None
    assert r.first_contact.obstacle_id == "late"
    # ego front reaches x = 19.1 (box face) at t = 1.53 s; the car reaches y = -0.95 near then
    assert 1.3 < r.first_contact.time_s < 2.0


def test_polygon_obstacle_non_convex() -> None:
    # an L-shaped wall; the trajectory passes through its notch without touching
    wall = ObstaclePolygon("L", np.array([[20, 1.5], [30, 1.5], [30, 5], [28, 5], [28, 3],
                                          [20, 3]], dtype=float))
    traj = _straight(y=0.0)
    checker = CollisionChecker(VehicleDims(), 0.0)
    checker.set_obstacles([wall])
    r = checker.check(traj)
    assert not r.collides
    assert r.min_distance_m == pytest.approx(0.55, abs=1e-6)
    r = CollisionChecker(VehicleDims(), 0.6)
    r.set_obstacles([wall])
    assert r.check(traj).collides


def test_bad_input_is_rejected_with_the_field_named() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory(np.array([0.0, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="yaw_rad has 1 samples"):
        Trajectory(np.array([0.0, 1.0]), np.zeros(2), np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="safety_margin_m"):
        CollisionChecker(VehicleDims(), -0.1)
    with pytest.raises(ValueError, match="rear_overhang_m"):
        VehicleDims(4.0, 2.0, 5.0)
    checker = CollisionChecker()
    box = ObstacleBox("a", 0, 0, 0, 1, 1)
    with pytest.raises(ValueError, match="duplicate obstacle ids"):
        checker.set_obstacles([box, box])
    t = np.arange(10) * 0.1
    mv = PredictedObstacle.constant_velocity(ObstacleBox("m", 5, 5, 0, 4, 2, 1, 0), t)
    with pytest.raises(ValueError, match="time grid"):
        checker.set_obstacles([], [mv])
    bowtie = ObstaclePolygon("bowtie", np.array([[0, 0], [2, 2], [2, 0], [0, 2.0]]))
    with pytest.raises(ValueError, match="'bowtie' is not a simple polygon"):
        checker.set_obstacles([bowtie])
    checker.set_obstacles([], [mv], t)
    with pytest.raises(ValueError, match="prefix of"):
        checker.check(Trajectory(t + 0.05, t, t, t))
    # a prefix of the grid is fine
    assert not checker.check(Trajectory(t[:5], -10 + t[:5], -10 + t[:5], 0 * t[:5])).collides


def test_no_obstacles_gives_infinite_distance() -> None:
    checker = CollisionChecker()
    checker.set_obstacles([])
    r = checker.check(_straight())
    assert not r.collides and math.isinf(r.min_distance_m) and r.closest_obstacle_id is None


def test_road_edge_check() -> None:
    road = shapely.box(-10, -3.0, 100, 3.0)
    edge = RoadEdgeChecker(road, VehicleDims())
    assert edge.check(_straight(y=0.0)).inside
    r = edge.check(_straight(y=2.5))  # half the car width over the edge
    assert not r.inside and r.first_exit_index == 0 and r.outside_area_m2 > 0.0
    # a lane change that clips the edge only between samples is still caught
    t = np.array([0.0, 1.0, 2.0])
    traj = Trajectory(t, np.array([0.0, 10.0, 20.0]), np.array([0.0, 1.5, 0.0]),
                      np.array([0.0, 0.0, 0.0]))
    assert not RoadEdgeChecker(road, VehicleDims(), margin_m=0.6).check(traj).inside
    assert RoadEdgeChecker(road, VehicleDims(), margin_m=0.0).check(traj).inside
    with pytest.raises(ValueError, match="margin_m"):
        RoadEdgeChecker(road, margin_m=-1.0)


def test_tree_broadphase_and_numpy_pruning_give_the_same_verdicts() -> None:
    """The DynamicAABBTree path (many static obstacles) and the numpy separating-axis path
    (few) decide the same contacts, first contact and minimum distance, and agree with shapely."""
    rng = np.random.default_rng(11)
    t = np.arange(25) * 0.1
    hits = 0
    for _ in range(25):
        static, moving = _random_scene(rng, 10, 2, t)
        # a sharp, non-convex polygon: its mitred offset reaches well beyond the margin
        px, py = rng.uniform(5, 30), rng.choice([-1.0, 1.0]) * rng.uniform(2.0, 7.0)
        static.append(ObstaclePolygon("p", np.array(
            [[px, py], [px + 4.0, py + 0.3], [px + 1.0, py + 0.6], [px + 0.5, py + 2.0]])))
        yaw = np.cumsum(rng.uniform(-0.05, 0.05, t.size))
        x = np.concatenate(([0.0], np.cumsum(8.0 * 0.1 * np.cos(yaw[:-1]))))
        y = rng.uniform(-3, 3) + np.concatenate(([0.0], np.cumsum(0.8 * np.sin(yaw[:-1]))))
        traj = Trajectory(t, x, y, yaw)
        tree = CollisionChecker(VehicleDims(), 0.3, tree_min_static=0)
        sat = CollisionChecker(VehicleDims(), 0.3, tree_min_static=10_000)
        ref = ShapelyCollisionChecker(VehicleDims(), 0.3)
        for c in (tree, sat, ref):
            c.set_obstacles(static, moving, t)
        ra, rb, rc = tree.check(traj), sat.check(traj), ref.check(traj)
        assert ra.collides == rb.collides == rc.collides
        assert ra.first_contact == rb.first_contact
        assert ra.first_contact_index == rc.first_contact_index
        assert ra.min_distance_m == rb.min_distance_m
        assert ra.closest_obstacle_id == rb.closest_obstacle_id
        # including the scenes where the sharp polygon is the closest obstacle (with 1 m tall
        # prisms fcl's GJK overestimated that distance by 0.1 m; see _BOX_HEIGHT_M)
        assert rb.min_distance_m == pytest.approx(rc.min_distance_m, abs=1e-4)
        hits += ra.collides
    assert 3 <= hits <= 22  # both verdicts exercised


def test_tree_min_static_must_be_non_negative() -> None:
    with pytest.raises(ValueError, match="tree_min_static"):
        CollisionChecker(VehicleDims(), 0.3, tree_min_static=-1)


def test_fcl_distance_box_to_convex_piece_matches_shapely() -> None:
    """Box to convex polygon piece (the prisms polygons are cut into): fcl's distance equals
    shapely's planar distance on 2,000 random pairs, including the configuration where 1 m
    tall prisms made fcl's GJK return witness points on opposite faces (4.945 m read as
    5.045 m)."""
    from ssti_plan.collision.fcl_checker import (
        _BOX_HEIGHT_M,
        _one_box,
        _polygon_pieces,
        _prism_convex,
    )

    def box_poly(b: np.ndarray) -> shapely.Polygon:
        return shapely.Polygon(box_corners_xy(b[0], b[1], b[2], b[3], b[4]))

    box = np.array([23.8, -2.6, 0.09, 4.8, 1.9])
    tri = np.array([[28.95594058, -1.48435621], [27.95594058, -2.08435621],
                    [31.95594058, -1.78435621]])
    cases = [(box, tri)]
    rng = np.random.default_rng(5)
    for _ in range(2000):
        b = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi),
                      rng.uniform(1, 5), rng.uniform(0.5, 2.5)])
        pts = rng.uniform(-8, 8, (int(rng.integers(3, 7)), 2))
        hull = shapely.MultiPoint(pts).convex_hull
        if hull.geom_type != "Polygon" or hull.area < 0.05:
            continue
        cases.append((b, np.asarray(shapely.geometry.polygon.orient(hull).exterior.coords)[:-1]))
    req = fcl.DistanceRequest()
    checked = 0
    for b, piece in cases:
        bp, pp = box_poly(b), shapely.Polygon(piece)
        truth = bp.distance(pp)
        if truth < 1e-3:
            continue  # touching or overlapping: the collide verdict decides, not the distance
        assert len(_polygon_pieces(pp)) == 1  # convex: one piece
        d = fcl.distance(_one_box(b, 0.0, _BOX_HEIGHT_M)[0],
                         fcl.CollisionObject(_prism_convex(piece, 0.0)), req, fcl.DistanceResult())
        assert d == pytest.approx(truth, abs=1e-4), (b, piece, d, truth)
        checked += 1
    assert checked > 500
