"""Box fit of scanned objects and tracking: known poses, movers' speed, static/moving,
occlusion, track deletion, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.perception import (
    BoxFitConfig,
    Cluster,
    LidarModel,
    ObstacleBox,
    Pose2D,
    Tracker,
    TrackerConfig,
    fit_box,
    fit_boxes,
    segment,
)


def _axis_error_deg(a: float, b: float) -> float:
    """Angle between two box axes (modulo pi) [deg]."""
    return abs(math.degrees(math.remainder(a - b, math.pi)))


def _heading_error_deg(a: float, b: float) -> float:
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


@pytest.mark.parametrize(
    ("x", "y", "yaw_deg", "shape"),
    [(20.0, 6.0, 30.0, "L"), (-15.0, 12.0, -50.0, "L"), (35.0, -20.0, 75.0, "L"),
     (8.0, -8.0, 10.0, "L"), (60.0, 25.0, 120.0, "I")],
)
def test_box_at_known_pose_is_detected(x: float, y: float, yaw_deg: float, shape: str) -> None:
    """A car at a known pose: centre within 0.3 m, heading within 5 deg. In the last case the
    short side is seen at 7 degrees from 65 m (beams 2 m apart along it): it does not count as
    seen, and the hidden depth comes from the vehicle prior (4.5 x 1.8 m, the car's size)."""
    lidar = LidarModel()
    truth = ObstacleBox("car", x, y, math.radians(yaw_deg), 4.5, 1.8)
    rng = np.random.default_rng(11)
    scan = lidar.scan(Pose2D(0, 0, 0), [truth], rng=rng)
    clusters = segment(scan)
    assert len(clusters) == 1
    fit = fit_box(clusters[0])
    assert fit.shape == shape
    assert math.hypot(fit.x_m - x, fit.y_m - y) <= 0.3
    assert _axis_error_deg(fit.yaw_rad, truth.yaw_rad) <= 5.0
    assert fit.length_m == pytest.approx(4.5, abs=0.3)
    assert fit.width_m == pytest.approx(1.8, abs=0.3)


def test_box_seen_from_behind_keeps_its_near_face() -> None:
    """Only the rear face is visible: the near face is exact, the depth is the prior."""
    lidar = LidarModel(mount=Pose2D(0, 0, 0))
    truth = ObstacleBox("lead", 25.0, 0.0, 0.0, 4.5, 1.8)
    scan = lidar.scan(Pose2D(0, 0, 0), [truth], rng=np.random.default_rng(2))
    fit = fit_box(segment(scan)[0], BoxFitConfig(prior_length_m=4.5))
    assert fit.shape == "I"
    assert _axis_error_deg(fit.yaw_rad, 0.0) <= 5.0
    assert fit.length_m == pytest.approx(4.5)
    near_face_x = fit.x_m - 0.5 * fit.length_m
    assert near_face_x == pytest.approx(22.75, abs=0.05)
    assert math.hypot(fit.x_m - 25.0, fit.y_m) <= 0.3
    # the prior is only used for the hidden side: a short prior moves the centre, not the face
    fit2 = fit_box(segment(scan)[0], BoxFitConfig(prior_length_m=3.0))
    assert fit2.x_m - 0.5 * fit2.length_m == pytest.approx(22.75, abs=0.05)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(2.0, 8.0),
    st.floats(1.0, 3.0),
    st.integers(0, 2**31 - 1),
)
def test_fit_recovers_the_axis_of_two_noisy_sides(yaw: float, length: float, width: float,
                                                   seed: int) -> None:
    rng = np.random.default_rng(seed)
    c, s = math.cos(yaw), math.sin(yaw)
    # corner at the origin, sides along the axis and its normal
    u = np.linspace(0.0, length, 25)
    v = np.linspace(0.0, width, 12)
    pts = np.vstack((np.column_stack((u * c, u * s)), np.column_stack((-v * s, v * c))))
    pts += rng.normal(0.0, 0.02, pts.shape)
    sensor = (-5.0 * (c - s), -5.0 * (s + c))  # outside, facing the corner
    fit = fit_box(Cluster(pts, np.arange(len(pts)), sensor))
    assert np.isfinite([fit.x_m, fit.y_m, fit.yaw_rad, fit.length_m, fit.width_m]).all()
    # box axes are equivalent modulo pi/2 (which one is the length axis depends on the extents)
    assert abs(math.degrees(math.remainder(fit.yaw_rad - yaw, math.pi / 2))) <= 2.0
    if abs(length - width) > 0.2:
        axis = yaw if length > width else yaw + math.pi / 2
        assert _axis_error_deg(fit.yaw_rad, axis) <= 2.0
    assert fit.length_m >= fit.width_m
    assert -math.pi / 2 <= fit.yaw_rad < math.pi / 2


def test_batched_fit_equals_one_by_one() -> None:
    lidar = LidarModel()
    rng = np.random.default_rng(5)
    obs = [ObstacleBox(str(i), *rng.uniform(-40, 40, 2), rng.uniform(-3, 3), 4.5, 1.8)
           for i in range(10)]
    clusters = segment(lidar.scan(Pose2D(0, 0, 0), obs, rng=rng))
    batch = fit_boxes(clusters)
    for c, f in zip(clusters, batch, strict=True):
        g = fit_box(c)
        assert (f.x_m, f.y_m, f.yaw_rad, f.length_m, f.width_m) == pytest.approx(
            (g.x_m, g.y_m, g.yaw_rad, g.length_m, g.width_m))


def _run(tracker: Tracker, lidar: LidarModel, ego_at, obstacles_at, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        t = k * lidar.period_s
        scan = lidar.scan(ego_at(t), obstacles_at(t), t_s=t, rng=rng)
        out = tracker.update(scan, t)
    return out


@pytest.mark.parametrize(
    ("vx", "vy", "y0"),
    [(8.0, 0.0, 8.0), (-12.0, 0.0, -4.0), (3.0, 4.0, 10.0), (0.0, -6.0, 25.0)],
)
def test_mover_speed_after_10_scans(vx: float, vy: float, y0: float) -> None:
    lidar = LidarModel()
    mover = ObstacleBox("mover", 20.0, y0, math.atan2(vy, vx), 4.5, 1.8, vx, vy)
    parked = ObstacleBox("parked", 30.0, -10.0, 0.3, 4.5, 1.8)
    tracks = _run(Tracker(), lidar, lambda t: Pose2D(0, 0, 0),
                  lambda t: [mover.at_time(t), parked], 10)
    assert len(tracks) == 2
    t_end = 9 * lidar.period_s
    truth = mover.at_time(t_end)
    m = min(tracks, key=lambda o: math.hypot(o.x_m - truth.x_m, o.y_m - truth.y_m))
    p = next(o for o in tracks if o is not m)
    assert abs(m.speed_mps - math.hypot(vx, vy)) <= 0.3
    assert m.is_moving and not p.is_moving
    assert _heading_error_deg(m.yaw_rad, mover.yaw_rad) <= 5.0
    assert math.hypot(m.x_m - truth.x_m, m.y_m - truth.y_m) <= 0.3
    assert p.speed_mps < 0.5
    assert m.age_s == pytest.approx(t_end)


def test_mover_speed_with_a_moving_ego() -> None:
    """The ego drives at 10 m/s behind a slower lead car (only its rear face visible)."""
    lidar = LidarModel()
    lead = ObstacleBox("lead", 30.0, 0.0, 0.0, 4.5, 1.8, 6.0, 0.0)
    tracks = _run(Tracker(), lidar, lambda t: Pose2D(10.0 * t, 0.0, 0.0),
                  lambda t: [lead.at_time(t)], 10)
    assert len(tracks) == 1
    assert abs(tracks[0].speed_mps - 6.0) <= 0.3
    assert tracks[0].vx_mps > 0 and tracks[0].is_moving


def test_occluded_object_is_not_reported() -> None:
    lidar = LidarModel()
    truck = ObstacleBox("truck", 15.0, 0.0, 0.0, 10.0, 2.6)
    hidden = ObstacleBox("hidden", 30.0, 0.0, 0.0, 4.5, 1.8)
    visible = ObstacleBox("visible", 30.0, 15.0, 0.0, 4.5, 1.8)
    tracks = _run(Tracker(), lidar, lambda t: Pose2D(0, 0, 0),
                  lambda t: [truck, hidden, visible], 5)
    assert len(tracks) == 2
    for tr in tracks:
        assert math.hypot(tr.x_m - hidden.x_m, tr.y_m - hidden.y_m) > 5.0
    assert min(math.hypot(tr.x_m - 30.0, tr.y_m - 15.0) for tr in tracks) < 0.3


def test_track_is_deleted_after_max_misses_and_ids_are_stable() -> None:
    lidar = LidarModel()
    cfg = TrackerConfig(max_misses=3)
    tracker = Tracker(cfg)
    car = ObstacleBox("car", 20.0, 5.0, 0.5, 4.5, 1.8)
    other = ObstacleBox("other", -20.0, 5.0, 0.0, 4.5, 1.8)
    rng = np.random.default_rng(1)
    ids = set()
    t = 0.0
    for _ in range(4):
        tracks = tracker.update(lidar.scan(Pose2D(0, 0, 0), [car, other], t, rng), t)
        ids.add(tuple(sorted(tr.id for tr in tracks)))
        t += lidar.period_s
    assert len(ids) == 2 and len(max(ids, key=len)) == 2  # unconfirmed first, then stable
    for k in range(cfg.max_misses):
        tracks = tracker.update(lidar.scan(Pose2D(0, 0, 0), [other], t, rng), t)
        t += lidar.period_s
        coasting = [tr for tr in tracks if tr.misses > 0]
        assert len(coasting) == 1 and coasting[0].misses == k + 1
    tracks = tracker.update(lidar.scan(Pose2D(0, 0, 0), [other], t, rng), t)
    assert len(tracks) == 1 and tracker.n_tracks == 1
    assert tracks[0].x_m < 0


def test_tracker_accepts_clusters_and_fits_and_rejects_bad_input() -> None:
    lidar = LidarModel()
    scan = lidar.scan(Pose2D(0, 0, 0), [ObstacleBox("a", 10, 3, 0.2, 4, 2)])
    clusters = segment(scan)
    tr = Tracker(TrackerConfig(confirm_hits=1))
    assert len(tr.update(clusters, 0.0)) == 1
    assert len(tr.update(fit_boxes(clusters), 0.1)) == 1
    assert tr.update([], 0.2)[0].misses == 1
    with pytest.raises(ValueError, match="backwards"):
        tr.update([], 0.1)
    with pytest.raises(TypeError, match="Scan"):
        tr.update([1, 2], 0.3)  # type: ignore[list-item]
    with pytest.raises(ValueError, match="moving_off_mps"):
        TrackerConfig(moving_on_mps=0.5, moving_off_mps=1.0)
    with pytest.raises(ValueError, match="meas_std_m"):
        TrackerConfig(meas_std_m=0.0)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 8))
def test_tracker_outputs_are_finite_and_ids_unique(seed: int, n_obstacles: int) -> None:
    """Random scenes (overlapping boxes allowed) and a moving ego: every reported field is
    finite and track ids are unique."""
    rng = np.random.default_rng(seed)
    lidar = LidarModel(resolution_rad=math.radians(0.5))
    obstacles = [
        ObstacleBox(str(i), *rng.uniform(-30, 30, 2), rng.uniform(-3, 3),
                    rng.uniform(0.3, 8.0), rng.uniform(0.3, 3.0), *rng.uniform(-10, 10, 2))
        for i in range(n_obstacles)
    ]
    tracker = Tracker()
    for k in range(6):
        t = k * lidar.period_s
        ego = Pose2D(5.0 * t, 0.0, 0.1 * t)
        tracks = tracker.update(lidar.scan(ego, [o.at_time(t) for o in obstacles], t, rng), t)
        ids = [tr.id for tr in tracks]
        assert len(ids) == len(set(ids))
        for tr in tracks:
            vals = [tr.x_m, tr.y_m, tr.yaw_rad, tr.length_m, tr.width_m, tr.vx_mps, tr.vy_mps,
                    tr.speed_mps, tr.age_s, tr.pos_std_m]
            assert all(math.isfinite(v) for v in vals), tr
            assert tr.length_m >= 0.0 and tr.width_m >= 0.0 and tr.pos_std_m > 0.0
