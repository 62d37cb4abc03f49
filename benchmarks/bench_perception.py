"""Benchmarks of perception and collision checking.

``lidar_frame``: one perception frame on the DARPA sample map: ray cast (1,440 beams, 20
obstacles: 12 parked, 8 driving along lanes), segmentation + box fit, tracking, map association
(``LaneMap.world_view``). One sample = one frame of a continuous drive (the ego at 10 m/s along
lane 3.1), so the tracker carries its tracks from frame to frame. Goal <= 5 ms. ``extra`` reports
the median of each stage.

``collision_trajectory``: ``CollisionChecker.check`` of a 50-pose trajectory (0.1 s steps, a gentle
curve at 10 m/s) against 20 obstacles (15 static boxes, 5 moving with constant-velocity
predictions) with the trees built once per tick. Goal <= 0.3 ms. Baseline:
``collision_trajectory_shapely``, the same check with shapely polygons and an STRtree.
``collision_trajectory_contact``: the same with a trajectory that hits an obstacle (includes the
first-contact refinement). ``collision_set_obstacles``: the per-tick tree build.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import rndf
from benchmarks.harness import Case
from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    ShapelyCollisionChecker,
    Trajectory,
    VehicleDims,
)
from ssti_plan.perception import (
    EgoState,
    LaneMap,
    LidarModel,
    ObstacleBox,
    Pose2D,
    Tracker,
    fit_boxes,
    lane_map_from_network,
    segment,
)

EGO_SPEED_MPS = 10.0
EGO_LANE = "3.1"


@dataclass
class _Mover:
    """A scripted obstacle driving along a lane centreline at constant speed."""

    box: ObstacleBox
    lane: str
    s0_m: float
    speed_mps: float


@dataclass
class _Scene:
    lane_map: LaneMap
    lidar: LidarModel
    parked: list[ObstacleBox]
    movers: list[_Mover]
    ego_s0_m: float
    tracker: Tracker = field(default_factory=Tracker)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    frame: int = 0
    stages: dict[str, list[float]] = field(default_factory=dict)

    def ego_pose(self, t_s: float) -> Pose2D:
        x, y, h = self.lane_map.lane(EGO_LANE).point_at(self.ego_s0_m + EGO_SPEED_MPS * t_s)
        return Pose2D(x, y, h)

    def obstacles(self, t_s: float) -> list[ObstacleBox]:
        out = list(self.parked)
        for m in self.movers:
            lane = self.lane_map.lane(m.lane)
            x, y, h = lane.point_at(m.s0_m + m.speed_mps * t_s)
            out.append(ObstacleBox(m.box.id, x, y, h, m.box.length_m, m.box.width_m,
                                   m.speed_mps * math.cos(h), m.speed_mps * math.sin(h)))
        return out

    def step(self) -> tuple[float, Any, list[ObstacleBox]]:
        """One frame: returns (time, world view, ground-truth obstacles)."""
        t = self.frame * self.lidar.period_s
        self.frame += 1
        ego = self.ego_pose(t)
        truth = self.obstacles(t)
        t0 = time.perf_counter()
        scan = self.lidar.scan(ego, truth, t_s=t, rng=self.rng)
        t1 = time.perf_counter()
        fits = fit_boxes(segment(scan))
        t2 = time.perf_counter()
        tracks = self.tracker.update(fits, t)
        t3 = time.perf_counter()
        view = self.lane_map.world_view(EgoState(ego, EGO_SPEED_MPS), tracks, t_s=t,
                                        ego_lane_id=EGO_LANE)
        t4 = time.perf_counter()
        for name, dt in (("raycast", t1 - t0), ("segment_fit", t2 - t1), ("track", t3 - t2),
                         ("fusion", t4 - t3), ("frame", t4 - t0)):
            self.stages.setdefault(name, []).append(dt)
        return t, view, truth


_scene_cache: dict[str, _Scene] = {}


def _scene() -> _Scene:
    if "s" in _scene_cache:
        return _scene_cache["s"]
    net = rndf.load_builtin("darpa_sample")
    lane_map = lane_map_from_network(net)
    rng = np.random.default_rng(42)
    ego_s0 = 150.0
    parked = []
    # 12 cars parked on the kerb (right of the lane direction) of both lanes of segment 3, from
    # 40 m behind to 130 m ahead of the ego's start; the lanes themselves stay free for movers
    ego_xy = np.array([lane_map.lane(EGO_LANE).point_at(ego_s0)[:2]])
    for k in range(12):
        lane = lane_map.lane("3.1" if k % 2 else "3.2")
        s_ego = float(lane.project(ego_xy)[0][0])
        direction = 1.0 if lane.lane_id == EGO_LANE else -1.0
        s = s_ego + direction * (-40.0 + 14.0 * k + float(rng.uniform(-2.0, 2.0)))
        x, y, h = lane.point_at(s)
        off = -2.7  # to the right of the lane centre
        parked.append(ObstacleBox(f"parked{k}", x - off * math.sin(h), y + off * math.cos(h),
                                  h + float(rng.uniform(-0.05, 0.05)),
                                  float(rng.uniform(4.0, 5.0)), float(rng.uniform(1.7, 1.9))))
    movers = []
    opp = lane_map.lane("3.2")
    s_ego_on_opp = float(opp.project(np.array([[*lane_map.lane(EGO_LANE).point_at(ego_s0)[:2]]]))
                         [0][0])
    for k in range(8):
        if k < 5:
            lane_id, s0 = "3.2", s_ego_on_opp - 30.0 - 18.0 * k  # oncoming, ahead of the ego
            speed = 8.0 + k
        else:
            lane_id, s0, speed = "3.1", ego_s0 - 25.0 - 12.0 * (k - 5), 9.0  # behind the ego
        movers.append(_Mover(ObstacleBox(f"mover{k}", 0, 0, 0, 4.5, 1.8), lane_id, s0, speed))
    scene = _Scene(lane_map, LidarModel(), parked, movers, ego_s0)
    _scene_cache["s"] = scene
    return scene


def _frame_check() -> None:
    scene = _Scene(_scene().lane_map, LidarModel(), _scene().parked, _scene().movers,
                   _scene().ego_s0_m)
    for _ in range(15):
        t, view, truth = scene.step()
    lidar = scene.lidar
    scan = lidar.scan(scene.ego_pose(t), truth, t_s=t)
    seen = np.bincount(scan.hit_ids[scan.hit_ids >= 0], minlength=len(truth))
    objs = {o.object_id: o for o in view.objects}
    tracks = scene.tracker.tracks()
    assert len(truth) == 20
    matched = 0
    for k, ob in enumerate(truth):
        if seen[k] < 15:
            continue
        near = [tr for tr in tracks if math.hypot(tr.x_m - ob.x_m, tr.y_m - ob.y_m) < 1.0]
        assert near, f"{ob.id} seen by {seen[k]} beams but not tracked"
        tr = near[0]
        if ob.vx_mps or ob.vy_mps:
            assert abs(tr.speed_mps - ob.speed_mps) < 1.0, (ob.id, tr.speed_mps, ob.speed_mps)
        truth_lanes = scene.lane_map.locate([ob])[0].lane_ids
        assert objs[tr.id].lane_ids[:1] == truth_lanes[:1], (ob.id, truth_lanes,
                                                           objs[tr.id].lane_ids)
        matched += 1
    assert matched >= 6, matched  # the rest are occluded or far
    assert view.ego_lane_id == EGO_LANE


def _frame_measure(n: int) -> list[float]:
    scene = _scene()
    for _ in range(5):  # fill the tracker
        scene.step()
    scene.stages.clear()
    for _ in range(n):
        scene.step()
    return list(scene.stages["frame"])


def _frame_extra() -> dict[str, Any]:
    st = _scene().stages
    return {
        "stage_median_ms": {k: 1e3 * statistics.median(v) for k, v in st.items()},
        "n_beams": LidarModel().n_beams,
        "n_obstacles": 20,
        "n_tracks_last": len(_scene().tracker.tracks()),
    }


# -- collision --------------------------------------------------------------------------------

DT_S = 0.1
N_POSES = 50


def _collision_inputs(contact: bool) -> tuple[Trajectory, list[ObstacleBox], list[PredictedObstacle],
                                              np.ndarray]:
    rng = np.random.default_rng(7)
    t = np.arange(N_POSES) * DT_S
    yaw = 0.004 * np.arange(N_POSES)  # a gentle left curve
    x = np.concatenate(([0.0], np.cumsum(EGO_SPEED_MPS * DT_S * np.cos(yaw[:-1]))))
    y = np.concatenate(([0.0], np.cumsum(EGO_SPEED_MPS * DT_S * np.sin(yaw[:-1]))))
    traj = Trajectory(t, x, y, yaw)
    static = []
    for k in range(15):
        s = 4.0 + 3.3 * k
        side = 1.0 if k % 2 else -1.0
        lateral = side * float(rng.uniform(2.6, 6.0))
        i = min(int(s / (EGO_SPEED_MPS * DT_S)), N_POSES - 1)
        cx = x[i] - lateral * math.sin(yaw[i])
        cy = y[i] + lateral * math.cos(yaw[i])
        static.append(ObstacleBox(f"s{k}", cx, cy, float(yaw[i] + rng.uniform(-0.3, 0.3)),
                                  float(rng.uniform(3.5, 5.0)), float(rng.uniform(1.5, 2.0))))
    if contact:
        i = 30
        static[7] = ObstacleBox("s7", float(x[i]), float(y[i] + 1.2), float(yaw[i]), 4.5, 1.8)
    moving = []
    for k in range(5):
        box = ObstacleBox(f"m{k}", 10.0 + 9.0 * k, 3.7 + 0.3 * k, math.pi, 4.5, 1.8,
                          -float(rng.uniform(6.0, 12.0)), 0.0)
        moving.append(PredictedObstacle.constant_velocity(box, t))
    return traj, static, moving, t


_checkers: dict[str, Any] = {}


def _checker(kind: str, contact: bool) -> tuple[Any, Trajectory]:
    key = f"{kind}-{contact}"
    if key not in _checkers:
        traj, static, moving, t = _collision_inputs(contact)
        cls = CollisionChecker if kind == "fcl" else ShapelyCollisionChecker
        chk = cls(VehicleDims(), safety_margin_m=0.3)
        chk.set_obstacles(static, moving, t)
        _checkers[key] = (chk, traj)
    return _checkers[key]


def _collision_check(contact: bool) -> None:
    a, traj = _checker("fcl", contact)
    b, _ = _checker("shapely", contact)
    ra, rb = a.check(traj), b.check(traj)
    assert ra.collides == rb.collides == contact, (ra, rb)
    assert ra.first_contact_index == rb.first_contact_index
    assert abs(ra.min_distance_m - rb.min_distance_m) < 1e-4, (ra.min_distance_m, rb.min_distance_m)
    if not contact:
        assert 0.0 < ra.min_distance_m < 2.0  # a realistic near pass, not an empty scene


_inputs_cache: dict[str, Any] = {}


def _set_obstacles_fn() -> None:
    if "in" not in _inputs_cache:
        _inputs_cache["in"] = _collision_inputs(False)
        _inputs_cache["chk"] = CollisionChecker(VehicleDims(), safety_margin_m=0.3)
    _, static, moving, t = _inputs_cache["in"]
    _inputs_cache["chk"].set_obstacles(static, moving, t)


def cases(quick: bool) -> list[Case]:
    fcl_chk = lambda: _checker("fcl", False)  # noqa: E731
    shp_chk = lambda: _checker("shapely", False)  # noqa: E731
    return [
        Case(
            name="lidar_frame",
            measure=_frame_measure,
            repeats=100,
            quick_repeats=10,
            check=_frame_check,
            extra=_frame_extra,
            goal_s=5e-3,
            description="ray cast 1,440 beams x 20 obstacles + segment/fit + track + fusion",
        ),
        Case(
            name="collision_trajectory",
            fn=lambda: fcl_chk()[0].check(fcl_chk()[1]),
            baseline="collision_trajectory_shapely",
            repeats=300,
            quick_repeats=20,
            check=lambda: _collision_check(False),
            goal_s=3e-4,
            description="fcl: 50-pose swept trajectory vs 15 static + 5 moving obstacles",
        ),
        Case(
            name="collision_trajectory_shapely",
            fn=lambda: shp_chk()[0].check(shp_chk()[1]),
            repeats=300,
            quick_repeats=20,
            check=lambda: _collision_check(False),
            description="the same check with shapely polygons + STRtree",
        ),
        Case(
            name="collision_trajectory_contact",
            fn=lambda: _checker("fcl", True)[0].check(_checker("fcl", True)[1]),
            repeats=200,
            quick_repeats=10,
            check=lambda: _collision_check(True),
            description="fcl check of a colliding trajectory (first-contact refinement included)",
        ),
        Case(
            name="collision_set_obstacles",
            fn=_set_obstacles_fn,
            repeats=100,
            quick_repeats=5,
            description="per-tick build of the fcl trees (inflated and plain, 20 obstacles)",
        ),
    ]
