"""Benchmarks of perception, the placement of objects on lanes and collision checking.

``lidar_frame``: one perception frame on the DARPA sample map, as the closed loop runs it: ray
cast (1,440 beams, 20 obstacles: 12 parked, 8 driving along lanes), segmentation + box fit,
tracking, and the placement of the tracks on the Multi-Lane Route's lanes (``locate_ego`` +
``cim.observe``, the MLR of a route along lane 3.1 with the opposing lane 3.2 in its group).
One sample = one frame of a continuous drive (the ego at 10 m/s along lane 3.1), so the tracker
carries its tracks from frame to frame. Goal <= 5 ms. ``extra`` reports the median of each
stage.

``observe_tracks_{5,20,50}``: ``cim.observe`` alone, N objects placed on the MLR of the route
1.1.1 -> 13.1.5 (20 lane segments in 12 groups) with the ego in group 2 (lane 3.1, opposing
3.2): half the objects in the group's lanes, the rest on the other roads within 150 m.
Baseline: ``project_point_by_point_20``, only the projections ``observe_tracks_20`` needs (20
centres onto the group's two lanes and the next group's lane) made one ``LanePolyline.project``
call per point, as ``observe`` made them before its one bulk projection per lane; the ratio is
the whole placement against that part of its former cost.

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
from functools import cache
from typing import Any

import numpy as np

import rndf
from benchmarks.harness import Case
from rndf import LaneId, WaypointId
from ssti_plan.cim import CimEgo, CimParams, CimWorld, locate_ego, observe
from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    ShapelyCollisionChecker,
    Trajectory,
    VehicleDims,
)
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.perception import (
    LidarModel,
    ObstacleBox,
    Pose2D,
    Tracker,
    fit_boxes,
    segment,
)
from ssti_plan.routing import RoutePlanner
from ssti_plan.routing.lanes import LanePolyline

EGO_SPEED_MPS = 10.0
EGO_LANE = LaneId(3, 1)
OPP_LANE = LaneId(3, 2)
CIM = CimParams()


@cache
def _mlr(a: str, b: str) -> MultiLaneRoute:
    """The MLR of the route from ``a`` to ``b`` on the DARPA sample map (built once)."""
    planner = RoutePlanner(rndf.load_builtin("darpa_sample"))
    route = planner.route(WaypointId.parse(a), WaypointId.parse(b))
    return MultiLaneRoute.build(planner.graph, route)


def _on(poly: LanePolyline, s_m: float, offset_m: float = 0.0) -> tuple[float, float, float]:
    """(x, y, heading) at station ``s_m`` of a lane, ``offset_m`` to its left [m]."""
    x, y = poly.point_at(s_m)
    h = poly.heading_at(s_m)
    return x - offset_m * math.sin(h), y + offset_m * math.cos(h), h


@dataclass
class _Mover:
    """A scripted obstacle driving along a lane centreline at constant speed."""

    box: ObstacleBox
    lane: LaneId
    s0_m: float
    speed_mps: float


@dataclass
class _Scene:
    mlr: MultiLaneRoute
    lidar: LidarModel
    parked: list[ObstacleBox]
    movers: list[_Mover]
    ego_s0_m: float
    tracker: Tracker = field(default_factory=Tracker)
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    frame: int = 0
    stages: dict[str, list[float]] = field(default_factory=dict)

    def poly(self, lane: LaneId) -> LanePolyline:
        return next(ml.polyline for ml in self.mlr.lanes if ml.lane == lane)

    def ego_pose(self, t_s: float) -> Pose2D:
        return Pose2D(*_on(self.poly(EGO_LANE), self.ego_s0_m + EGO_SPEED_MPS * t_s))

    def obstacles(self, t_s: float) -> list[ObstacleBox]:
        out = list(self.parked)
        for m in self.movers:
            x, y, h = _on(self.poly(m.lane), m.s0_m + m.speed_mps * t_s)
            out.append(ObstacleBox(m.box.id, x, y, h, m.box.length_m, m.box.width_m,
                                   m.speed_mps * math.cos(h), m.speed_mps * math.sin(h)))
        return out

    def step(self) -> tuple[float, CimEgo, CimWorld, list[ObstacleBox]]:
        """One frame: returns (time, the ego and the world on the MLR, ground truth)."""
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
        found = locate_ego(self.mlr, ego.x_m, ego.y_m, ego.yaw_rad, EGO_SPEED_MPS, t, group=0)
        assert found is not None, "the benchmark's ego is on its lane"
        cim_ego = found.ego
        world = observe(self.mlr, cim_ego, tracks, CIM, EGO_SPEED_MPS)
        t4 = time.perf_counter()
        for name, dt in (("raycast", t1 - t0), ("segment_fit", t2 - t1), ("track", t3 - t2),
                         ("placement", t4 - t3), ("frame", t4 - t0)):
            self.stages.setdefault(name, []).append(dt)
        return t, cim_ego, world, truth


_scene_cache: dict[str, _Scene] = {}


def _scene() -> _Scene:
    if "s" in _scene_cache:
        return _scene_cache["s"]
    mlr = _mlr("3.1.1", "3.1.6")
    rng = np.random.default_rng(42)
    ego_s0 = 150.0
    own = next(ml.polyline for ml in mlr.lanes if ml.lane == EGO_LANE)
    opp = next(ml.polyline for ml in mlr.lanes if ml.lane == OPP_LANE)
    ego_x, ego_y = own.point_at(ego_s0)
    s_ego_on_opp = opp.project(ego_x, ego_y).s_m
    parked = []
    # 12 cars parked on the kerb (right of the lane direction) of both lanes of segment 3, from
    # 40 m behind to 130 m ahead of the ego's start; the lanes themselves stay free for movers
    for k in range(12):
        poly, s_ego, direction = (own, ego_s0, 1.0) if k % 2 else (opp, s_ego_on_opp, -1.0)
        s = s_ego + direction * (-40.0 + 14.0 * k + float(rng.uniform(-2.0, 2.0)))
        x, y, h = _on(poly, s, -2.7)  # to the right of the lane centre
        parked.append(ObstacleBox(f"parked{k}", x, y, h + float(rng.uniform(-0.05, 0.05)),
                                  float(rng.uniform(4.0, 5.0)), float(rng.uniform(1.7, 1.9))))
    movers = []
    for k in range(8):
        if k < 5:
            lane, s0 = OPP_LANE, s_ego_on_opp - 30.0 - 18.0 * k  # oncoming, ahead of the ego
            speed = 8.0 + k
        else:
            lane, s0, speed = EGO_LANE, ego_s0 - 25.0 - 12.0 * (k - 5), 9.0  # behind the ego
        movers.append(_Mover(ObstacleBox(f"mover{k}", 0, 0, 0, 4.5, 1.8), lane, s0, speed))
    scene = _Scene(mlr, LidarModel(), parked, movers, ego_s0)
    _scene_cache["s"] = scene
    return scene


def _frame_check() -> None:
    base = _scene()
    scene = _Scene(base.mlr, LidarModel(), base.parked, base.movers, base.ego_s0_m)
    for _ in range(15):
        t, cim_ego, world, truth = scene.step()
    assert scene.mlr[cim_ego.lane].lane == EGO_LANE
    scan = scene.lidar.scan(scene.ego_pose(t), truth, t_s=t)
    seen = np.bincount(scan.hit_ids[scan.hit_ids >= 0], minlength=len(truth))
    # the ground truth placed on the same lanes by the same function
    true_world = observe(scene.mlr, cim_ego, truth, CIM, EGO_SPEED_MPS)
    tracks = scene.tracker.tracks()
    assert len(truth) == 20
    matched = in_lane = 0
    for k, ob in enumerate(truth):
        if seen[k] < 15:
            continue
        near = [tr for tr in tracks if math.hypot(tr.x_m - ob.x_m, tr.y_m - ob.y_m) < 1.0]
        assert near, f"{ob.id} seen by {seen[k]} beams but not tracked"
        tr = near[0]
        if ob.vx_mps or ob.vy_mps:
            assert abs(tr.speed_mps - ob.speed_mps) < 1.0, (ob.id, tr.speed_mps, ob.speed_mps)
        want = {o.lane: o for o in true_world.objects if o.id == ob.id}
        got = {o.lane: o for o in world.objects if o.id == str(tr.id)}
        assert set(got) == set(want), (ob.id, sorted(want), sorted(got))
        for j, o in got.items():
            mid, true_mid = 0.5 * (o.s_back_m + o.s_front_m), 0.5 * (
                want[j].s_back_m + want[j].s_front_m)
            assert abs(mid - true_mid) < 1.0, (ob.id, j, mid, true_mid)
        in_lane += bool(got)
        matched += 1
    assert matched >= 6, matched  # the rest are occluded or far
    assert in_lane >= 3, in_lane  # the movers (the parked cars stand beside the lanes)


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


# -- the placement on the MLR's lanes alone ---------------------------------------------------

#: the ego in group 2 of the long route's MLR (lane 3.1), this far along its stretch [m]
EGO_GROUP = 2
EGO_ALONG_M = 100.0


@dataclass(frozen=True)
class _Placement:
    """N objects around the ego on a realistic MLR, with where each was put."""

    mlr: MultiLaneRoute
    ego: CimEgo
    boxes: tuple[ObstacleBox, ...]
    #: per object put in the ego's group: its MLR lane and its centre's station from the ego
    #: in the route direction [m]; None for the objects put on other roads
    truth: tuple[tuple[int, float] | None, ...]


@cache
def _placement(n: int) -> _Placement:
    mlr = _mlr("1.1.1", "13.1.5")
    route = next(ml.index for ml in mlr.lanes if ml.group == EGO_GROUP and ml.role == "route")
    ego_s = mlr[route].s_start_m + EGO_ALONG_M
    ego = CimEgo(route, ego_s, EGO_SPEED_MPS)
    ex, ey = mlr[route].polyline.point_at(ego_s)
    rng = np.random.default_rng(n)
    group = mlr.group(route)
    others = [ml for ml in mlr.lanes if ml.group != EGO_GROUP and ml.lane is not None]
    boxes, truth = [], []
    for k in range(n):
        if k % 2 == 0:  # in the ego's group: ahead or behind, in the lane's middle
            ml = mlr[group[(k // 2) % len(group)]]
            along = float(rng.uniform(-60.0, 110.0))
            s_ego = ml.polyline.project(ex, ey).s_m
            x, y, h = _on(ml.polyline, s_ego + ml.heading_sign * along)
            truth.append((ml.index, along))
        else:  # on another road near the ego
            ml = others[int(rng.integers(len(others)))]
            s_near = ml.polyline.project(ex, ey).s_m
            x, y, h = _on(ml.polyline, s_near + float(rng.uniform(-150.0, 150.0)))
            truth.append(None)
        v = float(rng.choice([0.0, rng.uniform(3.0, 12.0)]))
        boxes.append(ObstacleBox(f"o{k}", x, y, h + float(rng.uniform(-0.05, 0.05)), 4.5, 1.8,
                                 v * math.cos(h), v * math.sin(h)))
    return _Placement(mlr, ego, tuple(boxes), tuple(truth))


def _observe(n: int) -> CimWorld:
    p = _placement(n)
    return observe(p.mlr, p.ego, p.boxes, CIM, EGO_SPEED_MPS)


def _observe_one_by_one(n: int) -> list[CimWorld]:
    p = _placement(n)
    return [observe(p.mlr, p.ego, (b,), CIM, EGO_SPEED_MPS) for b in p.boxes]


def _project_point_by_point(n: int) -> list[Any]:
    """Each object's centre projected onto each lane ``observe`` projects it onto (the ego's
    group and the same-direction lanes of the route's next group), one call per point."""
    p = _placement(n)
    nxt = p.mlr[p.mlr.route_lane(p.ego.lane)].next
    lanes = p.mlr.group(p.ego.lane) + (p.mlr.same_direction(nxt) if nxt is not None else ())
    return [p.mlr[j].polyline.project(b.x_m, b.y_m) for b in p.boxes for j in lanes]


def _observe_check(n: int) -> None:
    p = _placement(n)
    world = _observe(n)
    for box, where in zip(p.boxes, p.truth, strict=True):
        if where is None:
            continue
        lane, along = where
        (o,) = [o for o in world.objects if o.id == box.id and o.lane == lane]
        assert abs(0.5 * (o.s_back_m + o.s_front_m) - along) < 0.05, (box.id, o, along)
    # placing them one at a time gives the same answer, object by object
    alone = [o for w in _observe_one_by_one(n) for o in w.objects]
    assert alone == list(world.objects)
    assert len(world.objects) >= n // 2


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
    placement = [
        Case(
            name=f"observe_tracks_{n}",
            fn=lambda n=n: _observe(n),
            baseline="project_point_by_point_20" if n == 20 else None,
            repeats=300,
            quick_repeats=10,
            check=lambda n=n: _observe_check(n),
            description=f"cim.observe: {n} objects on the MLR of 1.1.1 -> 13.1.5 (ego in 3.1)",
        )
        for n in (5, 20, 50)
    ]
    placement.append(Case(
        name="project_point_by_point_20",
        fn=lambda: _project_point_by_point(20),
        repeats=300,
        quick_repeats=10,
        check=lambda: _observe_check(20),
        description="the 60 centre projections of observe_tracks_20, one call per point",
    ))
    return [
        Case(
            name="lidar_frame",
            measure=_frame_measure,
            repeats=100,
            quick_repeats=10,
            check=_frame_check,
            extra=_frame_extra,
            goal_s=5e-3,
            description="ray cast 1,440 beams x 20 obstacles + segment/fit + track + "
                        "placement on the MLR",
        ),
        *placement,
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
