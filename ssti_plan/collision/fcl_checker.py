"""The trajectory collision checker with python-fcl: swept footprints against static obstacles
and time-indexed predicted moving obstacles.

Interval k of the ego is compared with interval k of each mover only (the pairs are indexed
directly, pruned by the numpy separating-axis test of ``collision.sat``, and collided by fcl).
Two swept boxes overlapping in the same interval is conservative: the two objects need not be
at the overlap at the same instant (the error is bounded by the per-interval displacements).

``set_obstacles`` builds, once per tick, the fcl objects, the DynamicAABBTree of the inflated
static obstacles and the numpy box terms used for pruning. ``check`` prunes every (interval,
obstacle) pair in numpy, so fcl collides only the overlapping survivors; with
``tree_min_static`` or more static obstacles the static part goes through the tree instead
(boxes covering ``group_intervals`` intervals each, then touching groups interval by
interval). The minimum distance (to the true, un-inflated obstacles) is found by branch and
bound: the same numpy lower bounds for all pairs, then exact fcl distances in increasing order
of the bound until the bound exceeds the best distance (usually one or two fcl calls).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import fcl
import numpy as np
import shapely

from ssti_plan.collision.model import (
    CollisionResult,
    Contact,
    PredictedObstacle,
    Trajectory,
    VehicleDims,
)
from ssti_plan.collision.sat import _bounding_box, _box_terms, _group_boxes, _sat_gap_soa
from ssti_plan.collision.sweep import _footprint_at, _inflate, _swept, swept_boxes
from ssti_plan.perception.types import FloatArray, Obstacle, ObstacleBox, ObstaclePolygon

_BOX_HEIGHT_M = 1.0e-4
"""Height of the prisms the planar problem is embedded in (every fcl object spans z in
[-h/2, h/2]). fcl's GJK distance between two prisms can return witness points on opposite
faces (the top of one, the bottom of the other): measured, a box and a triangle 4.945 m apart
in the plane came back 5.045 m apart with h = 1 m, sqrt(d^2 + h^2). A thin slab bounds that
error by sqrt(d^2 + h^2) - d <= h^2 / (2 d), below 1e-6 m beyond 5 mm and never above h."""
_TIME_TOL_S = 1e-6
_CONTACT_REFINE_STEPS = 12


def _prism_convex(poly_xy: FloatArray, z_m: float) -> fcl.Convex:
    """An fcl prism of height ``_BOX_HEIGHT_M`` over the convex polygon ``poly_xy`` (M, 2), CCW,
    centred at z."""
    m = len(poly_xy)
    lo = np.column_stack((poly_xy, np.full(m, z_m - 0.5 * _BOX_HEIGHT_M)))
    hi = np.column_stack((poly_xy, np.full(m, z_m + 0.5 * _BOX_HEIGHT_M)))
    verts = np.vstack((lo, hi))
    faces: list[int] = [m, *range(m - 1, -1, -1), m, *range(m, 2 * m)]
    for i in range(m):
        j = (i + 1) % m
        faces += [4, i, j, m + j, m + i]
    return fcl.Convex(verts, m + 2, np.array(faces, dtype=np.int64))


def _polygon_pieces(poly: shapely.Polygon) -> list[FloatArray]:
    """Convex pieces (CCW vertex arrays) whose union is ``poly``: the polygon itself when it
    is convex, otherwise its constrained Delaunay triangles."""
    poly = shapely.geometry.polygon.orient(poly)
    if poly.convex_hull.area - poly.area <= 1e-9 * max(poly.area, 1.0):
        return [np.asarray(poly.exterior.coords)[:-1]]
    tris = shapely.constrained_delaunay_triangles(poly)
    out = []
    for tri in tris.geoms:
        t = shapely.geometry.polygon.orient(tri)
        out.append(np.asarray(t.exterior.coords)[:-1])
    return out

def _manager(objs: list[fcl.CollisionObject]) -> fcl.DynamicAABBTreeCollisionManager:
    m = fcl.DynamicAABBTreeCollisionManager()
    if objs:
        m.registerObjects(objs)
    m.setup()
    return m


def _one_box(
    box: FloatArray, z_m: float, height_m: float
) -> tuple[fcl.CollisionObject, fcl.Box]:
    """An fcl box object for (cx, cy, yaw, length, width) at height z_m, and its geometry
    (the handle fcl results refer to)."""
    g = fcl.Box(float(box[3]), float(box[4]), height_m)
    o = fcl.CollisionObject(g)
    o.setTranslation(np.array([box[0], box[1], z_m]))
    h = 0.5 * float(box[2])
    o.setQuatRotation(np.array([math.cos(h), 0.0, 0.0, math.sin(h)]))
    return o, g



def _pairs(
    cd: fcl.CollisionData, group_of: dict[int, int], owner_of: dict[int, int]
) -> set[tuple[int, int]]:
    """(group, obstacle owner) of every contact of a group-vs-obstacles collide."""
    out = set()
    for c in cd.result.contacts:
        if id(c.o1) in group_of:
            out.add((group_of[id(c.o1)], owner_of[id(c.o2)]))
        else:
            out.add((group_of[id(c.o2)], owner_of[id(c.o1)]))
    return out


class CollisionChecker:
    """Trajectory collision checker (python-fcl).

    Per tick: ``set_obstacles(static, moving, times_s)`` builds the broadphase trees (inflated
    and plain) once; then ``check(trajectory)`` any number of times. Moving obstacles are
    ``PredictedObstacle`` sampled on ``times_s``; trajectories checked against them must be
    sampled on (a prefix of) the same grid. tree_min_static: from this many static obstacles on
    the static pairs go through the DynamicAABBTree broadphase instead of the numpy
    separating-axis pruning (which evaluates every pair, cheap for tens of obstacles);
    group_intervals: intervals per first-level box of that tree check (see ``check``).
    """

    def __init__(
        self,
        dims: VehicleDims | None = None,
        safety_margin_m: float = 0.3,
        group_intervals: int = 6,
        tree_min_static: int = 64,
    ) -> None:
        if not (math.isfinite(safety_margin_m) and safety_margin_m >= 0.0):
            raise ValueError(f"CollisionChecker.safety_margin_m must be >= 0, got {safety_margin_m}")
        if group_intervals < 1:
            raise ValueError(f"CollisionChecker.group_intervals must be >= 1, got {group_intervals}")
        self.dims = dims or VehicleDims()
        self.safety_margin_m = float(safety_margin_m)
        self.group_intervals = int(group_intervals)
        if tree_min_static < 0:
            raise ValueError(f"CollisionChecker.tree_min_static must be >= 0, got {tree_min_static}")
        self.tree_min_static = int(tree_min_static)
        self._prune_gap_m: FloatArray = np.zeros((0, 1))
        self._soa_cache: dict[int, FloatArray] = {}
        self._static_ids: list[str] = []
        self._moving_ids: list[str] = []
        self._geom_owner: dict[int, int] = {}  # id(fcl geometry) -> obstacle index
        self._static_tree = _manager([])
        self._static_infl_objs: dict[int, list[fcl.CollisionObject]] = {}
        self._static_plain_objs: dict[int, list[fcl.CollisionObject]] = {}
        self._static_boxes: FloatArray = np.zeros((0, 5))
        self._static_terms: FloatArray = np.zeros((0, 6))
        self._moving_terms: FloatArray = np.zeros((0, 0, 6))
        self._moving_terms_infl: FloatArray = np.zeros((0, 0, 6))
        self._moving_boxes: FloatArray = np.zeros((0, 0, 5))
        self._moving_boxes_infl: FloatArray = np.zeros((0, 0, 5))
        self._mover_objs: dict[tuple[int, int, bool], fcl.CollisionObject] = {}
        self._keep: list[object] = []  # fcl objects must outlive their managers
        self._times_s: FloatArray = np.zeros(0)
        self._static: tuple[Obstacle, ...] = ()
        self._moving: tuple[PredictedObstacle, ...] = ()
        self._req = fcl.CollisionRequest(num_max_contacts=1_000_000, enable_contact=True)

    @property
    def n_static(self) -> int:
        """Number of static obstacles set."""
        return len(self._static)

    @property
    def n_moving(self) -> int:
        """Number of moving obstacles set."""
        return len(self._moving)

    def set_obstacles(
        self,
        static: Sequence[Obstacle] = (),
        moving: Sequence[PredictedObstacle] = (),
        times_s: Sequence[float] | FloatArray = (),
    ) -> None:
        """Replace the obstacles (once per tick). Static obstacles' velocities are ignored."""
        times = np.asarray(times_s, dtype=float)
        if moving:
            if times.ndim != 1 or times.size == 0:
                raise ValueError("set_obstacles: moving obstacles need the time grid times_s")
            if np.any(np.diff(times) <= 0.0):
                raise ValueError("set_obstacles: times_s must be strictly increasing")
            for mv in moving:
                if mv.x_m.size != times.size:
                    raise ValueError(
                        f"set_obstacles: moving obstacle {mv.id!r} has {mv.x_m.size} poses, "
                        f"times_s has {times.size}"
                    )
        for ob in static:
            if isinstance(ob, ObstaclePolygon) and not shapely.Polygon(ob.vertices_xy).is_valid:
                raise ValueError(f"set_obstacles: polygon obstacle {ob.id!r} is not a simple "
                                 "polygon (self-intersecting or degenerate)")
        ids = [o.id for o in static] + [m.id for m in moving]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"set_obstacles: duplicate obstacle ids {dup}")
        self._static = tuple(static)
        self._moving = tuple(moving)
        self._times_s = times
        self._static_ids = [o.id for o in static]
        self._moving_ids = [m.id for m in moving]
        self._geom_owner = {}
        self._keep = []
        margin = self.safety_margin_m
        infl: list[fcl.CollisionObject] = []
        self._static_infl_objs = {}
        self._static_plain_objs = {}
        static_boxes = []
        static_boxes_infl = []
        for k, ob in enumerate(static):
            grown = _inflate(ob, margin)
            self._static_infl_objs[k] = self._static_objects(grown, k)
            self._static_plain_objs[k] = self._static_objects(ob, None)
            infl.extend(self._static_infl_objs[k])
            static_boxes.append(_bounding_box(ob))
            static_boxes_infl.append(_bounding_box(grown))
        self._static_boxes = np.array(static_boxes).reshape(-1, 5)
        self._static_terms = _box_terms(self._static_boxes)
        # how far the inflated obstacle's bounding box reaches beyond the true one on any side
        # (the margin for boxes; more at a polygon's sharp mitred corners)
        sb_true = np.array(static_boxes).reshape(-1, 5)
        sb_infl = np.array(static_boxes_infl).reshape(-1, 5)
        reach = np.zeros(len(static))
        for j, ob in enumerate(static):
            if isinstance(ob, ObstacleBox):
                reach[j] = margin
            else:  # both boxes axis-aligned
                lo_t = sb_true[j, :2] - 0.5 * sb_true[j, 3:]
                hi_t = sb_true[j, :2] + 0.5 * sb_true[j, 3:]
                lo_i = sb_infl[j, :2] - 0.5 * sb_infl[j, 3:]
                hi_i = sb_infl[j, :2] + 0.5 * sb_infl[j, 3:]
                reach[j] = max(float(np.max(lo_t - lo_i)), float(np.max(hi_i - hi_t)), 0.0)
        self._soa_cache = {}
        self._static_tree = _manager(infl)
        self._keep = infl
        n_iv = max(times.size - 1, 1) if moving else 0
        self._moving_boxes = np.zeros((0, n_iv, 5))
        self._moving_boxes_infl = np.zeros((0, n_iv, 5))
        if moving:  # movers of equal extents are swept in one call
            px = np.array([mv.x_m for mv in moving])
            py = np.array([mv.y_m for mv in moving])
            pyaw = np.array([mv.yaw_rad for mv in moving])
            plain_b = np.empty((len(moving), n_iv, 5))
            infl_b = np.empty((len(moving), n_iv, 5))
            for dims_key in {(mv.length_m, mv.width_m) for mv in moving}:
                rows = [j for j, mv in enumerate(moving) if (mv.length_m, mv.width_m) == dims_key]
                plain_b[rows] = swept_boxes(px[rows], py[rows], pyaw[rows], *dims_key)
                infl_b[rows] = swept_boxes(px[rows], py[rows], pyaw[rows], *dims_key, 0.0, margin)
            self._moving_boxes = plain_b
            self._moving_boxes_infl = infl_b
        self._moving_terms = _box_terms(self._moving_boxes)
        self._moving_terms_infl = _box_terms(self._moving_boxes_infl)
        # a box grown by r on every side projects at most r (|cos| + |sin|) <= sqrt(2) r wider
        # on any axis: a separating-axis gap to the true box above sqrt(2) r proves separation
        # from the grown one (movers' inflated swept boxes are the true ones grown by margin)
        self._prune_gap_m = math.sqrt(2.0) * np.concatenate(
            (reach, np.full(len(moving), margin))
        )[:, None]
        self._mover_objs = {}

    def _static_objects(self, ob: Obstacle, owner: int | None) -> list[fcl.CollisionObject]:
        """fcl objects of a static obstacle; registered as ``owner``'s unless owner is None."""
        if isinstance(ob, ObstacleBox):
            box = np.array([[ob.x_m, ob.y_m, ob.yaw_rad, ob.length_m, ob.width_m]])
            return self._box_objects(box, owner)
        out = []
        for piece in _polygon_pieces(shapely.Polygon(ob.vertices_xy)):
            g = _prism_convex(piece, 0.0)
            if owner is not None:
                self._geom_owner[id(g)] = owner
            out.append(fcl.CollisionObject(g))
        return out

    def _box_objects(self, boxes: FloatArray, owner: int | None) -> list[fcl.CollisionObject]:
        """fcl objects for boxes (K, 5); registered as ``owner``'s unless owner is None."""
        out = []
        for k in range(len(boxes)):
            o, g = _one_box(boxes[k], 0.0, _BOX_HEIGHT_M)
            if owner is not None:
                self._geom_owner[id(g)] = owner
            out.append(o)
        return out

    def _check_times(self, traj: Trajectory) -> None:
        if not self._moving:
            return
        n = traj.n
        if n > self._times_s.size or np.abs(traj.t_s - self._times_s[:n]).max() > _TIME_TOL_S:
            raise ValueError(
                "check: with moving obstacles the trajectory must be sampled on (a prefix of) "
                f"the obstacle time grid ({self._times_s.size} times from "
                f"{self._times_s[0]:.3f} s)"
            )

    def check(self, traj: Trajectory) -> CollisionResult:
        """Check one trajectory against the obstacles set for this tick.

        Contacts: the interval boxes of the trajectory against every inflated obstacle (static
        bounding boxes; movers' swept boxes of the same interval only) in one numpy
        separating-axis evaluation; fcl collides only the pairs it cannot separate. With
        ``tree_min_static`` or more static obstacles, the static pairs instead go through the
        inflated-obstacle DynamicAABBTree (built in ``set_obstacles``) with boxes of
        ``group_intervals`` intervals, then interval by interval for touching groups.
        Distance: the separating-axis lower bounds of all (interval, true obstacle) pairs,
        then exact fcl distances in increasing order of the bound until the bound exceeds the
        best distance found (branch and bound: usually one or two fcl calls)."""
        self._check_times(traj)
        d = self.dims
        fine, fine_c, fine_s = _swept(traj.x_m, traj.y_m, traj.yaw_rad, d.length_m,
                                      d.width_m, d.centre_offset_m, 0.0)
        n_int = len(fine)
        n_st, n_mv = len(self._static), len(self._moving)
        if not (n_st or n_mv):
            return CollisionResult(False, None, math.inf, None, 0)
        fine_objs: dict[int, fcl.CollisionObject] = {}

        def fine_obj(k: int) -> fcl.CollisionObject:
            if k not in fine_objs:
                fine_objs[k] = _one_box(fine[k], 0.0, _BOX_HEIGHT_M)[0]
            return fine_objs[k]

        contacts: set[tuple[int, int]] = set()
        n_cand = 0
        req = fcl.CollisionRequest()
        use_tree = n_st > 0 and n_st >= self.tree_min_static
        if use_tree:
            n_cand += self._tree_contacts(fine, n_int, fine_obj, contacts, req)
        # one separating-axis evaluation for all (obstacle, interval) pairs; rows: static
        # (true bounding boxes), movers (true swept boxes of the same interval)
        fine_soa = np.empty((6, n_int))
        fine_soa[0:2] = fine[:, 0:2].T
        fine_soa[2] = fine_c
        fine_soa[3] = fine_s
        np.multiply(fine[:, 3:5].T, 0.5, out=fine_soa[4:6])
        obs_soa = self._obstacle_soa(n_int)
        # the interval terms repeated for every row first: the ~30 array operations of the test
        # then run on equal-shape contiguous arrays, measured 0.78x the broadcasting version
        fine_rows = np.broadcast_to(fine_soa[:, None, :], obs_soa.shape).copy()
        gap = _sat_gap_soa(fine_rows, obs_soa)  # (rows, K)
        # narrowphase only where the inflated obstacle may overlap (see _prune_gap_m: beyond it
        # a separating axis proves there is no contact); fcl decides the survivors exactly
        for r, k in zip(*np.nonzero(gap <= self._prune_gap_m), strict=True):
            owner, k = int(r), int(k)
            if owner < n_st:
                if use_tree:
                    continue  # already decided by the tree path
                objs = self._static_infl_objs[owner]
            else:
                objs = [self._mover_obj(owner - n_st, k, inflated=True)]
            n_cand += 1
            for ob in objs:
                if fcl.collide(fine_obj(k), ob, req, fcl.CollisionResult()) > 0:
                    contacts.add((k, owner))
                    break
        # branch and bound on the lower bounds of the true obstacles
        lbs = gap.ravel().copy()
        best = math.inf
        closest: int | None = None
        dist_req = fcl.DistanceRequest()
        while lbs.size:
            idx = int(np.argmin(lbs))
            if not lbs[idx] < best:
                break
            lbs[idx] = math.inf
            owner, k = divmod(idx, n_int)
            if owner < n_st:
                objs = self._static_plain_objs[owner]
            else:
                objs = [self._mover_obj(owner - n_st, k, inflated=False)]
            for ob in objs:
                dist = max(float(fcl.distance(fine_obj(k), ob, dist_req,
                                              fcl.DistanceResult())), 0.0)
                if dist < best:
                    best, closest = dist, owner
        first = self._refine(traj, *min(contacts)) if contacts else None
        return CollisionResult(
            collides=bool(contacts),
            first_contact=first,
            min_distance_m=best,
            closest_obstacle_id=self._id_of(closest) if closest is not None else None,
            n_candidates=n_cand,
        )

    def _tree_contacts(
        self,
        fine: FloatArray,
        n_int: int,
        fine_obj: Callable[[int], fcl.CollisionObject],
        contacts: set[tuple[int, int]],
        req: fcl.CollisionRequest,
    ) -> int:
        """Static contacts through the DynamicAABBTree (many static obstacles): boxes of
        ``group_intervals`` intervals each are collided with the inflated-obstacle tree, and
        only the intervals of touching groups one by one. Adds (interval, owner) pairs to
        ``contacts``; returns the number of (group, obstacle) candidates."""
        g_starts = np.arange(0, n_int, self.group_intervals)
        g_ends = np.minimum(g_starts + self.group_intervals, n_int)
        groups = _group_boxes(fine, _box_terms(fine), g_starts)
        gobjs = []
        gof: dict[int, int] = {}  # id(group geometry) -> group
        for g in range(len(groups)):
            o, geom = _one_box(groups[g], 0.0, _BOX_HEIGHT_M)
            gobjs.append(o)
            gof[id(geom)] = g
        gmgr = _manager(gobjs)
        cd = fcl.CollisionData(request=self._req)
        self._static_tree.collide(gmgr, cd, fcl.defaultCollisionCallback)
        n_cand = 0
        for g, owner in sorted(_pairs(cd, gof, self._geom_owner)):
            n_cand += 1
            for k in range(int(g_starts[g]), int(g_ends[g])):
                if (k, owner) in contacts:
                    continue
                for ob in self._static_infl_objs[owner]:
                    if fcl.collide(fine_obj(k), ob, req, fcl.CollisionResult()) > 0:
                        contacts.add((k, owner))
                        break
        return n_cand

    def _obstacle_soa(self, n_int: int) -> FloatArray:
        """Box terms (6, rows, n_int), component first, of every pruning row for trajectories
        of ``n_int`` intervals: static (true bounding boxes), then movers (true swept boxes).
        Built once per length after ``set_obstacles``."""
        cached = self._soa_cache.get(n_int)
        if cached is not None:
            return cached
        n_st = len(self._static)
        rows = [np.broadcast_to(self._static_terms[:, None, :], (n_st, n_int, 6))]
        if self._moving:
            rows.append(self._moving_terms[:, :n_int, :])
        cached = np.ascontiguousarray(np.moveaxis(np.concatenate(rows), -1, 0))
        self._soa_cache[n_int] = cached
        return cached

    def _mover_obj(self, j: int, k: int, inflated: bool) -> fcl.CollisionObject:
        """The fcl object of mover j's swept box over interval k (created on first use)."""
        key = (j, k, inflated)
        if key not in self._mover_objs:
            boxes = self._moving_boxes_infl if inflated else self._moving_boxes
            self._mover_objs[key] = _one_box(boxes[j, k], 0.0, _BOX_HEIGHT_M)[0]
        return self._mover_objs[key]

    def _id_of(self, owner: int) -> str:
        nst = len(self._static_ids)
        return self._static_ids[owner] if owner < nst else self._moving_ids[owner - nst]

    def _obstacle_objects_at(self, owner: int, k: int, f: float) -> list[fcl.CollisionObject]:
        """The inflated obstacle ``owner`` at fraction f of interval k, as flat fcl objects."""
        nst = len(self._static)
        margin = self.safety_margin_m
        if owner < nst:
            return self._static_infl_objs[owner]
        mv = self._moving[owner - nst]
        k1 = min(k + 1, mv.x_m.size - 1)
        dyaw = math.remainder(float(mv.yaw_rad[k1] - mv.yaw_rad[k]), 2.0 * math.pi)
        box = np.array([[
            float(mv.x_m[k] + f * (mv.x_m[k1] - mv.x_m[k])),
            float(mv.y_m[k] + f * (mv.y_m[k1] - mv.y_m[k])),
            float(mv.yaw_rad[k]) + f * dyaw,
            mv.length_m + 2.0 * margin,
            mv.width_m + 2.0 * margin,
        ]])
        return self._box_objects(box, owner)

    def _collides_at(self, traj: Trajectory, k: int, f: float, owner: int) -> bool:
        """Does the footprint at fraction f of interval k touch the inflated obstacle?"""
        d = self.dims
        cx, cy, yaw = _footprint_at(traj, d, k, f)
        ego = _one_box(np.array([cx, cy, yaw, d.length_m, d.width_m]), 0.0, _BOX_HEIGHT_M)[0]
        req = fcl.CollisionRequest()
        for ob in self._obstacle_objects_at(owner, k, f):
            if fcl.collide(ego, ob, req, fcl.CollisionResult()) > 0:
                return True
        return False

    def _refine(self, traj: Trajectory, k: int, owner: int) -> Contact:
        """Earliest contact time in interval k with obstacle ``owner`` (see ``Contact``)."""
        t0 = float(traj.t_s[k])
        dt = float(traj.t_s[k + 1] - traj.t_s[k]) if k + 1 < traj.n else 0.0
        oid = self._id_of(owner)
        if self._collides_at(traj, k, 0.0, owner):
            return Contact(oid, k, t0, between_samples=False)
        at_end = dt > 0.0 and self._collides_at(traj, k, 1.0, owner)
        fs = np.linspace(0.0, 1.0, 17)[1:]
        hit_f = next((float(f) for f in fs if self._collides_at(traj, k, float(f), owner)), None)
        if hit_f is None or dt == 0.0:
            # only the conservative sweep touches: report the interval start
            return Contact(oid, k, t0, between_samples=not at_end)
        lo, hi = hit_f - 1.0 / 16.0, hit_f
        for _ in range(_CONTACT_REFINE_STEPS):
            mid = 0.5 * (lo + hi)
            if self._collides_at(traj, k, mid, owner):
                hi = mid
            else:
                lo = mid
        return Contact(oid, k, t0 + hi * dt, between_samples=not at_end)
