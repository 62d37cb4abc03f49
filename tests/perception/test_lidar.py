"""LIDAR model: ray casting against an independent shapely reference, occlusion, range limits,
noise, mounting pose, bad configuration; segmentation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from ssti_plan.perception import (
    LidarModel,
    ObstacleBox,
    ObstaclePolygon,
    Pose2D,
    SegmenterConfig,
    segment,
)


def _reference_ranges(lidar: LidarModel, ego: Pose2D, obstacles) -> np.ndarray:
    """Nearest intersection of each beam with the union of the obstacles, by shapely."""
    sp = lidar.sensor_pose(ego)
    polys = [
        shapely.Polygon(o.corners_xy() if isinstance(o, ObstacleBox) else o.vertices_xy)
        for o in obstacles
    ]
    union = shapely.union_all(polys)
    origin = shapely.Point(sp.x_m, sp.y_m)
    out = np.full(lidar.n_beams, np.inf)
    for k, a in enumerate(lidar.angles_rad):
        d = (math.cos(sp.yaw_rad + a), math.sin(sp.yaw_rad + a))
        ray = shapely.LineString(
            [(sp.x_m + lidar.range_min_m * d[0], sp.y_m + lidar.range_min_m * d[1]),
             (sp.x_m + lidar.range_max_m * d[0], sp.y_m + lidar.range_max_m * d[1])]
        )
        inter = ray.intersection(union)
        if not inter.is_empty:
            out[k] = origin.distance(inter)
    return out


@pytest.mark.parametrize("fov_deg", [360.0, 270.0, 359.0, 90.0])
def test_ray_cast_matches_shapely_reference(fov_deg: float) -> None:
    rng = np.random.default_rng(int(fov_deg))
    lidar = LidarModel(fov_rad=math.radians(fov_deg), resolution_rad=math.radians(1.0),
                       range_max_m=80.0)
    for _ in range(3):
        obstacles = [
            ObstacleBox(str(i), *rng.uniform(-50, 50, 2), rng.uniform(-3, 3),
                        rng.uniform(0.5, 8), rng.uniform(0.5, 3))
            for i in range(12)
        ]
        obstacles.append(ObstaclePolygon("poly", np.array([[5, 5], [12, 4], [10, 9], [8, 6.0]])))
        ego = Pose2D(*rng.uniform(-3, 3, 2), rng.uniform(-3, 3))
        scan = lidar.scan(ego, obstacles)
        ref = _reference_ranges(lidar, ego, obstacles)
        # a beam starting inside an obstacle has no defined return; none here
        np.testing.assert_array_equal(np.isfinite(scan.ranges_m), np.isfinite(ref))
        fin = np.isfinite(ref)
        assert fin.sum() > 10
        np.testing.assert_allclose(scan.ranges_m[fin], ref[fin], atol=1e-6)
        # hit points lie on the obstacle that the beam is attributed to
        for k in np.flatnonzero(fin):
            ob = obstacles[scan.hit_ids[k]]
            poly = shapely.Polygon(
                ob.corners_xy() if isinstance(ob, ObstacleBox) else ob.vertices_xy
            )
            assert poly.exterior.distance(shapely.Point(scan.points_xy[k])) < 1e-6


def test_occluded_box_gets_no_return() -> None:
    lidar = LidarModel()
    front = ObstacleBox("truck", 15.0, 0.0, 0.0, 8.0, 2.5)
    hidden = ObstacleBox("hidden", 30.0, 0.0, 0.0, 4.5, 1.8)
    scan = lidar.scan(Pose2D(0, 0, 0), [front, hidden])
    assert (scan.hit_ids == 0).sum() > 10
    assert not np.any(scan.hit_ids == 1)
    # without the truck it is seen
    scan = lidar.scan(Pose2D(0, 0, 0), [hidden])
    assert (scan.hit_ids == 0).sum() > 5


def test_range_limits() -> None:
    lidar = LidarModel(range_max_m=50.0, range_min_m=1.0, mount=Pose2D(0, 0, 0))
    far = ObstacleBox("far", 60.0, 0.0, 0.0, 2.0, 2.0)
    assert not lidar.scan(Pose2D(0, 0, 0), [far]).hit.any()
    assert lidar.scan(Pose2D(15, 0, 0), [far]).hit.any()
    scan = lidar.scan(Pose2D(0, 0, 0), [])
    assert not scan.hit.any() and np.all(np.isinf(scan.ranges_m))
    assert np.all(np.isnan(scan.points_xy)) and np.all(scan.hit_ids == -1)


def test_noise_has_the_configured_std() -> None:
    lidar = LidarModel(range_noise_std_m=0.05, mount=Pose2D(0, 0, 0))
    wall = ObstacleBox("wall", 20.0, 0.0, 0.0, 1.0, 60.0)
    clean = lidar.scan(Pose2D(0, 0, 0), [wall])
    noisy = lidar.scan(Pose2D(0, 0, 0), [wall], rng=np.random.default_rng(3))
    err = noisy.ranges_m[clean.hit] - clean.ranges_m[clean.hit]
    assert err.size > 300
    assert np.std(err) == pytest.approx(0.05, rel=0.15)
    assert abs(np.mean(err)) < 0.01


def test_mounting_pose_and_ego_pose() -> None:
    lidar = LidarModel(mount=Pose2D(1.5, 0.0, 0.0), range_noise_std_m=0.0)
    ego = Pose2D(10.0, 5.0, math.pi / 2)  # facing north
    sp = lidar.sensor_pose(ego)
    assert (sp.x_m, sp.y_m, sp.yaw_rad) == pytest.approx((10.0, 6.5, math.pi / 2))
    box = ObstacleBox("ahead", 10.0, 26.5, 0.0, 2.0, 2.0)  # face at y = 25.5
    scan = lidar.scan(ego, [box])
    k = int(np.argmin(np.abs(scan.angles_rad)))  # beam straight ahead
    assert scan.ranges_m[k] == pytest.approx(19.0)
    assert scan.points_xy[k] == pytest.approx([10.0, 25.5])


def test_default_model_is_an_automotive_scanner() -> None:
    lidar = LidarModel()
    assert lidar.n_beams == 1440 and lidar.wraps
    assert lidar.range_max_m == 200.0 and lidar.period_s == pytest.approx(0.08)
    assert np.all(np.diff(lidar.angles_rad) > 0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"fov_rad": 0.0}, "fov_rad"),
        ({"resolution_rad": -1.0}, "resolution_rad"),
        ({"range_min_m": 5.0, "range_max_m": 2.0}, "range_min_m"),
        ({"range_noise_std_m": -0.1}, "range_noise_std_m"),
        ({"rate_hz": 0.0}, "rate_hz"),
    ],
)
def test_bad_lidar_config_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        LidarModel(**kwargs)


def test_segmentation_splits_neighbours_and_merges_across_the_seam() -> None:
    lidar = LidarModel(mount=Pose2D(0, 0, 0))
    a = ObstacleBox("a", 20.0, 1.5, 0.0, 4.0, 1.8)
    b = ObstacleBox("b", 20.0, -1.5, 0.0, 4.0, 1.8)  # 1.2 m gap
    behind = ObstacleBox("behind", -15.0, 0.0, 0.0, 4.0, 3.0)  # straddles the +-pi seam
    scan = lidar.scan(Pose2D(0, 0, 0), [a, b, behind])
    clusters = segment(scan)
    assert len(clusters) == 3
    owners = [set(scan.hit_ids[c.beam_indices].tolist()) for c in clusters]
    assert sorted(owners, key=min) == [{0}, {1}, {2}]  # one cluster per obstacle
    seam = [c for c in clusters if set(scan.hit_ids[c.beam_indices].tolist()) == {2}][0]
    assert seam.beam_indices.min() < 10 and seam.beam_indices.max() > lidar.n_beams - 10


def test_segmentation_drops_tiny_clusters_and_validates_config() -> None:
    lidar = LidarModel(mount=Pose2D(0, 0, 0))
    pole = ObstacleBox("pole", 60.0, 0.0, 0.0, 0.1, 0.1)  # 1-2 beams at 60 m
    scan = lidar.scan(Pose2D(0, 0, 0), [pole])
    assert 0 < scan.hit.sum() < 3
    assert segment(scan) == []
    assert len(segment(scan, SegmenterConfig(min_points=1))) == 1
    with pytest.raises(ValueError, match="max_gap_beams"):
        SegmenterConfig(max_gap_beams=0)
