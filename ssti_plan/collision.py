"""Collision checking of trajectories with python-fcl: vehicle footprints swept along a
trajectory against static obstacles and time-indexed predicted moving obstacles, plus a
road-edge check against the drivable region.

How a contact *between* samples is caught (swept boxes): between samples k and k+1 the vehicle
pose is interpolated linearly in (x, y, yaw). Each interval is covered by one oriented box at
the mean heading that contains the footprints at fractions 0, 1/2 and 1 of the interval, padded
by ``r_max * dyaw**2 / 32`` (``r_max``: largest rear-axle-to-corner distance). That pad bounds
how far any corner's path can bulge beyond the piecewise-linear path through the three poses
(the second derivative of a corner's projection on a fixed axis is at most r_max dyaw**2, and
linear interpolation at spacing 1/2 errs by at most h**2/8 times that), so the box contains the
whole swept footprint: no contact between samples is missed. The cover is conservative by about
(L/2) sin(|dyaw|/2) laterally when the heading changes; keep dyaw per sample small (it is for
normal driving at 10 Hz) for tight clearances.

Moving obstacles are predicted on the tick's time grid and swept the same way per interval;
interval k of the ego is compared with interval k of each mover only (the pairs are indexed
directly, pruned by a numpy separating-axis test, and collided by fcl). Two swept boxes
overlapping in the same interval is conservative: the two objects need not be at the overlap at
the same instant (the error is bounded by the per-interval displacements).

The safety margin inflates the obstacles (boxes grow by the margin on every side; polygons are
offset with mitred corners); ``set_obstacles`` builds, once per tick, the fcl objects, the
DynamicAABBTree of the inflated static obstacles and the numpy box terms used for pruning.
``check`` prunes every (interval, obstacle) pair with one vectorised separating-axis test in
numpy (a positive gap between an interval box and the inflated obstacle's bounding box proves
separation), so fcl collides only the overlapping survivors; with ``tree_min_static`` or more
static obstacles the static part goes through the tree instead (boxes covering
``group_intervals`` intervals each, then touching groups interval by interval). The minimum
distance (to the true, un-inflated obstacles) is found by branch and bound: the same numpy
lower bounds for all pairs, then exact fcl distances in increasing order of the bound until the
bound exceeds the best distance (usually one or two fcl calls).

``ShapelyCollisionChecker`` implements the same check with shapely (STRtree + polygons): the
side-by-side baseline and an independent reference in the tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import fcl
import numpy as np
import shapely

from ssti_plan.perception.types import (
    FloatArray,
    IntArray,
    Obstacle,
    ObstacleBox,
    ObstaclePolygon,
    _frozen_array,
    box_corners_xy,
)

_BOX_HEIGHT_M = 1.0e-4
"""Height of the prisms the planar problem is embedded in (every fcl object spans z in
[-h/2, h/2]). fcl's GJK distance between two prisms can return witness points on opposite
faces (the top of one, the bottom of the other): measured, a box and a triangle 4.945 m apart
in the plane came back 5.045 m apart with h = 1 m, sqrt(d^2 + h^2). A thin slab bounds that
error by sqrt(d^2 + h^2) - d <= h^2 / (2 d), below 1e-6 m beyond 5 mm and never above h."""
_TIME_TOL_S = 1e-6
_CONTACT_REFINE_STEPS = 12
_FLIP_B = np.array([1.0, -1.0])  # the f = 1 footprint centre is turned the other way


@dataclass(frozen=True)
class VehicleDims:
    """Vehicle footprint: overall length and width [m], rear overhang = rear axle to rear
    bumper [m]. Trajectories give the rear-axle pose."""

    length_m: float = 4.8
    width_m: float = 1.9
    rear_overhang_m: float = 1.0

    def __post_init__(self) -> None:
        if not (self.length_m > 0.0 and self.width_m > 0.0):
            raise ValueError(
                f"VehicleDims: length_m and width_m must be > 0, got {self.length_m}, "
                f"{self.width_m}"
            )
        if not 0.0 <= self.rear_overhang_m < self.length_m:
            raise ValueError(
                f"VehicleDims.rear_overhang_m must be in [0, length_m), got {self.rear_overhang_m}"
            )

    @property
    def centre_offset_m(self) -> float:
        """Rear axle to footprint centre, forward [m]."""
        return 0.5 * self.length_m - self.rear_overhang_m

    @property
    def max_corner_radius_m(self) -> float:
        """Largest distance from the rear axle to a footprint corner [m]."""
        return math.hypot(
            max(self.length_m - self.rear_overhang_m, self.rear_overhang_m), 0.5 * self.width_m
        )


@dataclass(frozen=True)
class Trajectory:
    """Rear-axle poses over time: t_s [s] (strictly increasing), x_m, y_m [m], yaw_rad [rad],
    each (N,), N >= 1."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray

    def __post_init__(self) -> None:
        n = None
        for name in ("t_s", "x_m", "y_m", "yaw_rad"):
            a = _frozen_array(getattr(self, name))
            if a.ndim != 1 or a.size == 0:
                raise ValueError(f"Trajectory.{name} must be a non-empty 1-D array")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"Trajectory.{name} must be finite")
            if n is not None and a.size != n:
                raise ValueError(f"Trajectory.{name} has {a.size} samples, t_s has {n}")
            n = a.size
            object.__setattr__(self, name, a)
        if np.any(np.diff(self.t_s) <= 0.0):
            raise ValueError("Trajectory.t_s must be strictly increasing")

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.size)


@dataclass(frozen=True)
class PredictedObstacle:
    """A moving obstacle's predicted box on the tick's time grid: id, full extents [m], and the
    box centre x_m, y_m [m] and yaw_rad [rad] at each grid time, each (N,)."""

    id: str
    length_m: float
    width_m: float
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray

    def __post_init__(self) -> None:
        if not (self.length_m > 0.0 and self.width_m > 0.0):
            raise ValueError(f"PredictedObstacle {self.id!r}: extents must be > 0")
        n = None
        for name in ("x_m", "y_m", "yaw_rad"):
            a = _frozen_array(getattr(self, name))
            if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
                raise ValueError(f"PredictedObstacle {self.id!r}: {name} must be finite, 1-D")
            if n is not None and a.size != n:
                raise ValueError(f"PredictedObstacle {self.id!r}: {name} length differs")
            n = a.size
            object.__setattr__(self, name, a)

    @staticmethod
    def constant_velocity(box: ObstacleBox, times_s: FloatArray, t0_s: float = 0.0
                          ) -> PredictedObstacle:
        """Predict ``box`` (observed at ``t0_s``) with its velocity over ``times_s``."""
        dt = np.asarray(times_s, dtype=float) - t0_s
        return PredictedObstacle(
            box.id,
            box.length_m,
            box.width_m,
            box.x_m + box.vx_mps * dt,
            box.y_m + box.vy_mps * dt,
            np.full(dt.shape, box.yaw_rad),
        )


@dataclass(frozen=True)
class Contact:
    """The first contact along a trajectory.

    obstacle_id: what is hit. interval_index: the trajectory interval [k, k+1] whose swept box
    touches the (margin-inflated) obstacle. time_s: earliest time of contact, refined by
    bisection on the interpolated pose (the interval start when the sample itself collides).
    between_samples: neither the footprint at sample k nor at k+1 collides; only the sweep does.
    """

    obstacle_id: str
    interval_index: int
    time_s: float
    between_samples: bool


@dataclass(frozen=True)
class CollisionResult:
    """Result of ``check``.

    collides: some swept footprint comes within the safety margin of an obstacle.
    first_contact: the earliest such contact (None when ``collides`` is False).
    min_distance_m: smallest distance between the un-inflated swept footprint and any
    obstacle [m] (a moving obstacle counts with its swept box over the same interval; 0 when
    they overlap; inf without obstacles). closest_obstacle_id: which.
    n_candidates: (interval or tree group, obstacle) pairs the separating-axis pruning /
    tree broadphase passed to the fcl narrowphase (diagnostics).
    """

    collides: bool
    first_contact: Contact | None
    min_distance_m: float
    closest_obstacle_id: str | None
    n_candidates: int

    @property
    def first_contact_time_s(self) -> float:
        """Time of the first contact [s], inf when there is none."""
        return self.first_contact.time_s if self.first_contact is not None else math.inf

    @property
    def first_contact_index(self) -> int:
        """Interval index of the first contact, -1 when there is none."""
        return self.first_contact.interval_index if self.first_contact is not None else -1


# -- geometry shared by the fcl and the shapely checkers -------------------------------------


def swept_boxes(
    x_m: FloatArray,
    y_m: FloatArray,
    yaw_rad: FloatArray,
    length_m: float,
    width_m: float,
    centre_offset_m: float = 0.0,
    pad_m: float = 0.0,
) -> FloatArray:
    """Oriented boxes (..., K, 5) = (cx, cy, yaw, length, width) covering the footprint swept
    over each interval of the poses (x, y, yaw) (..., N) (K = N - 1; K = 1 for a single pose).

    The footprint is a length x width box whose centre is ``centre_offset_m`` ahead of the
    pose point, grown by ``pad_m`` on every side. See the module docstring for why the cover is
    complete under linear (x, y, yaw) interpolation."""
    boxes, _, _ = _swept(x_m, y_m, yaw_rad, length_m, width_m, centre_offset_m, pad_m)
    return boxes


def _swept(
    x_m: FloatArray,
    y_m: FloatArray,
    yaw_rad: FloatArray,
    length_m: float,
    width_m: float,
    centre_offset_m: float,
    pad_m: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``swept_boxes`` plus the cosine and sine of each box's yaw (..., K).

    Along the mid heading (axis a) and across it (axis b) the cover spans, per axis, the
    footprint extents at f = 0 and f = 1 (centres P0, P1, half extents E, the footprint turned
    by -/+ dyaw/2) and at f = 1/2 (centre M, half extents H, not turned); both axes are
    evaluated together in (2, ..., K) arrays."""
    x = np.asarray(x_m, dtype=float)
    y = np.asarray(y_m, dtype=float)
    yaw = np.asarray(yaw_rad, dtype=float)
    if x.shape[-1] == 1:
        x, y, yaw = (np.repeat(v, 2, axis=-1) for v in (x, y, yaw))
    dyaw = np.remainder((yaw[..., 1:] - yaw[..., :-1]) + math.pi, 2.0 * math.pi) - math.pi
    half = 0.5 * dyaw
    mid = yaw[..., :-1] + half
    c = np.cos(mid)
    s = np.sin(mid)
    hl = 0.5 * length_m + pad_m
    hw = 0.5 * width_m + pad_m
    ch = np.cos(half)
    sn = np.sin(half)
    sh = np.abs(sn)
    dx = x[..., 1:] - x[..., :-1]
    dy = y[..., 1:] - y[..., :-1]
    off = centre_offset_m
    # the rear axle's displacement along (a) and across (b) the mid heading
    shape2 = (2,) + dyaw.shape
    end = np.empty(shape2)
    np.multiply(c, dx, out=end[0])
    end[0] += s * dy
    np.multiply(c, dy, out=end[1])
    end[1] -= s * dx
    p0 = np.empty(shape2)  # footprint centre at f = 0
    np.multiply(ch, off, out=p0[0])
    np.multiply(sn, -off, out=p0[1])
    col = (2,) + (1,) * dyaw.ndim  # per-axis constants broadcast over (..., K)
    p1 = end + p0 * _FLIP_B.reshape(col)  # at f = 1: end + (off ch, off sn)
    ext = np.empty(shape2)  # half extents at f = 0 and 1
    np.multiply(ch, hl, out=ext[0])
    ext[0] += hw * sh
    np.multiply(sh, hl, out=ext[1])
    ext[1] += hw * ch
    mid_c = 0.5 * end
    mid_c[0] += off  # centre at f = 1/2
    hm = np.array([hl, hw]).reshape(col)  # half extents at f = 1/2
    lo = np.minimum(np.minimum(p0, p1) - ext, mid_c - hm)
    hi = np.maximum(np.maximum(p0, p1) + ext, mid_c + hm)
    r_max = math.hypot(abs(off) + hl, hw)
    bulge2 = (r_max / 16.0) * dyaw * dyaw  # twice the bulge pad (module docstring)
    am, bm = 0.5 * (lo + hi)
    size = hi - lo
    out = np.empty(dyaw.shape + (5,))
    out[..., 0] = x[..., :-1] + c * am - s * bm
    out[..., 1] = y[..., :-1] + s * am + c * bm
    out[..., 2] = mid
    out[..., 3] = size[0] + bulge2
    out[..., 4] = size[1] + bulge2
    return out, c, s


def _footprint_at(
    traj: Trajectory, dims: VehicleDims, k: int, f: float
) -> tuple[float, float, float]:
    """Centre (x, y) and yaw of the footprint at fraction f of interval k."""
    n = traj.n
    k1 = min(k + 1, n - 1)
    dyaw = math.remainder(float(traj.yaw_rad[k1] - traj.yaw_rad[k]), 2.0 * math.pi)
    yaw = float(traj.yaw_rad[k]) + f * dyaw
    x = float(traj.x_m[k] + f * (traj.x_m[k1] - traj.x_m[k]))
    y = float(traj.y_m[k] + f * (traj.y_m[k1] - traj.y_m[k]))
    return (x + dims.centre_offset_m * math.cos(yaw), y + dims.centre_offset_m * math.sin(yaw),
            yaw)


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


def _inflate(obstacle: Obstacle, margin_m: float) -> Obstacle:
    """The obstacle grown by ``margin_m`` on every side (mitred corners)."""
    if margin_m <= 0.0:
        return obstacle
    if isinstance(obstacle, ObstacleBox):
        return ObstacleBox(
            obstacle.id, obstacle.x_m, obstacle.y_m, obstacle.yaw_rad,
            obstacle.length_m + 2.0 * margin_m, obstacle.width_m + 2.0 * margin_m,
            obstacle.vx_mps, obstacle.vy_mps,
        )
    grown = shapely.Polygon(obstacle.vertices_xy).buffer(margin_m, join_style="mitre")
    return ObstaclePolygon(obstacle.id, np.asarray(grown.exterior.coords)[:-1],
                           obstacle.vx_mps, obstacle.vy_mps)


# -- the fcl checker ----------------------------------------------------------------------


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


def _group_boxes(fine: FloatArray, fine_terms: FloatArray, starts: IntArray) -> FloatArray:
    """Boxes (G, 5) containing the boxes ``fine`` (K, 5) (``fine_terms``: their
    ``_box_terms``) of each group [starts[g], starts[g+1]), oriented like the group's middle
    box. On an axis u a box spans its centre's
    projection +- (half_length |u . u_box| + half_width |u . n_box|)."""
    n = len(fine)
    ends = np.append(starts[1:], n)
    yaw = fine[(starts + ends - 1) // 2, 2]
    lab = np.repeat(np.arange(len(starts)), ends - starts)
    cg, sg = np.cos(yaw), np.sin(yaw)
    c, s = cg[lab], sg[lab]
    cf, sf = fine_terms[:, 2], fine_terms[:, 3]
    cos_d = np.abs(c * cf + s * sf)
    sin_d = np.abs(s * cf - c * sf)
    hl, hw = 0.5 * fine[:, 3], 0.5 * fine[:, 4]
    a = c * fine[:, 0] + s * fine[:, 1]
    b = c * fine[:, 1] - s * fine[:, 0]
    ea = hl * cos_d + hw * sin_d
    eb = hl * sin_d + hw * cos_d
    a0 = np.minimum.reduceat(a - ea, starts)
    a1 = np.maximum.reduceat(a + ea, starts)
    b0 = np.minimum.reduceat(b - eb, starts)
    b1 = np.maximum.reduceat(b + eb, starts)
    am, bm = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
    return np.column_stack((cg * am - sg * bm, sg * am + cg * bm, yaw, a1 - a0, b1 - b0))


def _box_terms(boxes: FloatArray) -> FloatArray:
    """Per box (..., 6): cx, cy, cos yaw, sin yaw, half length, half width (for ``_sat_gap``)."""
    return np.stack((boxes[..., 0], boxes[..., 1], np.cos(boxes[..., 2]), np.sin(boxes[..., 2]),
                     0.5 * boxes[..., 3], 0.5 * boxes[..., 4]), axis=-1)


def _sat_gap_soa(a: FloatArray, b: FloatArray) -> FloatArray:
    """Separating-axis lower bound [m] of the distance between boxes ``a`` and ``b``, given
    component first as broadcastable (6, ...) arrays of ``_box_terms`` (cx, cy, cos yaw,
    sin yaw, half length, half width): the largest gap between the two projections on the four
    face normals, 0 when they overlap on all four. Exact when the nearest features are a vertex
    and a face; never larger than the true distance; a positive value proves separation.

    On an axis u the projection of a box is its centre's +- (half_length |u . u_box| +
    half_width |u . n_box|), so no corners are needed."""
    ax, ay, ca, sa, hla, hwa = a
    bx, by, cb, sb, hlb, hwb = b
    dx = bx - ax
    dy = by - ay
    cos_ab = np.abs(ca * cb + sa * sb)  # |cos(yaw_a - yaw_b)|
    sin_ab = np.abs(sa * cb - ca * sb)
    g = np.abs(dx * ca + dy * sa)  # a's length axis
    g -= hla + (hlb * cos_ab + hwb * sin_ab)
    g2 = np.abs(dy * ca - dx * sa)  # a's width axis
    g2 -= hwa + (hlb * sin_ab + hwb * cos_ab)
    np.maximum(g, g2, out=g)
    g2 = np.abs(dx * cb + dy * sb)  # b's length axis
    g2 -= hlb + (hla * cos_ab + hwa * sin_ab)
    np.maximum(g, g2, out=g)
    g2 = np.abs(dy * cb - dx * sb)  # b's width axis
    g2 -= hwb + (hla * sin_ab + hwa * cos_ab)
    np.maximum(g, g2, out=g)
    return np.maximum(g, 0.0, out=g)


def _bounding_box(ob: Obstacle) -> FloatArray:
    """(cx, cy, yaw, length, width) of a box containing the obstacle (the box itself, or a
    polygon's axis-aligned bounding box)."""
    if isinstance(ob, ObstacleBox):
        return np.array([ob.x_m, ob.y_m, ob.yaw_rad, ob.length_m, ob.width_m])
    lo = ob.vertices_xy.min(axis=0)
    hi = ob.vertices_xy.max(axis=0)
    return np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0, hi[0] - lo[0],
                     hi[1] - lo[1]])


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


# -- the shapely baseline -------------------------------------------------------------------


def _box_polygons(boxes: FloatArray) -> np.ndarray:
    """shapely polygons of boxes (K, 5)."""
    return shapely.polygons(
        box_corners_xy(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3], boxes[:, 4])
    )


def _obstacle_polygon(ob: Obstacle) -> shapely.Polygon:
    if isinstance(ob, ObstacleBox):
        return shapely.Polygon(ob.corners_xy())
    return shapely.Polygon(ob.vertices_xy)


class ShapelyCollisionChecker:
    """The same check as ``CollisionChecker`` (same swept boxes, same inflation, same space-time
    pairing of moving obstacles) done with shapely polygons and an STRtree: the baseline of the
    benchmark and an independent reference for the verdicts and distances. ``first_contact``
    holds the interval and obstacle only (time = interval start, between_samples False)."""

    def __init__(self, dims: VehicleDims | None = None, safety_margin_m: float = 0.3) -> None:
        if not (math.isfinite(safety_margin_m) and safety_margin_m >= 0.0):
            raise ValueError(f"safety_margin_m must be >= 0, got {safety_margin_m}")
        self.dims = dims or VehicleDims()
        self.safety_margin_m = float(safety_margin_m)
        self.set_obstacles()

    def set_obstacles(
        self,
        static: Sequence[Obstacle] = (),
        moving: Sequence[PredictedObstacle] = (),
        times_s: Sequence[float] | FloatArray = (),
    ) -> None:
        """Replace the obstacles (once per tick)."""
        margin = self.safety_margin_m
        self._ids = [o.id for o in static]
        self._n_static = len(static)
        self._times_s = np.asarray(times_s, dtype=float)
        plain = [_obstacle_polygon(o) for o in static]
        infl = [_obstacle_polygon(_inflate(o, margin)) for o in static]
        self._static_plain = np.array(plain, dtype=object)
        self._static_infl = np.array(infl, dtype=object)
        shapely.prepare(self._static_infl)
        self._tree = shapely.STRtree(self._static_infl)
        self._moving_plain: list[np.ndarray] = []
        self._moving_infl: list[np.ndarray] = []
        for mv in moving:
            self._ids.append(mv.id)
            for pad, out in ((0.0, self._moving_plain), (margin, self._moving_infl)):
                b = swept_boxes(mv.x_m, mv.y_m, mv.yaw_rad, mv.length_m, mv.width_m, 0.0, pad)
                out.append(_box_polygons(b))

    def check(self, traj: Trajectory) -> CollisionResult:
        """Check one trajectory (see ``CollisionChecker.check``)."""
        d = self.dims
        boxes = swept_boxes(traj.x_m, traj.y_m, traj.yaw_rad, d.length_m, d.width_m,
                            d.centre_offset_m)
        ego = _box_polygons(boxes)
        contacts: list[tuple[int, int]] = []
        min_d = math.inf
        closest: int | None = None
        if self._n_static:
            e_idx, o_idx = self._tree.query(ego, predicate="intersects")
            contacts += list(zip(e_idx.tolist(), o_idx.tolist(), strict=True))
            dist = shapely.distance(ego[:, None], self._static_plain[None, :])
            k = int(np.argmin(dist))
            min_d = float(dist.flat[k])
            closest = k % self._n_static
        n_int = len(ego)
        for j, (plain, infl) in enumerate(zip(self._moving_plain, self._moving_infl, strict=True)):
            m = min(n_int, len(plain))
            hits = np.flatnonzero(shapely.intersects(ego[:m], infl[:m]))
            contacts += [(int(k), self._n_static + j) for k in hits]
            dist = shapely.distance(ego[:m], plain[:m])
            k = int(np.argmin(dist))
            if float(dist[k]) < min_d:
                min_d = float(dist[k])
                closest = self._n_static + j
        first = None
        if contacts:
            k, ob = min(contacts)
            first = Contact(self._ids[ob], k, float(traj.t_s[k]), between_samples=False)
        return CollisionResult(
            collides=bool(contacts),
            first_contact=first,
            min_distance_m=min_d,
            closest_obstacle_id=self._ids[closest] if closest is not None else None,
            n_candidates=len(contacts),
        )


# -- road edge -------------------------------------------------------------------------------


@dataclass(frozen=True)
class RoadEdgeResult:
    """Result of ``RoadEdgeChecker.check``.

    inside: every swept footprint lies inside the drivable region. first_exit_index: the
    first interval whose swept footprint leaves it (-1 when ``inside``). first_exit_time_s: its
    start time [s] (inf when ``inside``). outside_area_m2: area of that swept footprint outside
    the region [m^2] (0 when ``inside``).
    """

    inside: bool
    first_exit_index: int
    first_exit_time_s: float
    outside_area_m2: float


class RoadEdgeChecker:
    """Footprint-inside-drivable-region check (shapely prepared geometry, built once per map or
    per tick). The swept boxes are those of ``CollisionChecker`` (so between-sample excursions
    are caught too); ``margin_m`` shrinks the region (keep this far from the edge)."""

    def __init__(
        self, drivable: shapely.Polygon | shapely.MultiPolygon, dims: VehicleDims | None = None,
        margin_m: float = 0.0,
    ) -> None:
        if drivable.is_empty or not drivable.is_valid:
            raise ValueError("RoadEdgeChecker: the drivable region must be a valid, non-empty "
                             "polygon")
        if margin_m < 0.0:
            raise ValueError(f"RoadEdgeChecker.margin_m must be >= 0, got {margin_m}")
        self.dims = dims or VehicleDims()
        region = drivable.buffer(-margin_m, join_style="mitre") if margin_m > 0 else drivable
        self._region = region
        shapely.prepare(self._region)

    def check(self, traj: Trajectory) -> RoadEdgeResult:
        """Check one trajectory."""
        d = self.dims
        boxes = swept_boxes(traj.x_m, traj.y_m, traj.yaw_rad, d.length_m, d.width_m,
                            d.centre_offset_m)
        polys = _box_polygons(boxes)
        ok = shapely.contains(self._region, polys)
        if bool(ok.all()):
            return RoadEdgeResult(True, -1, math.inf, 0.0)
        k = int(np.flatnonzero(~ok)[0])
        outside = float(shapely.difference(polys[k], self._region).area)
        return RoadEdgeResult(False, k, float(traj.t_s[k]), outside)
