"""Run metrics that can fail, computed after a run from what it recorded (issue 16.1).

Inputs: the trace (rows t, x, y, yaw, v, steer, accel, gear, behaviour index, lateral error;
rear axle, local frame), the obstacle log (rows t, id, x, y, yaw, length, width per
deliberative tick), the map's lane geometry, the vehicle and the config. Nothing here feeds
back into the run, and nothing here is judged yet (expectations and benchmarks still read
``RunResult.road_violations`` etc.): the metrics are reported in run.json's ``"metrics"`` block
(docs/scenarios.md gives every formula and unit), and per sample in
``RunMetrics.samples`` (trace.csv's metric columns, SAMPLE_COLUMNS).

Unlike the in-loop checks, these have no margins: the road is each lane's centreline buffered
by exactly half its width, intersections are the hull of the exit, the entry and the corner
where their lanes meet buffered by half a lane, zones are their perimeters; curvature comes from
the driven path's geometry, not from the (clamped) steering angle; clearance is held against
``collision.safety_margin_m``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import shapely

from rndf import LaneId, RoadNetwork
from ssti_plan.collision import VehicleDims, swept_boxes
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.perception.types import box_corners_xy
from ssti_plan.sim.road import between_lanes

FloatArray = np.ndarray

MIN_SPEED_MPS = 0.3
"""Curvature (and lateral acceleration) is estimated only at samples at least this fast."""
CURVATURE_HALF_CHORD_M = 0.75
"""The three-point (Menger) curvature at a sample uses the trace points this far behind and
ahead along the driven path (a 1.5 m fit: robust to position noise, exact on a circle)."""
CURVATURE_TOL = 0.01
"""A driven curvature counts as beyond 1/R_min above (1 + this) / R_min (numerical slack of the
three-point fit, not a margin: the fit is exact on a circle)."""
STEER_SATURATION_FRAC = 0.01
"""The steering is saturated within this fraction of max_steer."""
MOVING_MPS = 0.05
"""A gear change above this speed [m/s] is a change while moving."""
CHUNK_PAD_M = 0.1
"""The swept box over a chunk of trace samples is grown by this [m] (the samples between the
three poses it is built from deviate from linear interpolation by far less)."""
AREA_EPS_M2 = 1.0e-4
"""Footprint area outside the road below this [m^2] is polygon round-off, not an excursion."""
LIMIT_TOL = 1.0e-6
"""Round-off allowed on acceleration and speed limits."""
CUT_IN_WINDOW_S = 5.0
"""A mover behind the ego in its lane counts for cut-in severity this long after the ego
entered that lane (a lane change, or a merge out of an intersection)."""
PIECE_SAMPLES = 6
"""Lane strips are queried in pieces of this many centreline samples (3 m at 0.5 m)."""
LANE_EVERY = 5
"""The centre's lane is evaluated at every this-many-th trace sample (10 Hz at 50 Hz)."""
AUTHORISED_BEHAVIOURS = frozenset({
    "pass", "abort_pass", "go_around", "change_lane", "avoid", "back_up", "reverse",
    "u_turn", "k_turn", "turnaround"})
"""Behaviours (trace column ``behavior``) during which the opposing lane may be used: an
opposing-lane episode touching one of them is authorised (the CIM's obstacle lane change shows
as ``change_lane``, and driving past the obstacle afterwards as plain ``drive``, so the whole
episode is judged, not each sample)."""
SAMPLE_COLUMNS = ("curvature", "long_accel", "long_jerk", "lat_accel", "lat_jerk",
                  "offroad_area", "opposing_lane", "opposing_unauthorised", "no_lane",
                  "clearance", "below_margin")
"""The per-sample metric arrays of :attr:`RunMetrics.samples`, in trace.csv's order
(docs/scenarios.md): floats NaN where undefined, the flags bool."""
FLAG_COLUMNS = frozenset({"opposing_lane", "opposing_unauthorised", "no_lane", "below_margin"})
_COL = {k: i for i, k in enumerate(
    ("t", "x", "y", "yaw", "v", "steer", "accel", "gear", "behavior", "lat_err"))}


# -- results ---------------------------------------------------------------------------------


def _round(v: float, nd: int = 4) -> float | None:
    return None if not math.isfinite(v) else round(float(v), nd)


@dataclass(frozen=True)
class _Group:
    def to_json(self) -> dict[str, Any]:
        return {k: (_round(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class CurvatureMetrics(_Group):
    """Driven-path curvature against 1/R_min and steering saturation."""

    max_curvature_1pm: float  # max |kappa| of the rear-axle path [1/m]
    max_ratio: float  # max |kappa| * R_min
    time_over_s: float  # time with |kappa| * R_min > 1 + CURVATURE_TOL
    steer_saturated_s: float  # time with |steer| >= (1 - STEER_SATURATION_FRAC) max_steer


@dataclass(frozen=True)
class RoadMetrics(_Group):
    """The footprint against the strict road, and the centre's lane."""

    max_outside_area_m2: float
    time_outside_s: float
    outside_episodes: int
    opposing_lane_s: float  # centre in an opposing lane (all of it)
    opposing_unauthorised_s: float  # of which outside an authorised pass / turnaround
    no_lane_s: float  # centre outside every lane, intersection and zone


@dataclass(frozen=True)
class ClearanceMetrics(_Group):
    """Obstacles against the configured safety margin."""

    safety_margin_m: float
    min_clearance_m: float  # inf without obstacles
    time_below_margin_s: float
    margin_violations: int  # episodes below the margin
    min_ttc_s: float  # constant-velocity time to collision, obstacles ahead (inf: none)
    max_cut_in_decel_mps2: float  # deceleration imposed on a mover behind after entering a lane


@dataclass(frozen=True)
class TrackingMetrics(_Group):
    max_lateral_error_m: float
    rms_lateral_error_m: float


@dataclass(frozen=True)
class ComfortMetrics(_Group):
    """Longitudinal (dv/dt) and lateral (v^2 kappa) acceleration and their jerks: max |.| over
    the run, RMS over the moving samples."""

    max_long_accel_mps2: float
    rms_long_accel_mps2: float
    max_long_jerk_mps3: float
    rms_long_jerk_mps3: float
    max_lat_accel_mps2: float
    rms_lat_accel_mps2: float
    max_lat_jerk_mps3: float
    rms_lat_jerk_mps3: float


@dataclass(frozen=True)
class PhysicsMetrics(_Group):
    """The plant's own limits."""

    gear_changes_moving: int  # gear changes with |v| > MOVING_MPS on either side
    accel_over_limit_samples: int  # recorded accel outside [-max_brake, max_accel]
    speed_change_over_limit_samples: int  # d|v|/dt outside the same limits
    max_speed_mps: float
    max_reverse_speed_mps: float
    speed_over_limit_samples: int  # beyond vehicle.max_speed_mps / max_reverse_speed_mps


@dataclass(frozen=True)
class RunMetrics:
    """Every metric of a run (run.json ``"metrics"``)."""

    curvature: CurvatureMetrics
    road: RoadMetrics
    clearance: ClearanceMetrics
    tracking: TrackingMetrics
    comfort: ComfortMetrics
    physics: PhysicsMetrics
    samples: dict[str, FloatArray] = field(default_factory=dict, repr=False, compare=False)
    """Per trace sample (trace.csv's metric columns, SAMPLE_COLUMNS; empty when not computed
    by :func:`compute_metrics`); not in run.json."""

    def to_json(self) -> dict[str, Any]:
        return {k: getattr(self, k).to_json() for k in
                ("curvature", "road", "clearance", "tracking", "comfort", "physics")}


@dataclass(frozen=True)
class Limits:
    """The limits the metrics are held against."""

    min_turn_radius_m: float
    max_steer_rad: float
    max_accel_mps2: float  # the plant's
    max_brake_mps2: float  # the plant's
    max_speed_mps: float  # the vehicle's (config)
    max_reverse_speed_mps: float
    safety_margin_m: float


# -- helpers ---------------------------------------------------------------------------------


def _dt(t: FloatArray) -> FloatArray:
    """Time each sample stands for [s] (the interval ending at it)."""
    return np.diff(t, prepend=0.0) if len(t) else t


def _episodes(flag: FloatArray) -> tuple[IntPairs, int]:
    """Start and end (exclusive) indices of the runs of True in ``flag``, and their count."""
    f = np.concatenate(([False], np.asarray(flag, bool), [False]))
    d = np.diff(f.astype(np.int8))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return (starts, ends), len(starts)


IntPairs = tuple[np.ndarray, np.ndarray]


def _rms(a: FloatArray) -> float:
    return float(np.sqrt(np.mean(a * a))) if len(a) else 0.0


def _maxabs(a: FloatArray) -> float:
    return float(np.max(np.abs(a))) if len(a) else 0.0


# -- 1. curvature ----------------------------------------------------------------------------


def path_curvature(t: FloatArray, x: FloatArray, y: FloatArray, v: FloatArray,
                   half_chord_m: float = CURVATURE_HALF_CHORD_M) -> FloatArray:
    """Signed curvature [1/m] of the driven path at each sample: the circle through the trace
    points ``half_chord_m`` behind and ahead along the path (Menger curvature 4 area / (a b c)),
    NaN where the sample is slower than MIN_SPEED_MPS or the window crosses a stop or a cusp
    (the sign of v changes) or the trace's ends. Positive turns left in the direction of
    travel."""
    n = len(t)
    out = np.full(n, np.nan)
    if n < 3:
        return out
    step = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate(([0.0], np.cumsum(step)))
    sign = np.sign(v)
    # a run: consecutive samples of one direction of travel (a stop or a cusp starts a new one)
    run = np.cumsum(np.concatenate(([1], (sign[1:] != sign[:-1]) | (sign[1:] == 0))))
    a = np.searchsorted(s, s - half_chord_m, side="right") - 1
    b = np.searchsorted(s, s + half_chord_m, side="left")
    ok = (a >= 0) & (b < n) & (np.abs(v) >= MIN_SPEED_MPS)
    a, b = np.clip(a, 0, n - 1), np.clip(b, 0, n - 1)
    ok &= (run[a] == run) & (run[b] == run) & (sign != 0)
    ax, ay = x[a] - x, y[a] - y
    bx, by = x[b] - x, y[b] - y
    cross = ax * by - ay * bx  # twice the signed area of (a, i, b), negative for a left turn
    la, lb = np.hypot(ax, ay), np.hypot(bx, by)
    lab = np.hypot(bx - ax, by - ay)
    den = la * lb * lab
    ok &= den > 0
    k = np.where(ok, -2.0 * cross / np.where(den > 0, den, 1.0), np.nan)
    # in reverse the travel direction is backwards: the same geometric turn
    return k


def curvature_metrics(trace: FloatArray, lim: Limits, kappa: FloatArray | None = None
                      ) -> CurvatureMetrics:
    t, v, steer = trace[:, _COL["t"]], trace[:, _COL["v"]], trace[:, _COL["steer"]]
    if kappa is None:
        kappa = path_curvature(t, trace[:, _COL["x"]], trace[:, _COL["y"]], v)
    dt = _dt(t)
    ak = np.abs(kappa)
    valid = np.isfinite(ak)
    kmax = float(ak[valid].max()) if valid.any() else 0.0
    over = valid & (np.where(valid, ak, 0.0) * lim.min_turn_radius_m > 1.0 + CURVATURE_TOL)
    sat = np.abs(steer) >= (1.0 - STEER_SATURATION_FRAC) * lim.max_steer_rad
    return CurvatureMetrics(
        max_curvature_1pm=kmax, max_ratio=kmax * lim.min_turn_radius_m,
        time_over_s=float(dt[over].sum()), steer_saturated_s=float(dt[sat].sum()))


# -- 2. the strict road ----------------------------------------------------------------------


@dataclass(frozen=True)
class StrictRoad:
    """The map's road with no margin (built once per run by :func:`strict_road`).

    region: lane strips (each lane's corner-rounded centreline buffered by half its width, flat
    ends), intersection hulls, zones and the ground between neighbouring lanes (prepared);
    areas: intersection hulls and zones only (prepared); the lane strips again in short pieces
    (PIECE_SAMPLES path samples) for the point-in-lane queries, each with its lane and
    direction."""

    region: shapely.Geometry
    areas: shapely.Geometry
    lane_ids: tuple[LaneId, ...]
    piece_lane: np.ndarray  # (P,) index into lane_ids of each piece of a lane strip
    piece_dir: np.ndarray  # (P, 2) unit direction of the piece's lane
    tree: shapely.STRtree  # over the pieces


def _corner(pu: FloatArray, hu: float, pv: FloatArray, hv: float) -> FloatArray | None:
    """Where the line out of ``pu`` along ``hu`` meets the line into ``pv`` along ``hv``
    (None when they are parallel or meet behind)."""
    d0 = np.array([math.cos(hu), math.sin(hu)])
    d1 = np.array([math.cos(hv), math.sin(hv)])
    m = np.column_stack([d0, -d1])
    if abs(np.linalg.det(m)) < 1e-6:
        return None
    a, c = np.linalg.solve(m, pv - pu)
    chord = float(np.hypot(*(pv - pu)))
    return pu + a * d0 if 0.0 <= a <= 2 * chord + 20 and -2 * chord - 20 <= c <= 0.0 else None


def _strict_hull(paths: DrivePlanner, u: Any, v: Any, half_m: float) -> shapely.Geometry:
    """An intersection: the hull of the exit, the entry and the corner where their lanes meet
    (when both are lane points), buffered by half a lane width: the lanes' edges, no margin."""
    pu, pv = np.array(paths.node_xy(u)), np.array(paths.node_xy(v))
    pts = [pu, pv]
    hu, hv = paths.node_heading_rad(u), paths.node_heading_rad(v)
    if hu is not None and hv is not None:
        c = _corner(pu, hu, pv, hv)
        if c is not None:
            pts.append(c)
    return shapely.MultiPoint(pts).convex_hull.buffer(half_m)


def strict_road(net: RoadNetwork, paths: DrivePlanner, default_width_m: float) -> StrictRoad:
    """Build the strict road of a map (see :class:`StrictRoad`)."""
    lanes = [ln for ln in net.lanes() if len(ln.waypoints) >= 2]
    halves = np.array([0.5 * (ln.width_m or default_width_m) for ln in lanes])
    xys = [paths.lane_path(ln.id)[0].xy for ln in lanes]
    strips = shapely.buffer(np.array([shapely.LineString(xy) for xy in xys], dtype=object),
                            halves, cap_style="flat", quad_segs=4)
    # pieces of PIECE_SAMPLES segments, each overlapping the next by one segment (so the flat
    # ends of two pieces are square to the same segment: no wedge between them on a bend)
    p_xy, p_lane, p_dir = [], [], []
    for k, xy in enumerate(xys):
        i0 = np.arange(0, max(len(xy) - 1, 1), PIECE_SAMPLES)
        for a in i0:
            seg = xy[a:min(a + PIECE_SAMPLES + 2, len(xy))]
            p_xy.append(seg)
            p_lane.append(k)
            p_dir.append(seg[-1] - seg[0])
    pieces = shapely.buffer(np.array([shapely.LineString(q) for q in p_xy], dtype=object),
                            halves[p_lane], cap_style="flat", quad_segs=2)
    half_of = {ln.id: h for ln, h in zip(lanes, halves, strict=True)}
    areas = []
    for ln in lanes:
        for e in ln.exits:
            to_half = half_of.get(e.to_id.lane_id, 0.5 * default_width_m) \
                if e.to_id.b != 0 else 0.5 * default_width_m
            areas.append(_strict_hull(paths, e.from_id, e.to_id, max(half_of[ln.id], to_half)))
    for zone in net.zones:
        pts = [(w.x_m, w.y_m) for w in zone.perimeter.points]
        if len(pts) >= 3:
            areas.append(shapely.make_valid(shapely.Polygon(pts)))
        for e in zone.perimeter.exits:
            areas.append(_strict_hull(paths, e.from_id, e.to_id,
                                      half_of.get(e.to_id.lane_id, 0.5 * default_width_m)))
    area_u = shapely.union_all(areas) if areas else shapely.Polygon()
    between = between_lanes(net, paths, default_width_m)
    region = shapely.union_all([*strips, area_u, *between])
    shapely.prepare(region)
    shapely.prepare(area_u)
    d = np.array(p_dir, float).reshape(-1, 2)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    return StrictRoad(region, area_u, tuple(ln.id for ln in lanes), np.array(p_lane), d,
                      shapely.STRtree(pieces))


def outside_areas(x: FloatArray, y: FloatArray, yaw: FloatArray, dims: VehicleDims,
                  region: shapely.Geometry, chunk: int = 20) -> FloatArray:
    """Footprint area outside ``region`` [m^2] per pose. Chunks of ``chunk`` poses are covered
    by swept boxes (ssti_plan.collision.swept_boxes: every footprint in the chunk is inside the
    box); a chunk whose box is inside the region is inside at every pose, the others are
    computed pose by pose (an exact difference against the region clipped to the chunk)."""
    n = len(x)
    out = np.zeros(n)
    if n == 0:
        return out
    off = dims.centre_offset_m
    starts = np.arange(0, n, chunk)
    ends = np.minimum(starts + chunk, n)  # chunk k covers poses [start, end] (end shared)
    last = np.minimum(ends, n - 1)
    idx = np.stack([starts, np.minimum(starts + (last - starts) // 2, n - 1), last], axis=1)
    # three poses per chunk, the cover of all footprints between them (linear interpolation)
    bx = swept_boxes(x[idx], y[idx], np.unwrap(yaw)[idx], dims.length_m, dims.width_m, off,
                     CHUNK_PAD_M)
    polys = shapely.polygons(box_corners_xy(*bx[..., :5].reshape(-1, 5).T))
    inside = shapely.contains(region, polys).reshape(len(starts), -1).all(axis=1)
    todo = np.flatnonzero(~inside)
    if not len(todo):
        return out
    c, s = np.cos(yaw), np.sin(yaw)
    for k in todo:
        i0, i1 = int(starts[k]), int(last[k]) + 1
        cx, cy = x[i0:i1] + off * c[i0:i1], y[i0:i1] + off * s[i0:i1]
        fp = shapely.polygons(box_corners_xy(cx, cy, yaw[i0:i1], dims.length_m, dims.width_m))
        lo = shapely.bounds(fp).min(axis=0)
        hi = shapely.bounds(fp).max(axis=0)
        local = shapely.clip_by_rect(region, lo[0] - 1, lo[1] - 1, hi[2] + 1, hi[3] + 1)
        out[i0:i1] = np.maximum(out[i0:i1], shapely.area(shapely.difference(fp, local)))
    return out


def lane_membership(road: StrictRoad, x: FloatArray, y: FloatArray, yaw: FloatArray
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Per point (heading ``yaw``): the index of a lane it is in that runs its way (-1: none),
    whether it is in a lane running the other way (and none running its way), in any lane, in
    an intersection or zone."""
    n = len(x)
    pi, qi = road.tree.query(shapely.points(x, y), predicate="within")
    own = np.full(n, -1)
    in_lane = np.zeros(n, bool)
    against = np.zeros(n, bool)
    d = road.piece_dir[qi]
    same = d[:, 0] * np.cos(yaw[pi]) + d[:, 1] * np.sin(yaw[pi]) >= 0.0
    in_lane[pi] = True
    own[pi[same]] = road.piece_lane[qi[same]]
    against[pi[~same]] = True
    in_area = shapely.contains_xy(road.areas, x, y) if not road.areas.is_empty \
        else np.zeros(n, bool)
    return own, against & (own < 0), in_lane, in_area


def road_metrics(trace: FloatArray, road: StrictRoad, dims: VehicleDims,
                 behaviors: Sequence[str], every: int = LANE_EVERY) -> tuple[RoadMetrics, FloatArray]:
    """The footprint against the strict region at every sample; the centre's lane at every
    ``every``-th sample. Returns the metrics and each sample's own lane index (-1: none)."""
    m, samples = road_samples(trace, road, dims, behaviors, every)
    return m, samples["own_lane"]


def road_samples(trace: FloatArray, road: StrictRoad, dims: VehicleDims,
                 behaviors: Sequence[str], every: int = LANE_EVERY
                 ) -> tuple[RoadMetrics, dict[str, FloatArray]]:
    """:func:`road_metrics` and its per-sample arrays: own_lane (index, -1: none),
    offroad_area [m^2], opposing_lane, opposing_unauthorised and no_lane (bool)."""
    t, x, y, yaw = (trace[:, _COL[k]] for k in ("t", "x", "y", "yaw"))
    n = len(t)
    dt = _dt(t)
    area = outside_areas(x, y, yaw, dims, road.region)
    out_flag = area > AREA_EPS_M2
    _, n_out = _episodes(out_flag)
    own = np.full(n, -1)
    if n == 0:
        empty = np.zeros(0, bool)
        return RoadMetrics(0.0, 0.0, 0, 0.0, 0.0, 0.0), {
            "own_lane": own, "offroad_area": area, "opposing_lane": empty,
            "opposing_unauthorised": empty, "no_lane": empty}
    sel = np.arange(0, n, every)
    o, opp, in_lane, in_area = lane_membership(road, x[sel], y[sel], yaw[sel])
    # each sample takes the state of the last evaluated one
    fill = np.minimum(np.arange(n) // every, len(sel) - 1)
    own, opp, in_lane, in_area = o[fill], opp[fill], in_lane[fill], in_area[fill]
    opposing = opp & ~in_area
    no_lane = ~in_lane & ~in_area
    beh = trace[:, _COL["behavior"]].astype(int)
    ok_beh = np.array([b in AUTHORISED_BEHAVIOURS for b in behaviors] or [False])[beh]
    (st, en), _ = _episodes(opposing)
    unauth = 0.0
    unauth_flag = np.zeros(n, bool)
    if len(st):
        csum = np.concatenate(([0], np.cumsum(ok_beh)))
        tsum = np.concatenate(([0.0], np.cumsum(dt)))
        bad = csum[en] - csum[st] == 0
        unauth = float((tsum[en] - tsum[st])[bad].sum())
        for a, b in zip(st[bad], en[bad], strict=True):
            unauth_flag[a:b] = True
    return RoadMetrics(
        max_outside_area_m2=float(area.max()), time_outside_s=float(dt[out_flag].sum()),
        outside_episodes=n_out, opposing_lane_s=float(dt[opposing].sum()),
        opposing_unauthorised_s=unauth, no_lane_s=float(dt[no_lane].sum())), {
            "own_lane": own, "offroad_area": area, "opposing_lane": opposing,
            "opposing_unauthorised": unauth_flag, "no_lane": no_lane}


# -- 3. clearance ----------------------------------------------------------------------------


def _obstacle_arrays(obstacles: Sequence[tuple[float, str, float, float, float, float, float]]
                     ) -> tuple[FloatArray, np.ndarray, FloatArray, FloatArray]:
    """The log as arrays: t, id, (x, y, yaw, length, width), and each row's velocity (vx, vy)
    from its neighbours in time (same id)."""
    rows = np.array(obstacles, dtype=object).reshape(-1, 7)
    t = rows[:, 0].astype(float)
    ids = rows[:, 1]
    box = rows[:, 2:].astype(float)
    vel = np.zeros((len(t), 2))
    if len(t) == 0:
        return t, ids, box, vel
    index: dict[str, int] = {}
    code = np.array([index.setdefault(i, len(index)) for i in ids.tolist()])
    order = np.lexsort((t, code))
    c, ts, xy = code[order], t[order], box[order, :2]
    same = c[1:] == c[:-1]
    dtt = np.diff(ts)
    seg = np.where((same & (dtt > 0))[:, None], np.diff(xy, axis=0) / np.where(
        dtt > 0, dtt, 1.0)[:, None], np.nan)
    # central where both sides exist, one-sided at the ends of an id's log
    prev = np.vstack([np.full((1, 2), np.nan), seg])
    nxt = np.vstack([seg, np.full((1, 2), np.nan)])
    both = np.stack([prev, nxt])
    n_ok = np.isfinite(both).sum(axis=0)
    v = np.where(n_ok > 0, np.nansum(both, axis=0) / np.maximum(n_ok, 1), 0.0)
    vel[order] = v
    return t, ids, box, vel


def clearance_metrics(trace: FloatArray, obstacles: Sequence[Any], dims: VehicleDims,
                      lim: Limits, road: StrictRoad | None = None,
                      own_lane: FloatArray | None = None) -> ClearanceMetrics:
    """Clearance, time to collision and cut-in severity at the obstacle log's ticks, the ego
    pose interpolated from the trace at those times."""
    return clearance_ticks(trace, obstacles, dims, lim, road, own_lane)[0]


def clearance_ticks(trace: FloatArray, obstacles: Sequence[Any], dims: VehicleDims,
                    lim: Limits, road: StrictRoad | None = None,
                    own_lane: FloatArray | None = None
                    ) -> tuple[ClearanceMetrics, FloatArray, FloatArray]:
    """:func:`clearance_metrics`, and the obstacle log's tick times with the clearance to the
    nearest obstacle at each [m]."""
    margin = lim.safety_margin_m
    none = ClearanceMetrics(margin, math.inf, 0.0, 0, math.inf, 0.0), np.zeros(0), np.zeros(0)
    if not len(obstacles) or not len(trace):
        return none
    ot, _, box, vel = _obstacle_arrays(obstacles)
    tt = trace[:, _COL["t"]]
    keep = (ot >= tt[0] - 1e-9) & (ot <= tt[-1] + 1e-9)
    if not keep.any():
        return none
    ot, box, vel = ot[keep], box[keep], vel[keep]
    ex = np.interp(ot, tt, trace[:, _COL["x"]])
    ey = np.interp(ot, tt, trace[:, _COL["y"]])
    eyaw = np.interp(ot, tt, np.unwrap(trace[:, _COL["yaw"]]))
    ev = np.interp(ot, tt, trace[:, _COL["v"]])
    off = dims.centre_offset_m
    c, s = np.cos(eyaw), np.sin(eyaw)
    ego = np.column_stack([ex + off * c, ey + off * s, eyaw, np.full_like(ex, dims.length_m),
                           np.full_like(ex, dims.width_m)])
    ego_xy = box_corners_xy(*ego.T)
    corners = box_corners_xy(*box.T)  # (N, 4, 2)
    proj = _projections(ego, box)
    # exact distances (shapely) only where the separating-axis lower bound can matter: below
    # the margin, or below the nearest of its tick (each tick's most promising row first)
    lb = np.maximum(proj[3] - proj[2], proj[1] - proj[4]).max(-1)
    dist = np.full(len(ot), np.inf)
    times, tick_of = np.unique(ot, return_inverse=True)
    nearest = np.full(len(times), np.inf)

    def exact(rows: np.ndarray) -> None:
        dist[rows] = shapely.distance(shapely.polygons(ego_xy[rows]),
                                      shapely.polygons(corners[rows]))
        np.minimum.at(nearest, tick_of[rows], dist[rows])

    order = np.lexsort((lb, tick_of))
    exact(order[np.concatenate(([True], tick_of[order][1:] != tick_of[order][:-1]))])
    rest = np.flatnonzero(((lb < nearest[tick_of] - 1e-9) | (lb < margin)) & np.isinf(dist))
    if len(rest):
        exact(rest)
    below_t = np.unique(ot[dist < margin])
    _, n_viol = _episodes(np.isin(times, below_t))
    tick = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    # the obstacle in the ego's frame (x forward from the rear axle, y left), direction of travel
    fwd = np.where(ev < 0, -1.0, 1.0)
    rx, ry = corners[..., 0] - ex[:, None], corners[..., 1] - ey[:, None]
    lx = (rx * c[:, None] + ry * s[:, None]) * fwd[:, None]
    ly = -rx * s[:, None] + ry * c[:, None]
    back = np.where(ev < 0, dims.length_m - dims.rear_overhang_m, dims.rear_overhang_m)
    ahead = np.flatnonzero(lx.min(1) > 0.0)
    rel = vel[ahead] - np.column_stack([ev * c, ev * s])[ahead]
    ttc = _sat_ttc(tuple(q[ahead] for q in proj), rel)
    min_ttc = float(ttc.min()) if len(ahead) else math.inf
    cut = 0.0
    if road is not None and own_lane is not None:
        cut = _cut_in(road, tt, own_lane, ot, box, vel, ev, c, s, lx, ly, back, dims)
    return ClearanceMetrics(
        safety_margin_m=margin, min_clearance_m=float(nearest.min()),
        time_below_margin_s=len(below_t) * tick, margin_violations=n_viol,
        min_ttc_s=min_ttc, max_cut_in_decel_mps2=cut), times, nearest


def _window(a0: FloatArray, a1: FloatArray, b0: FloatArray, b1: FloatArray, u: FloatArray
            ) -> tuple[FloatArray, FloatArray]:
    """When [a0, a1] moving at u overlaps the fixed [b0, b1]: (entry, exit) times [s]
    (-inf / inf when always overlapping, inf / -inf when never)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_in = np.where(u > 0, (b0 - a1) / u, np.where(u < 0, (b1 - a0) / u, -np.inf))
        t_out = np.where(u > 0, (b1 - a0) / u, np.where(u < 0, (b0 - a1) / u, np.inf))
    apart = (u == 0) & ((a1 < b0) | (a0 > b1))
    return np.where(apart, np.inf, t_in), np.where(apart, -np.inf, t_out)


def _projections(ego: FloatArray, obs: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The separating axes of two boxes ((N, 5) each: centre x, y, yaw, length, width): the
    edge directions of each, (N, 4, 2), and both boxes' projections on them (closed form:
    centre . n -/+ l/2 |u . n| + w/2 |v . n|): ego min, max, obstacle min, max (N, 4)."""
    ce, se, co, so = np.cos(ego[:, 2]), np.sin(ego[:, 2]), np.cos(obs[:, 2]), np.sin(obs[:, 2])
    ax = np.stack([ce, -se, co, -so], axis=1)  # (N, 4) x and y of each axis
    ay = np.stack([se, ce, so, co], axis=1)

    def span(b: FloatArray, c: FloatArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        mid = b[:, 0, None] * ax + b[:, 1, None] * ay
        r = 0.5 * (b[:, 3, None] * np.abs(c[:, None] * ax + s[:, None] * ay)
                   + b[:, 4, None] * np.abs(-s[:, None] * ax + c[:, None] * ay))
        return mid - r, mid + r

    e0, e1 = span(ego, ce, se)
    o0, o1 = span(obs, co, so)
    return np.stack([ax, ay], axis=-1), e0, e1, o0, o1


def _sat_ttc(proj: tuple[FloatArray, ...], rel_v: FloatArray) -> FloatArray:
    axes, e0, e1, o0, o1 = proj
    t_in, t_out = _window(o0, o1, e0, e1, np.einsum("nk,nak->na", rel_v, axes))
    first = np.maximum(t_in.max(-1), 0.0)
    return np.where(first <= t_out.min(-1), first, np.inf)


def sat_ttc(ego: FloatArray, obs: FloatArray, rel_v: FloatArray) -> FloatArray:
    """Constant-velocity time to collision [s] of two boxes ((N, 5) each: centre x, y, yaw,
    length, width), the obstacle moving at ``rel_v`` (N, 2) relative to the ego, neither
    turning: the first time their projections overlap on all four separating axes (the
    boxes' edge directions). 0 when they overlap now, inf when they never will."""
    return _sat_ttc(_projections(ego, obs), rel_v)


def _cut_in(road: StrictRoad, tt: FloatArray, own_lane: FloatArray, ot: FloatArray,
            box: FloatArray, vel: FloatArray, ev: FloatArray, c: FloatArray, s: FloatArray,
            lx: FloatArray, ly: FloatArray, back: FloatArray, dims: VehicleDims) -> float:
    """The largest v_rel^2 / (2 gap) [m/s^2] of a mover behind the ego in the ego's lane,
    closing, within CUT_IN_WINDOW_S of the ego entering that lane."""
    changed = np.concatenate(([True], own_lane[1:] != own_lane[:-1]))
    t_enter = np.maximum.accumulate(np.where(changed, tt, -np.inf))
    k = np.clip(np.searchsorted(tt, ot), 0, len(tt) - 1)
    lane_now, since = own_lane[k], ot - t_enter[k]
    speed_o = np.hypot(vel[:, 0], vel[:, 1])
    behind = (lx.max(1) < -back) & (lane_now >= 0) & (since <= CUT_IN_WINDOW_S) & (
        speed_o > MIN_SPEED_MPS) & (np.abs(ly.mean(1)) < dims.width_m + 2.0)
    idx = np.flatnonzero(behind)
    if not len(idx):
        return 0.0
    o_own, _, _, _ = lane_membership(road, box[idx, 0], box[idx, 1], box[idx, 2])
    same = o_own == lane_now[idx]
    idx = idx[same]
    if not len(idx):
        return 0.0
    closing = (vel[idx, 0] * c[idx] + vel[idx, 1] * s[idx]) - ev[idx]
    gap = np.maximum(-back[idx] - lx[idx].max(1), 0.1)
    dec = np.where(closing > 0, closing ** 2 / (2.0 * gap), 0.0)
    return float(dec.max())


# -- 4. tracking and comfort -----------------------------------------------------------------


def tracking_metrics(trace: FloatArray) -> TrackingMetrics:
    e = trace[:, _COL["lat_err"]] if trace.shape[1] > _COL["lat_err"] else np.zeros(len(trace))
    return TrackingMetrics(_maxabs(e), _rms(e))


@dataclass(frozen=True)
class _ComfortTerms:
    a: FloatArray  # dv/dt on the intervals (n - 1)
    j: FloatArray  # its jerk between consecutive intervals (n - 2), centred on samples 1..n-2
    alat: FloatArray  # v^2 kappa per sample (NaN where kappa is)
    jl: FloatArray  # d alat / dt on the intervals (n - 1)
    mov_a: np.ndarray
    mov_j: np.ndarray
    ok: np.ndarray
    okj: np.ndarray


def _comfort_terms(trace: FloatArray, kappa: FloatArray) -> _ComfortTerms:
    t, v = trace[:, _COL["t"]], trace[:, _COL["v"]]
    dt = np.diff(t)
    a = np.diff(v) / dt  # on intervals
    tm = 0.5 * (t[1:] + t[:-1])
    j = np.diff(a) / np.diff(tm)
    mov_a = (np.abs(v[1:]) > MOVING_MPS) | (np.abs(v[:-1]) > MOVING_MPS)
    mov_j = mov_a[1:] | mov_a[:-1]
    alat = v * v * kappa
    ok = np.isfinite(alat)
    jl = np.diff(alat) / dt
    okj = ok[1:] & ok[:-1]
    return _ComfortTerms(a, j, alat, jl, mov_a, mov_j, ok, okj)


def comfort_samples(trace: FloatArray, kappa: FloatArray) -> dict[str, FloatArray]:
    """The comfort terms per sample (NaN where undefined): long_accel (the interval ending at
    the sample), long_jerk (centred on it), lat_accel, lat_jerk (the interval ending at it)."""
    n = len(trace)
    out = {k: np.full(n, np.nan) for k in ("long_accel", "long_jerk", "lat_accel", "lat_jerk")}
    if n < 3:
        return out
    c = _comfort_terms(trace, kappa)
    out["long_accel"][1:] = c.a
    out["long_jerk"][1:-1] = c.j
    out["lat_accel"][:] = c.alat
    out["lat_jerk"][1:] = np.where(c.okj, c.jl, np.nan)
    return out


def comfort_metrics(trace: FloatArray, kappa: FloatArray) -> ComfortMetrics:
    """a_long = dv/dt and its jerk by finite differences over the samples; a_lat = v^2 kappa
    (driven-path curvature) and its jerk where kappa is defined at both samples."""
    if len(trace) < 3:
        return ComfortMetrics(*([0.0] * 8))
    c = _comfort_terms(trace, kappa)
    return ComfortMetrics(
        max_long_accel_mps2=_maxabs(c.a), rms_long_accel_mps2=_rms(c.a[c.mov_a]),
        max_long_jerk_mps3=_maxabs(c.j), rms_long_jerk_mps3=_rms(c.j[c.mov_j]),
        max_lat_accel_mps2=_maxabs(c.alat[c.ok]), rms_lat_accel_mps2=_rms(c.alat[c.ok]),
        max_lat_jerk_mps3=_maxabs(c.jl[c.okj]), rms_lat_jerk_mps3=_rms(c.jl[c.okj]))


# -- 5. plant physics ------------------------------------------------------------------------


def physics_metrics(trace: FloatArray, lim: Limits) -> PhysicsMetrics:
    t, v, acc, gear = (trace[:, _COL[k]] for k in ("t", "v", "accel", "gear"))
    moving = np.abs(v) > MOVING_MPS
    shift = gear[1:] != gear[:-1]
    shifts = int(np.count_nonzero(shift & (moving[1:] | moving[:-1])))
    lo, hi = -lim.max_brake_mps2 - LIMIT_TOL, lim.max_accel_mps2 + LIMIT_TOL
    acc_bad = int(np.count_nonzero((acc < lo) | (acc > hi)))
    dsp = np.diff(np.abs(v)) / np.diff(t) if len(t) > 1 else np.zeros(0)
    dsp_bad = int(np.count_nonzero((dsp < lo) | (dsp > hi)))
    vf = float(max(v.max(initial=0.0), 0.0))
    vr = float(max(-v.min(initial=0.0), 0.0)) + 0.0  # no -0.0
    over = int(np.count_nonzero((v > lim.max_speed_mps + LIMIT_TOL)
                                | (-v > lim.max_reverse_speed_mps + LIMIT_TOL)))
    return PhysicsMetrics(shifts, acc_bad, dsp_bad, vf, vr, over)


# -- the whole run ---------------------------------------------------------------------------


def compute_metrics(trace: FloatArray, obstacles: Sequence[Any], behaviors: Sequence[str],
                    road: StrictRoad, dims: VehicleDims, lim: Limits) -> RunMetrics:
    """Every metric from a run's records (see the module docstring)."""
    trace = np.asarray(trace, float).reshape(-1, trace.shape[1] if trace.ndim == 2 else 10)
    t, x, y, v = (trace[:, _COL[k]] for k in ("t", "x", "y", "v"))
    kappa = path_curvature(t, x, y, v)
    rm, road_s = road_samples(trace, road, dims, behaviors)
    cm, times, nearest = clearance_ticks(trace, obstacles, dims, lim, road, road_s["own_lane"])
    clearance = hold(t, times, nearest)
    samples = {"curvature": kappa, **comfort_samples(trace, kappa),
               **{k: road_s[k] for k in ("offroad_area", "opposing_lane",
                                         "opposing_unauthorised", "no_lane")},
               "clearance": clearance,
               "below_margin": np.isfinite(clearance) & (clearance < lim.safety_margin_m)}
    return RunMetrics(
        curvature=curvature_metrics(trace, lim, kappa),
        road=rm,
        clearance=cm,
        tracking=tracking_metrics(trace),
        comfort=comfort_metrics(trace, kappa),
        physics=physics_metrics(trace, lim),
        samples=samples,
    )


def hold(t: FloatArray, times: FloatArray, values: FloatArray) -> FloatArray:
    """``values`` at ``times`` (sorted) held at each of ``t`` from the latest time at or
    before it, for at most 1.5 of the times' median interval (NaN before the first and past
    that, e.g. when the obstacle log stops)."""
    out = np.full(len(t), np.nan)
    if not len(times):
        return out
    k = np.searchsorted(times, t + 1e-9, side="right") - 1
    step = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    ok = (k >= 0) & (t - times[np.maximum(k, 0)] <= 1.5 * step + 1e-9)
    out[ok] = values[k[ok]]
    return out


def run_metrics(result: Any, config: Any, paths: DrivePlanner, plant: Any) -> RunMetrics:
    """The metrics of a :class:`~ssti_plan.sim.simulator.RunResult` (the call at the end of
    ``Simulation.run``): ``config`` the run's Config, ``paths`` its DrivePlanner (the lane
    geometry), ``plant`` its PlantParams."""
    v = config.vehicle
    dims = VehicleDims(v.length_m, v.width_m, v.rear_overhang_m)
    lim = Limits(min_turn_radius_m=v.min_turn_radius_m, max_steer_rad=plant.max_steer_rad,
                 max_accel_mps2=plant.max_accel_mps2, max_brake_mps2=plant.max_brake_mps2,
                 max_speed_mps=v.max_speed_mps, max_reverse_speed_mps=v.max_reverse_speed_mps,
                 safety_margin_m=config.collision.safety_margin_m)
    road = strict_road(result.network, paths, config.map.default_lane_width_m)
    return compute_metrics(result.trace, result.obstacles, result.behaviors, road, dims, lim)
