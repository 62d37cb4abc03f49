"""U-turns and multi-point turns as drive runs: the road rectangle is built from the MLR's
current and opposing lanes (the CIM's :class:`~ssti_plan.cim.TurnaroundRequest`), the
turnaround OCP (``maneuvers.plan_turnaround``: the paper's U-turn / K-turn rule) is solved in
the rectangle's frame, checked for feasibility inside the rectangle, transformed to the map
frame, and cut at the cusps into one run per move with the gear of the move.

Road frame: origin on the right kerb abreast the ego's rear axle, x along the ego's heading,
y to its left; the ego lane's centre is at y = lane width / 2 (the Road's convention), so the
rectangle is placed by the ego's own pose (the CIM requests the turn at rest, aligned in its
lane).

Static obstacles in the turn area (``plan(..., obstacles=...)``): each becomes the road-frame
axis-aligned box around it, clipped to the rectangle, and the OCP keeps the car clear of it;
a box across the whole road shortens the rectangle instead. When no turn is found with them
the alternatives are tried in order: more moves, then turning earlier (backing up straight
first, into the room before an obstacle) or later (driving straight ahead first, into the
room after it), the smaller shift first. The plan's message says which one was taken; a
failure names the obstacles that the turn without them would have hit.

The real road (``plan(..., region=...)``): the rectangle is straight, the road may bend, so
its corners can leave the road. Given the drivable area near the car in the map frame
(``turn_region``: the ego lane's and the opposing lanes' polygons, the ground between them,
grown by a margin), the car's oriented box at every sample of the plan (4 poses per
interval) must lie inside it; a plan that leaves it is not returned. The alternatives are
then, in order: a shorter rectangle (the part of the road around the car where the
rectangle stays inside the region), then, in that part, more moves and turning earlier /
later. A failure says where the rectangle leaves the region.

Elsewhere along the lane (``plan(..., lane=...)``, issue 15.2/15.3): when no turn fits where
the car stands (a bend, a static object in the turn area), the places along the ego lane up
to ``max_backup_m`` back and ``max_ahead_m`` ahead are rated (``turn_stations``: the
rectangle aligned with the lane there, cut to the region and before the blockage; the
geometric construction's moves there and the drive to it) and the best few are planned; the
plan's first run drives there along the lane (backing up or driving on, ``approach_path``,
clear of the static obstacles and inside the region). Only when none works does it fail,
naming what it tried. A straight move ahead or a drive along the lane that the controller
would not drive to its end (a static obstacle on its path within the ACC's standstill gap,
``lead_stop``) is not planned (the OCP's own moves are not checked so).

The margin: every plan is first looked for ``region_margin_m`` inside the region (the
controller overshoots cusps by a few decimetres), then, when none fits so, on the region
itself. The region the Navigator passes is ``lane_paths_region`` of the corner-filleted lane
paths the car drives (the simulator's road: the raw waypoints' polygons reach beyond it on
the outside of a bend).
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
import shapely

from maneuvers import (
    Box,
    Road,
    TurnaroundConfig,
    TurnaroundKind,
    TurnaroundResult,
    VehicleParams,
    check_feasibility,
    construct,
    footprint_corners,
    plan_backup,
    plan_turnaround,
)
from maneuvers import Trajectory as ManeuverTrajectory
from maneuvers.turnaround import phase_sequence
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.path import ReferencePath
from ssti_plan.perception.types import ObstacleBox
from ssti_plan.pipeline import lead_on_path


@dataclass(frozen=True)
class RoadFrame:
    """The rectangle's pose in the map: origin (x0, y0) [m] and heading [rad]."""

    x0_m: float
    y0_m: float
    yaw_rad: float

    def to_map(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return self.x0_m + c * x - s * y, self.y0_m + s * x + c * y

    def to_road(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map coordinates [m] in the rectangle's frame (the inverse of ``to_map``)."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        dx, dy = np.asarray(x) - self.x0_m, np.asarray(y) - self.y0_m
        return c * dx + s * dy, -s * dx + c * dy


def road_for(request: TurnaroundRequest, ego: EgoState, obstacle_boxes: tuple[Box, ...] = ()
             ) -> tuple[Road, RoadFrame]:
    """The turnaround rectangle of a request and where it lies in the map."""
    road = Road(width_m=request.road_width_m, lanes_each_way=request.lanes_each_way,
                space_ahead_m=max(request.space_ahead_m, 1.0),
                space_behind_m=max(request.space_behind_m, 1.0), obstacles=obstacle_boxes)
    half = road.start_y_m
    c, s = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    # the kerb is half a lane to the ego's right
    frame = RoadFrame(ego.x_m + s * half, ego.y_m - c * half, ego.yaw_rad)
    return road, frame


def split_moves(traj: ManeuverTrajectory) -> list[tuple[int, int, int]]:
    """(first, last, gear) sample ranges of the moves between cusps (a cusp sample ends the
    move whose gear it has and starts the next)."""
    g = np.asarray(traj.gear)
    out: list[tuple[int, int, int]] = []
    start = 0
    for i in range(1, len(g)):
        if g[i] != g[i - 1]:
            out.append((start, i - 1, int(g[i - 1])))
            start = i - 1
    out.append((start, len(g) - 1, int(g[-1])))
    return [m for m in out if m[1] > m[0]]


def move_path(x_m: np.ndarray, y_m: np.ndarray, heading_rad: np.ndarray, steer_rad: np.ndarray,
              gear: int, wheelbase_m: float, ds_m: float = 0.25) -> ReferencePath | None:
    """The path of one move, resampled every ``ds_m`` along the travelled arc: positions from
    the trajectory, the yaw of the direction of travel (heading + pi in reverse) and the
    curvature of the travelled path from the steering angle, tan(steer) / L (its negative
    in reverse, where the heading turns the other way per metre travelled). None for a move
    shorter than 5 cm."""
    seg = np.hypot(np.diff(x_m), np.diff(y_m))
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < 0.05:
        return None
    keep = np.concatenate([[True], seg > 1e-6])
    s, x, y = s[keep], x_m[keep], y_m[keep]
    yaw = np.unwrap(heading_rad[keep]) + (0.0 if gear > 0 else math.pi)
    kappa = np.tan(steer_rad[keep]) / wheelbase_m * (1.0 if gear > 0 else -1.0)
    n = max(int(math.ceil(s[-1] / ds_m)), 1) + 1
    q = np.linspace(0.0, s[-1], n)
    return ReferencePath(q, np.interp(q, s, x), np.interp(q, s, y), np.interp(q, s, yaw),
                         np.interp(q, s, kappa))


DEFAULT_TURNAROUND_CONFIG = TurnaroundConfig(edge_margin_m=0.25)
"""The closed-loop turnarounds without a config file; ``turnaround.cim_edge_margin_m``'s
default equals it (tests/api/test_config_sections.py)."""

STATIC_MAX_SPEED_MPS = 0.5
"""Obstacles faster than this are traffic to wait for, not turn-area geometry [m/s]."""
MAX_OBSTACLE_SLOTS = 4
"""Obstacle boxes the OCP takes at most when the config's slots are too few (beyond it the
pairs whose bounding box adds the least area are merged)."""
MAX_SHIFT_OPTIONS = 4
"""Turning earlier / later: the options tried at most (the smaller shifts first)."""
MORE_MOVES_ITERATIONS = 100
"""The iteration cap of the "more moves" attempts (their seeds, from a construction that an
obstacle stopped, are rough; a full budget for two long problems cost seconds)."""
ALTERNATIVES_WORK = 6000
"""The solver work the alternatives of one ``plan`` may spend after the first attempt, in
IPOPT iterations times phases (an iteration's cost grows about linearly with the phase
count): each alternative's iteration cap is what is left divided by the phases it may solve;
below ``MIN_ALTERNATIVE_ITERATIONS`` it is skipped. The turns found by alternatives in the
tests and the seeded cases used 500-5600."""
MIN_ALTERNATIVE_ITERATIONS = 40
"""An alternative with a smaller iteration cap than this is not solved (the probes' cap)."""
TURN_REGION_MARGIN_M = 0.5
"""``turn_region``'s default growth of the lane polygons [m]: the lane markings are not
walls (the simulator's road check allows 0.75 m, ``sim.road.drivable_region``); 0.25 m
of that is left to the controller's tracking error."""
REGION_TOLERANCE_M2 = 1e-4
"""A footprint or strip counts as inside the region when less than this lies outside [m^2]
(floating point at a shared edge)."""
REGION_POSES_PER_STEP = 4
"""Footprint poses per trajectory interval in the region check (linear in x, y, yaw)."""
STRIP_M = 0.1
"""The length of the road-frame strips that measure the straight part of the road [m]."""
JOIN_MAX_GAP_M = 15.0
"""``lanes_region``: centrelines further apart than this are not joined [m] (a turn spans
at most a few lanes)."""
JOIN_STEP_M = 1.0
PLAN_SPEED_MARGIN_MPS = 0.3
"""A turnaround move's speed cap along its path is the OCP's speed there plus this [m/s]."""
MIN_MOVE_CAP_MPS = 0.6
"""...and at least this, so that the car sets off where the OCP starts from rest [m/s]."""
"""``lanes_region``: the spacing of the samples joined to the neighbouring centreline [m]."""


@dataclass(frozen=True)
class AreaBox:
    """A static obstacle in the turn area: the obstacle ids it covers and its road-frame box
    (axis-aligned around the obstacle, clipped to the rectangle)."""

    ids: tuple[str, ...]
    box: Box

    @property
    def name(self) -> str:
        return ", ".join(repr(i) for i in self.ids)


@dataclass(frozen=True)
class TurnOption:
    """One way of turning: ``name`` for the message; the turn starts at ``start_x_m`` in the
    road frame (reached from the rear axle at x = 0 by a straight move: negative backs up,
    positive drives ahead) and stays within ``x_min_m <= x <= x_max_m`` [m]; ``phase_counts``,
    ``iterations`` and ``probes`` as in ``plan_turnaround`` (the alternatives skip the probes:
    the first attempt spent them)."""

    name: str
    start_x_m: float
    x_min_m: float
    x_max_m: float
    phase_counts: tuple[int, ...] | None = None
    iterations: int | None = None
    probes: bool = True
    base: bool = False
    """The turn from where the car stands over the whole range (the one that "more moves"
    continues)."""


def turn_area_boxes(obstacles: Sequence[ObstacleBox], road: Road, frame: RoadFrame
                    ) -> tuple[AreaBox, ...]:
    """The static obstacles (speed <= ``STATIC_MAX_SPEED_MPS``) as road-frame boxes clipped
    to the rectangle; those wholly outside it are dropped."""
    x_min, y_min, x_max, y_max = road.bounds
    out: list[AreaBox] = []
    for ob in obstacles:
        if ob.speed_mps > STATIC_MAX_SPEED_MPS:
            continue
        c = ob.corners_xy()
        x, y = frame.to_road(c[:, 0], c[:, 1])
        lo_x, hi_x = max(float(x.min()), x_min), min(float(x.max()), x_max)
        lo_y, hi_y = max(float(y.min()), y_min), min(float(y.max()), y_max)
        if hi_x - lo_x > 1e-3 and hi_y - lo_y > 1e-3:
            out.append(AreaBox((ob.id,), Box(lo_x, lo_y, hi_x, hi_y)))
    return tuple(out)


def _union(a: AreaBox, b: AreaBox) -> AreaBox:
    return AreaBox(a.ids + b.ids, Box(min(a.box.x_min_m, b.box.x_min_m),
                                      min(a.box.y_min_m, b.box.y_min_m),
                                      max(a.box.x_max_m, b.box.x_max_m),
                                      max(a.box.y_max_m, b.box.y_max_m)))


def _area_m2(b: Box) -> float:
    return (b.x_max_m - b.x_min_m) * (b.y_max_m - b.y_min_m)


def merge_boxes(boxes: tuple[AreaBox, ...], n: int, keep_clear: Box | None = None
                ) -> tuple[AreaBox, ...]:
    """At most ``n`` boxes: the pair whose bounding box adds the least area is merged until
    they are few enough (conservative: a merged box covers both); pairs whose bounding box
    would overlap ``keep_clear`` (the car where it stands) are merged only when no other
    pair is left."""

    def cost(p: tuple[int, int]) -> tuple[bool, float]:
        u = _union(out[p[0]], out[p[1]]).box
        covers = keep_clear is not None and _overlap(u, keep_clear)
        return covers, _area_m2(u) - _area_m2(out[p[0]].box) - _area_m2(out[p[1]].box)

    out = list(boxes)
    while len(out) > n:
        i, j = min(((i, j) for i in range(len(out)) for j in range(i + 1, len(out))), key=cost)
        merged = _union(out[i], out[j])
        out = [b for k, b in enumerate(out) if k not in (i, j)] + [merged]
    return tuple(out)


def _overlap(a: Box, b: Box) -> bool:
    return (a.x_min_m < b.x_max_m and b.x_min_m < a.x_max_m
            and a.y_min_m < b.y_max_m and b.y_min_m < a.y_max_m)


def _car_box(road: Road, vehicle: VehicleParams, from_x_m: float = 0.0, to_x_m: float = 0.0
             ) -> Box:
    """The road-frame box the car covers standing in its lane between rear-axle positions
    ``from_x_m`` and ``to_x_m``."""
    half = 0.5 * vehicle.width_m
    return Box(min(from_x_m, to_x_m) - vehicle.rear_overhang_m, road.start_y_m - half,
               max(from_x_m, to_x_m) + vehicle.front_length_m, road.start_y_m + half)


def usable_range(road: Road, boxes: tuple[AreaBox, ...], vehicle: VehicleParams
                 ) -> tuple[float, float, tuple[AreaBox, ...]]:
    """(x_min, x_max, the boxes left): a box across the whole width ahead of the car's front
    or behind its rear ends the rectangle there (the obstacle at one end shrinks it)."""
    x_lo, _, x_hi, width = road.bounds
    for a in boxes:
        b = a.box
        if b.y_min_m > 0.01 or b.y_max_m < width - 0.01:
            continue
        if b.x_min_m >= vehicle.front_length_m:
            x_hi = min(x_hi, b.x_min_m)
        elif b.x_max_m <= -vehicle.rear_overhang_m:
            x_lo = max(x_lo, b.x_max_m)
    left = tuple(a for a in boxes if a.box.x_max_m > x_lo and a.box.x_min_m < x_hi)
    return x_lo, x_hi, left


def _clip(boxes: tuple[AreaBox, ...], x_lo: float, x_hi: float, dx: float) -> tuple[Box, ...]:
    """The boxes within x_lo..x_hi, shifted by -dx."""
    out = []
    for a in boxes:
        lo, hi = max(a.box.x_min_m, x_lo), min(a.box.x_max_m, x_hi)
        if hi - lo > 1e-3:
            out.append(Box(lo - dx, a.box.y_min_m, hi - dx, a.box.y_max_m))
    return tuple(out)


def option_road(road: Road, option: TurnOption, boxes: tuple[AreaBox, ...]) -> Road:
    """The rectangle of ``option`` in its own frame (origin abreast the turn's start)."""
    s = option.start_x_m
    return Road(width_m=road.width_m, lanes_each_way=road.lanes_each_way,
                space_ahead_m=option.x_max_m - s, space_behind_m=s - option.x_min_m,
                obstacles=_clip(boxes, option.x_min_m, option.x_max_m, s))


def straight_move(road: Road, vehicle: VehicleParams, to_x_m: float) -> ManeuverTrajectory:
    """Rest to rest along the ego lane from x = 0 to ``to_x_m`` (reverse when negative; the
    forward move is the back-up's profile run backwards in time)."""
    y = road.start_y_m
    if to_x_m < 0:
        res = plan_backup((0.0, y, 0.0), vehicle, distance_m=-to_x_m)
        assert res.trajectory is not None
        return res.trajectory
    res = plan_backup((to_x_m, y, 0.0), vehicle, distance_m=to_x_m)
    assert res.trajectory is not None
    b = res.trajectory
    t = b.t_s[-1] - b.t_s[::-1]
    return ManeuverTrajectory(t, b.x_m[::-1], b.y_m[::-1], b.yaw_rad[::-1], -b.v_mps[::-1],
                              b.steer_rad[::-1], b.accel_mps2[::-1], -b.gear[::-1])


def _sweep_blocker(road: Road, vehicle: VehicleParams, to_x_m: float,
                   boxes: tuple[AreaBox, ...], x_range_m: tuple[float, float] | None = None
                   ) -> str:
    """Why the straight move to ``to_x_m`` cannot be driven ("" when it can): the footprint
    swept along the lane (no margin: the car stands where it stands, and moves straight)
    within ``x_range_m`` (default: the rectangle)."""
    swept = _car_box(road, vehicle, 0.0, to_x_m)
    x_min, _, x_max, _ = road.bounds
    if x_range_m is not None:
        x_min, x_max = x_range_m
    if swept.x_min_m < x_min or swept.x_max_m > x_max:
        return "no room for the straight move"
    for a in boxes:
        if _overlap(a.box, swept):
            return f"the straight move is blocked by {a.name}"
    return ""


def _nearest(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)


def room_start(road: Road, vehicle: VehicleParams, config: TurnaroundConfig, r_lo: float,
               r_hi: float) -> float | None:
    """Where a turn in the room ``r_lo..r_hi`` (road frame [m]) starts: the shift nearest zero
    that gives the obstacle-free rectangle's construction its length, else the middle of
    the room, within the starts where the car fits (None when it fits nowhere)."""
    m = config.edge_margin_m
    first, last = r_lo + vehicle.rear_overhang_m + m, r_hi - vehicle.front_length_m - m
    if first > last:
        return None
    free = Road(road.width_m, road.lanes_each_way, road.space_ahead_m, road.space_behind_m)
    geo = construct(free, vehicle, margin_m=m, max_moves=2 * config.phase_limit)
    e_lo, e_hi = geo.x_range_m(vehicle, m)
    lo_s, hi_s = r_lo - e_lo, r_hi - e_hi
    s = _nearest(0.0, lo_s, hi_s) if lo_s <= hi_s else 0.5 * (lo_s + hi_s)
    return _nearest(s, first, last)


def shift_options(road: Road, vehicle: VehicleParams, config: TurnaroundConfig,
                  x_lo: float, x_hi: float, boxes: tuple[AreaBox, ...]) -> list[TurnOption]:
    """Turning earlier (in the room before a box) and later (in the room after it): per box,
    the turn's start is the shift nearest zero that gives the free road's construction its
    length, else the middle of the room, within the starts where the car fits. Ordered by
    the moves the geometric construction needs in each option's room (the fewest first: a
    room it turns in with fewer moves is solved sooner and gives the shorter turn; one it
    stalls in last), then the smaller shift; at most ``MAX_SHIFT_OPTIONS``."""
    m = config.edge_margin_m
    out: list[TurnOption] = []
    for a in boxes:
        for r_lo, r_hi, when, place in ((x_lo, a.box.x_min_m, "earlier", "before"),
                                        (a.box.x_max_m, x_hi, "later", "after")):
            s = room_start(road, vehicle, config, r_lo, r_hi)
            if s is None:
                continue
            how = ("backing up first" if s < 0 else "driving ahead first") if abs(s) > 1e-3 \
                else "from where it stands"
            out.append(TurnOption(f"turning {abs(s):.1f} m {when} ({how}, {place} {a.name})",
                                  s, r_lo, r_hi, probes=False))

    def moves(o: TurnOption) -> float:
        g = construct(option_road(road, o, boxes), vehicle, margin_m=m,
                      max_moves=2 * config.phase_limit)
        return g.n_moves if g.reached_heading and g.n_moves <= config.phase_limit else math.inf

    out.sort(key=lambda o: (moves(o), abs(o.start_x_m)))
    return out[:MAX_SHIFT_OPTIONS]


def _more_moves(config: TurnaroundConfig, res: TurnaroundResult) -> tuple[int, ...]:
    """The next two odd phase counts after the largest one tried (within phase_limit); none
    when nothing was solved (the start or the room ruled the turn out) or when the
    construction stalled (an obstacle or the room stopped it short of heading pi: more
    moves from its rough seed cost seconds and were not seen to succeed), or when the
    attempts already went beyond ``max_phases`` (to the construction's own count and the
    next)."""
    if not res.attempts or res.geometric_moves is None:
        return ()
    top = max(a.n_phases for a in res.attempts)
    if top > config.max_phases:
        return ()
    return tuple(n for n in (top + 2, top + 4) if n <= config.phase_limit)


def _hit_boxes(tr: ManeuverTrajectory, vehicle: VehicleParams, boxes: tuple[AreaBox, ...]
               ) -> tuple[AreaBox, ...]:
    """The boxes that the footprints along ``tr`` overlap."""
    c = footprint_corners(tr.x_m, tr.y_m, tr.yaw_rad, vehicle)
    swept = shapely.union_all(shapely.polygons(np.concatenate([c, c[:, :1]], axis=1)))
    return tuple(a for a in boxes if swept.intersects(shapely.box(
        a.box.x_min_m, a.box.y_min_m, a.box.x_max_m, a.box.y_max_m)))


# ---- the real road around the rectangle ---------------------------------------------------


class LaneAreas(Protocol):
    """What ``turn_region`` reads of a map: ``rndf.geometry.NetworkGeometry`` (from
    ``network_geometry(net, default_lane_width_m)``) has both."""

    def polygon(self, lane_id: Hashable) -> shapely.Geometry: ...

    def centerline(self, lane_id: Hashable) -> np.ndarray: ...


def _between(a: np.ndarray, b: np.ndarray, max_gap_m: float) -> shapely.Geometry | None:
    """The ground between centrelines ``a`` and ``b`` (N x 2 [m]) where ``b`` runs alongside
    ``a``: quads between ``a``'s samples (every ``JOIN_STEP_M``) and their projections on
    ``b``, where the projection is inside ``b`` and at most ``max_gap_m`` away."""
    if len(a) < 2 or len(b) < 2:
        return None
    la, lb = shapely.LineString(a), shapely.LineString(b)
    n = max(int(math.ceil(la.length / JOIN_STEP_M)), 1) + 1
    pa = shapely.line_interpolate_point(la, np.linspace(0.0, la.length, n))
    d = shapely.line_locate_point(lb, pa)
    xy = shapely.get_coordinates(pa)
    proj = shapely.get_coordinates(shapely.line_interpolate_point(lb, d))
    ok = (np.hypot(*(proj - xy).T) <= max_gap_m) & (d > 1e-6) & (d < lb.length - 1e-6)
    k = np.flatnonzero(ok[:-1] & ok[1:])
    if not len(k):
        return None
    rings = np.stack([xy[k], xy[k + 1], proj[k + 1], proj[k], xy[k]], axis=1)
    return shapely.union_all(shapely.make_valid(shapely.polygons(rings)))


def lanes_region(polygons: Sequence[shapely.Geometry], centerlines: Sequence[np.ndarray] = (),
                 margin_m: float = TURN_REGION_MARGIN_M, max_gap_m: float = JOIN_MAX_GAP_M
                 ) -> shapely.Geometry:
    """The drivable area of a few lanes (map frame): the union of their ``polygons``, the
    ground between every pair of ``centerlines`` (N x 2 [m] each; RNDF lanes of one road
    can lie further apart than their widths), grown by ``margin_m`` [m]."""
    if margin_m < 0 or not math.isfinite(margin_m):
        raise ValueError(f"lanes_region: margin_m must be finite and >= 0, got {margin_m}")
    parts = [p for p in polygons if not p.is_empty]
    lines = [np.asarray(c, dtype=float) for c in centerlines]
    for i in range(len(lines)):
        for j in range(len(lines)):
            if i != j:
                q = _between(lines[i], lines[j], max_gap_m)
                if q is not None:
                    parts.append(q)
    if not parts:
        raise ValueError("lanes_region: no lane polygon")
    return shapely.union_all(parts).buffer(margin_m)


def turn_region(geometry: LaneAreas, lane_ids: Sequence[Hashable],
                margin_m: float = TURN_REGION_MARGIN_M) -> shapely.Geometry:
    """The region to pass to ``TurnaroundBehavior.plan(..., region=...)``: the lanes the
    turn rectangle spans (the ego's lane and every opposing lane of its segment, and any
    lane between them), their polygons and the ground between their centrelines, grown by
    ``margin_m`` [m] (``lanes_region``). ``geometry``: the map's ``NetworkGeometry``."""
    ids = list(lane_ids)
    if not ids:
        raise ValueError("turn_region: no lane ids")
    return lanes_region([geometry.polygon(i) for i in ids],
                        [geometry.centerline(i) for i in ids], margin_m)


@dataclass(frozen=True)
class RegionMiss:
    """Where a plan's swept footprint leaves the region: ``area_m2`` outside, the outside
    part's centroid (``x_m``, ``y_m``, map frame) and the first sample time outside."""

    area_m2: float
    x_m: float
    y_m: float
    t_s: float

    def describe(self) -> str:
        return (f"the footprint leaves the drivable region by {self.area_m2:.2f} m2 near "
                f"({self.x_m:.1f}, {self.y_m:.1f}) at t {self.t_s:.1f} s")


def _centroid(g: shapely.Geometry) -> tuple[float, float]:
    c = g.centroid
    return float(c.x), float(c.y)


def map_footprints(tr: ManeuverTrajectory, frame: RoadFrame, vehicle: VehicleParams,
                   per_step: int = REGION_POSES_PER_STEP) -> tuple[np.ndarray, np.ndarray]:
    """(polygons, times [s]): the car's oriented box at ``per_step`` poses per interval of the
    road-frame trajectory ``tr`` (linear in x, y and unwrapped yaw), in the map frame."""
    n = len(tr.t_s)
    yaw = np.unwrap(np.asarray(tr.yaw_rad))
    if n > 1:
        f = np.arange(per_step) / per_step

        def lerp(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            return np.concatenate([(a[:-1, None] + f * np.diff(a)[:, None]).ravel(), a[-1:]])

        x, y, w, t = lerp(tr.x_m), lerp(tr.y_m), lerp(yaw), lerp(tr.t_s)
    else:
        x, y, w, t = (np.asarray(v, dtype=float) for v in (tr.x_m, tr.y_m, yaw, tr.t_s))
    mx, my = frame.to_map(x, y)
    c = footprint_corners(mx, my, w + frame.yaw_rad, vehicle)
    return shapely.polygons(np.concatenate([c, c[:, :1]], axis=1)), t


def footprint_outside(tr: ManeuverTrajectory, frame: RoadFrame, vehicle: VehicleParams,
                      region: shapely.Geometry) -> RegionMiss | None:
    """Where the swept footprint of ``tr`` (road frame) leaves ``region`` (map frame,
    prepared by the caller); None when it stays inside."""
    polys, t = map_footprints(tr, frame, vehicle)
    inside = shapely.covers(region, polys)
    if bool(np.all(inside)):
        return None
    idx = np.flatnonzero(~inside)
    out = shapely.difference(shapely.union_all(polys[idx]), region)
    if out.is_empty or out.area < REGION_TOLERANCE_M2:
        return None
    each = shapely.area(shapely.difference(polys[idx], region))
    sel = np.flatnonzero(each >= 0.1 * REGION_TOLERANCE_M2)
    first = idx[sel[0]] if len(sel) else idx[int(np.argmax(each))]
    x, y = _centroid(out)
    return RegionMiss(float(out.area), x, y, float(t[first]))


@dataclass(frozen=True)
class StraightPart:
    """The part of the rectangle that lies inside the region, where a turn planned in the
    rectangle stays on the road: road-frame ``x_min_m..x_max_m`` [m], a run of strips of
    ``STRIP_M`` (full width) inside the region, the one around the car, or when the
    rectangle leaves the region beside the car itself (``beside_xy``, map frame) the
    nearest one long enough for the car's diagonal, reached by a straight move (empty,
    ``x_min_m == x_max_m``, when there is none). ``behind_xy`` / ``ahead_xy``: where the
    rectangle leaves the region just behind / ahead of that part (map frame; None where it
    does not)."""

    x_min_m: float
    x_max_m: float
    behind_xy: tuple[float, float] | None
    ahead_xy: tuple[float, float] | None
    beside_xy: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        return self.x_max_m <= self.x_min_m

    @property
    def at_car(self) -> bool:
        """The car stands in the part (the turn may start where it stands)."""
        return self.beside_xy is None and not self.empty

    def describe(self, road: Road) -> str:
        def at(x: float, xy: tuple[float, float]) -> str:
            return (f"{abs(x):.1f} m {'behind' if x < 0 else 'ahead of'} the rear axle, near "
                    f"({xy[0]:.1f}, {xy[1]:.1f})")

        where = []
        if self.beside_xy is not None:
            where.append(f"beside the car itself, near ({self.beside_xy[0]:.1f}, "
                         f"{self.beside_xy[1]:.1f})")
        for x, xy in ((self.x_min_m, self.behind_xy), (self.x_max_m, self.ahead_xy)):
            if xy is not None and not self.empty and xy != self.beside_xy:
                where.append(at(x, xy))
        text = (f"the {road.width_m:.1f} m wide turn rectangle leaves the drivable region "
                + (" and ".join(where) if where else "nowhere"))
        if self.empty:
            text += "; no part of it along the road inside the region holds the car's diagonal"
        elif self.beside_xy is not None:
            text += f"; the nearest part inside it is x {self.x_min_m:.1f}..{self.x_max_m:.1f} m"
        return text


GROWN_M = 1e-3
"""``grown_region``'s growth [m]: a 0.1 m strip inside it leaves the region by less than
about ``REGION_TOLERANCE_M2``."""


def grown_region(region: shapely.Geometry) -> shapely.Geometry:
    """``region`` grown by ``GROWN_M``, prepared (for ``straight_part``'s ``grown``)."""
    out = region.buffer(GROWN_M)
    shapely.prepare(out)
    return out


def straight_part(road: Road, frame: RoadFrame, vehicle: VehicleParams,
                  region: shapely.Geometry, x_lo_m: float, x_hi_m: float,
                  margin_m: float = 0.0, grown: shapely.Geometry | None = None
                  ) -> StraightPart:
    """How far behind and ahead of the car the rectangle (kerb to kerb, between ``x_lo_m``
    and ``x_hi_m``) stays inside ``region`` (map frame, prepared by the caller): the road is
    straight enough there for a turn planned in the rectangle to stay on it. Where the
    rectangle leaves the region beside the car, the nearest run of strips inside it at least
    the car's diagonal (with ``margin_m`` on every side) long. ``grown``: ``region`` grown by
    ``GROWN_M`` and prepared (``grown_region``): a strip inside it counts as inside (faster
    than measuring the area each strip leaves ``region`` by)."""
    n = max(int(math.ceil((x_hi_m - x_lo_m) / STRIP_M - 1e-9)), 1)
    e = np.linspace(x_lo_m, x_hi_m, n + 1)
    x0, x1 = e[:-1], e[1:]
    rx = np.stack([x0, x1, x1, x0, x0], axis=1)
    ry = np.broadcast_to(np.array([0.0, 0.0, road.width_m, road.width_m, 0.0]), rx.shape)
    mx, my = frame.to_map(rx, ry)
    strips = shapely.polygons(np.stack([mx, my], axis=-1))
    ok = shapely.covers(region if grown is None else grown, strips)
    if grown is None and not np.all(ok):
        bad = np.flatnonzero(~ok)
        ok[bad] = shapely.area(shapely.difference(strips[bad], region)) < REGION_TOLERANCE_M2

    def leaves(k: int) -> tuple[float, float] | None:
        return _centroid(shapely.difference(strips[k], region)) if 0 <= k < n else None

    car_lo, car_hi = -vehicle.rear_overhang_m, vehicle.front_length_m
    where = np.flatnonzero((x1 > car_lo) & (x0 < car_hi))
    if np.all(ok[where]):
        i0, i1 = int(where[0]), int(where[-1])
        while i0 > 0 and ok[i0 - 1]:
            i0 -= 1
        while i1 < n - 1 and ok[i1 + 1]:
            i1 += 1
        return StraightPart(float(e[i0]), float(e[i1 + 1]), leaves(i0 - 1), leaves(i1 + 1))
    beside = leaves(int(where[~ok[where]][0]))
    # the runs of strips inside the region, the nearest one that holds the diagonal
    edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    need = math.hypot(vehicle.length_m + 2 * margin_m, vehicle.width_m + 2 * margin_m)
    runs = [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)
            if e[b + 1] - e[a] >= need]
    if not runs:
        return StraightPart(0.0, 0.0, None, None, beside)
    a, b = min(runs, key=lambda r: max(e[r[0]] - car_hi, car_lo - e[r[1] + 1], 0.0))
    return StraightPart(float(e[a]), float(e[b + 1]), leaves(a - 1), leaves(b + 1), beside)


def _within(option: TurnOption, lo: float, hi: float, vehicle: VehicleParams,
            margin_m: float) -> TurnOption | None:
    """``option`` limited to ``lo..hi`` (None when its start no longer holds the car)."""
    s = option.start_x_m
    if s - vehicle.rear_overhang_m - margin_m < lo or s + vehicle.front_length_m + margin_m > hi:
        return None
    return replace(option, x_min_m=max(option.x_min_m, lo), x_max_m=min(option.x_max_m, hi))


# ---- elsewhere along the lane ----------------------------------------------------------

REGION_MARGIN_M = 0.25
"""``TurnaroundBehavior.region_margin_m``'s default [m]: the controller overshoots a cusp by
a few decimetres."""
START_SLACK_M = 0.3
"""``with_margin``: the ground this close to the car's footprint where it stands is usable
without the margin [m] (the turn starts where the car is)."""
MAX_BACKUP_M = 30.0
"""``TurnaroundBehavior.max_backup_m``'s default [m]."""
MAX_AHEAD_M = 15.0
"""``TurnaroundBehavior.max_ahead_m``'s default [m]."""
MAX_STATIONS = 3
"""``TurnaroundBehavior.max_stations``'s default."""
LEAD_STEP_M = 0.5
"""``lead_stop`` looks for the lead every this far along a forward run [m]."""
LEAD_GAP_M = 6.0
"""``TurnaroundBehavior.lead_gap_m``'s default [m]: the controller's ACC stops the car its
standstill gap (5 m) plus its creep margin (0.5 m) short of a stopped lead on the path."""
STATION_STEP_M = 1.0
"""The spacing of the places along the lane that ``turn_stations`` rates [m]."""
STATION_SPREAD_M = 3.0
"""Places closer together than this along the lane are not both tried [m]."""
MOVE_COST_S = 6.0
"""``turn_stations``' rating: the time one more move of the turn costs, against the drive
to the place at ``APPROACH_SPEED_MPS`` [s]."""
STATION_ROOM_M = 25.0
"""The longest space ahead of a place along the lane that ``turn_stations`` rates [m] (a
K-turn needs far less)."""
APPROACH_SPEED_MPS = 1.0
"""The average speed of the drive to a place along the lane [m/s] (the rating's)."""
APPROACH_BLEND_M = 8.0
"""The drive to a place along the lane leaves the car's own line for the lane's centreline
over at most this length [m]."""
APPROACH_MAX_CURVATURE_SHARE = 0.9
"""The drive to a place along the lane curves at most this share of 1 / R_min."""
APPROACH_CLEAR_M = 0.3
"""The drive to a place along the lane keeps this far from static obstacles [m]."""


def with_margin(region: shapely.Geometry, margin_m: float, ego: EgoState,
                vehicle: VehicleParams) -> shapely.Geometry:
    """``region`` shrunk by ``margin_m`` [m], plus the part of it within ``START_SLACK_M`` of
    the car's footprint where it stands (a car parked near the edge may still turn from
    there, with less margin where it starts)."""
    c = footprint_corners(np.array([ego.x_m]), np.array([ego.y_m]), np.array([ego.yaw_rad]),
                          vehicle)
    near = shapely.Polygon(c[0]).buffer(START_SLACK_M).intersection(region)
    out = shapely.union_all([region.buffer(-margin_m), near])
    shapely.prepare(out)
    return out


def lane_paths_region(lanes: Sequence[tuple[np.ndarray, float]],
                      margin_m: float = TURN_REGION_MARGIN_M) -> shapely.Geometry:
    """The drivable area of a few lanes given as (smooth centreline N x 2 [m], width [m]):
    each centreline buffered by half its width (flat ends), the ground between the
    centrelines, grown by ``margin_m`` (``lanes_region``). With the corner-filleted lane
    paths the car drives (``DrivePlanner.lane_path``) this is the road the simulator checks
    (its outer edge in a bend follows the fillet, inside the polygon of the raw
    waypoints)."""
    if not lanes:
        raise ValueError("lane_paths_region: no lanes")
    polys, lines = [], []
    for xy, width in lanes:
        xy = np.asarray(xy, dtype=float)
        if len(xy) < 2 or not width > 0:
            continue
        polys.append(shapely.LineString(xy).buffer(0.5 * width, cap_style="flat"))
        lines.append(xy)
    return lanes_region(polys, lines, margin_m)


@dataclass(frozen=True)
class TurnStation:
    """A place along the lane to turn at: the car drives ``distance_m`` back along the lane
    (negative: ahead) on ``path`` (in the direction of travel) and turns from the pose
    (``x_m``, ``y_m``, ``yaw_rad``: the lane's centre and heading there) with ``request``'s
    rectangle; the geometric construction needs ``moves`` there."""

    distance_m: float
    x_m: float
    y_m: float
    yaw_rad: float
    path: ReferencePath
    request: TurnaroundRequest
    moves: int

    @property
    def name(self) -> str:
        how = "backing up" if self.distance_m > 0 else "driving ahead"
        return f"{abs(self.distance_m):.0f} m {how} along the lane first"


def approach_path(lane: ReferencePath, ego: EgoState, distance_m: float
                  ) -> ReferencePath | None:
    """The drive from the car's pose ``distance_m`` [m] back along ``lane`` (negative: ahead)
    in the direction of travel: it leaves the car's own line (its heading, straight back or
    ahead) for the lane's centreline with a smoothstep blend over at most
    ``APPROACH_BLEND_M`` and ends on the centreline. None when that place is off the lane's
    ends."""
    s0 = lane.project(ego.x_m, ego.y_m).s_m
    sign = 1.0 if distance_m > 0 else -1.0
    length = abs(distance_m)
    s1 = s0 - sign * length
    if length < 0.5 or s1 < 0.0 or s1 > lane.length_m:
        return None
    u = np.linspace(0.0, length, max(int(math.ceil(length / 0.25)), 2) + 1)
    s = s0 - sign * u
    lx, ly = np.interp(s, lane.s_m, lane.x_m), np.interp(s, lane.s_m, lane.y_m)
    c, sn = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    cx, cy = ego.x_m - sign * c * u, ego.y_m - sign * sn * u
    t = np.clip(u / min(APPROACH_BLEND_M, length), 0.0, 1.0)
    w = t * t * (3.0 - 2.0 * t)
    pts = np.column_stack([(1.0 - w) * cx + w * lx, (1.0 - w) * cy + w * ly])
    return ReferencePath.from_points(pts, ds_m=0.25)


def _approach_blocked(path: ReferencePath, reverse: bool, vehicle: VehicleParams,
                      region: shapely.Geometry, statics: shapely.Geometry | None) -> bool:
    """Whether the drive along ``path`` curves too sharply, leaves ``region`` or comes within
    ``APPROACH_CLEAR_M`` of ``statics``."""
    if float(np.max(np.abs(path.kappa_1pm))) > \
            APPROACH_MAX_CURVATURE_SHARE / vehicle.min_turn_radius_m:
        return True
    yaw = np.asarray(path.yaw_rad) + (math.pi if reverse else 0.0)
    c = footprint_corners(np.asarray(path.x_m), np.asarray(path.y_m), yaw, vehicle)
    polys = shapely.polygons(np.concatenate([c, c[:, :1]], axis=1))
    outside = shapely.area(shapely.difference(polys, region))
    if float(np.max(outside)) >= REGION_TOLERANCE_M2:
        return True
    return statics is not None and bool(np.any(shapely.intersects(polys, statics)))


def _station_request(request: TurnaroundRequest, distance_m: float) -> TurnaroundRequest:
    """``request`` for a turn ``distance_m`` back along the lane: the space ahead grows by the
    distance (at most ``STATION_ROOM_M``; the blockage's boxes and the region cut it)."""
    ahead = min(request.space_ahead_m + distance_m, max(STATION_ROOM_M, request.space_ahead_m))
    return replace(request, space_ahead_m=max(ahead, 1.0))


def turn_stations(request: TurnaroundRequest, ego: EgoState, obstacles: Sequence[ObstacleBox],
                  region: shapely.Geometry, lane: ReferencePath, vehicle: VehicleParams,
                  config: TurnaroundConfig, max_backup_m: float, max_ahead_m: float
                  ) -> list[TurnStation]:
    """The places along ``lane`` (every ``STATION_STEP_M`` up to ``max_backup_m`` back and
    ``max_ahead_m`` ahead) where a turn fits, best first: the rectangle of ``request``,
    aligned with the lane there (its space ahead grown by the distance backed up), is cut to
    the part of it inside ``region`` and before / after the static obstacles across it
    (``usable_range``, ``straight_part``); the geometric construction must reach the
    opposing heading in that room within ``phase_limit`` moves, and the drive there must be
    clear (``approach_path``, ``_approach_blocked``). Rated by moves x ``MOVE_COST_S`` plus
    the drive's length at ``APPROACH_SPEED_MPS``; places closer than ``STATION_SPREAD_M``
    to a better one are dropped."""
    s0 = lane.project(ego.x_m, ego.y_m).s_m
    statics = [ob for ob in obstacles if ob.speed_mps <= STATIC_MAX_SPEED_MPS]
    static_area = shapely.union_all([shapely.Polygon(ob.corners_xy()) for ob in statics]
                                    ).buffer(APPROACH_CLEAR_M) if statics else None
    m = config.edge_margin_m
    grown = grown_region(region)
    rated: list[tuple[float, float, float, int]] = []
    n_back = int(max_backup_m // STATION_STEP_M)
    n_ahead = int(max_ahead_m // STATION_STEP_M)
    for k in [*range(1, n_back + 1), *(-j for j in range(1, n_ahead + 1))]:
        d = k * STATION_STEP_M
        s1 = s0 - d
        if s1 < 0.0 or s1 > lane.length_m:
            continue
        x, y, yaw, _ = lane.sample(s1)
        req = _station_request(request, d)
        try:
            road, frame = road_for(req, replace(ego, x_m=x, y_m=y, yaw_rad=yaw))
        except ValueError:
            continue
        x_lo, x_hi, boxes = usable_range(road, turn_area_boxes(statics, road, frame), vehicle)
        part = straight_part(road, frame, vehicle, region, x_lo, x_hi, m, grown)
        if not part.at_car:
            continue
        lo, hi = part.x_min_m, part.x_max_m
        if hi <= vehicle.front_length_m + m or -lo <= vehicle.rear_overhang_m + m:
            continue
        room = Road(road.width_m, road.lanes_each_way, hi, -lo, _clip(boxes, lo, hi, 0.0))
        geo = construct(room, vehicle, margin_m=m, max_moves=2 * config.phase_limit)
        if not geo.reached_heading or geo.n_moves > config.phase_limit:
            continue
        cost = geo.n_moves * MOVE_COST_S + abs(d) / APPROACH_SPEED_MPS
        rated.append((cost, d, yaw, geo.n_moves))
    rated.sort()
    out: list[TurnStation] = []
    for _cost, d, yaw, moves in rated:
        if any(abs(d - o.distance_m) < STATION_SPREAD_M for o in out):
            continue
        path = approach_path(lane, ego, d)
        if path is None or _approach_blocked(path, d > 0, vehicle, region, static_area):
            continue
        req = _station_request(request, d)
        out.append(TurnStation(d, float(path.x_m[-1]), float(path.y_m[-1]), yaw, path, req,
                               moves))
    return out


class TurnaroundBehavior:
    """Plans turnarounds (the OCPs are cached inside ``maneuvers`` per phase count)."""

    def __init__(self, vehicle: VehicleParams, config: TurnaroundConfig | None = None,
                 lat_accel_mps2: float = 2.0, *, region_margin_m: float = REGION_MARGIN_M,
                 max_backup_m: float = MAX_BACKUP_M, max_ahead_m: float = MAX_AHEAD_M,
                 max_stations: int = MAX_STATIONS, lead_gap_m: float = LEAD_GAP_M) -> None:
        for name, v in (("region_margin_m", region_margin_m), ("max_backup_m", max_backup_m),
                        ("max_ahead_m", max_ahead_m)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"TurnaroundBehavior: {name} must be finite and >= 0, got {v}")
        if max_stations < 0:
            raise ValueError(f"TurnaroundBehavior: max_stations must be >= 0, got {max_stations}")
        self.vehicle = vehicle
        self.config = config or DEFAULT_TURNAROUND_CONFIG
        self.lat_accel_mps2 = lat_accel_mps2
        self.region_margin_m = region_margin_m
        """Kept between the plan's footprint and the region's edge where the road allows it
        (the controller overshoots cusps by a few decimetres); less when it does not [m]."""
        self.max_backup_m = max_backup_m
        """How far back along the lane a turn may start when none fits where the car
        stands [m]."""
        self.max_ahead_m = max_ahead_m
        """How far ahead along the lane (towards the blockage) a turn may start [m]."""
        self.max_stations = max_stations
        """Places along the lane tried at most per margin (the best first)."""
        self.lead_gap_m = lead_gap_m
        """A straight move ahead or a drive along the lane must end at least this far before
        a static obstacle on its path (``lead_stop``) [m]."""
        self.last: TurnaroundResult | None = None
        self.tried: tuple[str, ...] = ()
        """The options of the last ``plan``, in order, each with its outcome."""
        self._work: int | None = None
        """What the alternatives of the running ``plan`` may still spend (None before its
        first attempt; ``ALTERNATIVES_WORK`` after it)."""
        self._memo: dict[tuple[object, ...], TurnaroundResult] = {}
        """The solves of the running ``plan`` by problem (a later pass reuses them)."""

    def plan(self, request: TurnaroundRequest, ego: EgoState,
             obstacles: Sequence[ObstacleBox] = (), *,
             region: shapely.Geometry | None = None,
             lane: ReferencePath | None = None) -> BehaviorPlan:
        """One run per move; a typed failure, with the reason, when no turnaround is found.

        obstacles: map-frame boxes in or near the turn area (and along the lane behind the
        car, up to ``max_backup_m``); the static ones (speed <= ``STATIC_MAX_SPEED_MPS``)
        are avoided, the others ignored (traffic is the CIM's).
        region: the drivable area near the car, map frame (``turn_region`` /
        ``lane_paths_region``); the plan's swept footprint lies inside it, ``region_margin_m``
        inside it where a turn fits so, else on it. None: the rectangle alone.
        lane: the ego lane's centreline in the direction of travel (map frame). Given with
        the region, a turn that fits nowhere from where the car stands is looked for at other
        places along the lane (``turn_stations``: up to ``max_backup_m`` back, up to
        ``max_ahead_m`` ahead, where the rectangle aligned with the lane there lies on the
        road, the fewest moves and the shortest way there first): the plan's first run
        drives there along the lane (``approach_path``: clear of the static obstacles, inside
        the region), the turn's moves follow.

        The order, cheap first: ``region_margin_m`` inside the region, the turn from where
        the car stands (``_plan_here(quick=True)``: the rectangle, a shorter one where the road
        bends) then at most ``max_stations`` places along the lane; the same on the region
        itself; then from where the car stands with every alternative (more moves, turning
        earlier or later around obstacles). The work is bounded: the first attempt has its
        own caps, everything after it shares ``ALTERNATIVES_WORK`` (a problem already solved
        in an earlier pass is not solved again).
        """
        self._work, self._memo = None, {}
        try:
            return self._plan_passes(request, ego, obstacles, region, lane)
        finally:
            self._memo = {}

    def _plan_passes(self, request: TurnaroundRequest, ego: EgoState,
                     obstacles: Sequence[ObstacleBox], region: shapely.Geometry | None,
                     lane: ReferencePath | None) -> BehaviorPlan:
        """``plan``'s passes (see there)."""
        passes = [(self.region_margin_m, True)] if region is not None \
            and self.region_margin_m > 0 else []
        passes += [(0.0, True), (0.0, False)]
        tried: list[str] = []
        solve_s = 0.0
        first: BehaviorPlan | None = None
        places = 0
        for k, (margin, quick) in enumerate(passes):
            reg = region if region is None or margin <= 0 else with_margin(
                region, margin, ego, self.vehicle)
            note = f" ({margin:.2f} m inside the drivable region)" if margin > 0 else ""
            # the first pass's options as _plan_here names them; the later ones say which
            prefix = "" if k == 0 else \
                "here, on the region itself: " if quick else "here, around the obstacles: "
            res = self._plan_here(request, ego, obstacles, region=reg, quick=quick)
            solve_s += res.solve_time_s
            tried.extend(f"{prefix}{t}" for t in self.tried)
            if res.success:
                self.tried = tuple(tried)
                return replace(res, solve_time_s=solve_s)
            first = first if first is not None and quick else res
            if reg is None or lane is None or self.max_stations == 0 or not quick:
                continue
            stations = turn_stations(request, ego, obstacles, reg, lane, self.vehicle,
                                     self.config, self.max_backup_m, self.max_ahead_m)
            if not stations:
                tried.append(f"along the lane{note}: no place within {self.max_backup_m:.0f} m "
                             f"back or {self.max_ahead_m:.0f} m ahead where the road is "
                             "straight and wide enough for a turn, reached clear of obstacles")
            for st in stations[:self.max_stations]:
                places += 1
                here = replace(ego, x_m=st.x_m, y_m=st.y_m, yaw_rad=st.yaw_rad, v_mps=0.0,
                               steer_rad=0.0)
                res = self._plan_here(st.request, here, obstacles, region=reg, quick=True)
                solve_s += res.solve_time_s
                tried.extend(f"{st.name}{note}: {t}" for t in self.tried)
                if res.success:
                    res = self._approached(res, st, solve_s, note)
                    held = self.lead_stop(res.runs[:1], obstacles)
                    if not held:
                        self.tried = tuple(tried)
                        return res
                    tried.append(f"{st.name}{note}: {held}")
        self.tried = tuple(tried)
        assert first is not None
        if lane is None or region is None:
            return replace(first, solve_time_s=solve_s)
        return replace(first, solve_time_s=solve_s, message=(
            f"turnaround: no turn fits where the car stands nor at {places} place(s) along "
            f"the lane (up to {self.max_backup_m:.0f} m back, {self.max_ahead_m:.0f} m ahead); "
            f"where it stands: {first.message.removeprefix('turnaround: ')[:400]}; "
            f"tried: {'; '.join(tried)}"))

    def lead_stop(self, runs: Sequence[DriveRun], obstacles: Sequence[ObstacleBox]) -> str:
        """Why a forward run of ``runs`` would not be driven to its end ("" when every one
        would): a static obstacle on its path ahead (``pipeline.lead_on_path``: beyond the
        end along the end's tangent too) is the controller's stopped lead, and its ACC holds
        the car ``lead_gap_m`` short of it."""
        statics = [ob for ob in obstacles if ob.speed_mps <= STATIC_MAX_SPEED_MPS]
        if not statics:
            return ""
        front = self.vehicle.length_m - self.vehicle.rear_overhang_m
        for k, run in enumerate(runs):
            if run.gear is not Gear.DRIVE:
                continue
            end = run.path.length_m
            for s_m in np.append(np.arange(0.0, end - 0.05, LEAD_STEP_M), end - 0.05):
                lead, lead_id = lead_on_path(run, max(float(s_m), 0.0), front,
                                             self.vehicle.width_m, statics)
                short = end - s_m - (lead.gap_m - self.lead_gap_m) if lead is not None else 0.0
                if short > 0.05:
                    return (f"move {k + 1} would be held {short:.1f} m short of its end by "
                            f"static obstacle {lead_id!r} on its path (the controller stops "
                            f"{self.lead_gap_m:.1f} m short of a stopped lead)")
        return ""

    def _straight_run(self, ego: EgoState, distance_m: float) -> DriveRun:
        """The forward run straight ahead of the car by ``distance_m`` [m] (map frame)."""
        c, sn = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
        path = ReferencePath.from_points(np.array([[ego.x_m, ego.y_m],
                                                   [ego.x_m + c * distance_m,
                                                    ego.y_m + sn * distance_m]]), ds_m=0.5)
        return make_run(path, Gear.DRIVE, self.config.max_speed_mps, self.lat_accel_mps2)

    def _approached(self, res: BehaviorPlan, st: TurnStation, solve_s: float, note: str
                    ) -> BehaviorPlan:
        """The turn at station ``st`` with the drive there along the lane as its first move
        (the moves' marks renumbered)."""
        gear = Gear.REVERSE if st.distance_m > 0 else Gear.DRIVE
        cap = self.vehicle.max_reverse_speed_mps if gear is Gear.REVERSE \
            else self.config.max_speed_mps
        kind = res.detail or "k_turn"
        n = len(res.runs) + 1
        first = make_run(st.path, gear, cap, self.lat_accel_mps2,
                         (Mark(0.0, "turnaround", f"{kind} move 1/{n}", st.path.length_m,
                               "left"),))
        runs = [first]
        for k, run in enumerate(res.runs):
            marks = tuple(replace(m, label=f"{kind} move {k + 2}/{n}")
                          if m.kind == "turnaround" else m for m in run.marks)
            runs.append(replace(run, marks=marks))
        msg = res.message.replace(f"in {len(res.runs)} move(s)", f"in {n} move(s)", 1)
        return replace(res, runs=tuple(runs), solve_time_s=solve_s,
                       message=f"{msg}, {st.name}{note}")

    def _plan_here(self, request: TurnaroundRequest, ego: EgoState,
                   obstacles: Sequence[ObstacleBox] = (), *,
                   region: shapely.Geometry | None = None, quick: bool = False
                   ) -> BehaviorPlan:
        """The turn from where the car stands: one run per move (see the module docstring);
        a typed failure when no turnaround is feasible or the solution leaves the rectangle.

        obstacles: map-frame boxes in or near the turn area; the static ones (speed <=
        ``STATIC_MAX_SPEED_MPS``) are avoided, the others ignored (traffic is the CIM's).
        region: the drivable area near the car, map frame (``turn_region``); when given the
        plan's swept footprint lies inside it (``shapely.prepare`` is applied to it). None:
        the rectangle alone.

        quick: only the rectangle and, where the road bends, the shorter one around the car;
        no more moves, no turning earlier or later (the caller tries places along the lane
        first).

        The work is bounded: at most 1 + 1 (shorter rectangle) + 1 (more moves) +
        ``MAX_SHIFT_OPTIONS`` calls of ``plan_turnaround``, each with its attempt count and
        iteration caps; the alternatives skip the phase counts below the construction's.
        """
        self.tried = ()
        try:
            road, frame = road_for(request, ego)
        except ValueError as exc:
            return failed(BehaviorStatus.INVALID, f"turnaround road: {exc}")
        every = turn_area_boxes(obstacles, road, frame)
        x_lo, x_hi, boxes = usable_range(road, every, self.vehicle)
        if len(boxes) > self.config.max_obstacles:
            boxes = merge_boxes(boxes, MAX_OBSTACLE_SLOTS, _car_box(road, self.vehicle))
        config = self.config if len(boxes) <= self.config.max_obstacles else replace(
            self.config, max_obstacles=MAX_OBSTACLE_SLOTS)
        free_area = Road(road.width_m, road.lanes_each_way, road.space_ahead_m,
                         road.space_behind_m, tuple(a.box for a in every)).region()
        if region is not None:
            shapely.prepare(region)
            c = footprint_corners(np.array([ego.x_m]), np.array([ego.y_m]),
                                  np.array([ego.yaw_rad]), self.vehicle)
            here = shapely.Polygon(c[0])
            off = here.difference(region)
            if off.area >= REGION_TOLERANCE_M2:
                x, y = _centroid(off)
                return failed(BehaviorStatus.INFEASIBLE,
                              f"turnaround: the car where it stands is not inside the drivable "
                              f"region ({off.area:.2f} m2 outside near ({x:.1f}, {y:.1f}))")
        m = config.edge_margin_m
        tried: list[str] = []
        solve_s = 0.0
        fail: BehaviorPlan | None = None  # the first option's failure
        base: TurnaroundResult | None = None  # the last turn from where the car stands
        miss: tuple[str, RegionMiss] | None = None  # the first plan that left the region
        straight: StraightPart | None = None
        lo, hi = x_lo, x_hi  # the road-frame range the options turn in

        def capped(option: TurnOption, oroad: Road) -> int | None | str:
            """The iteration cap of ``option`` within the work left (``self._work``, shared
            by the calls of one ``plan``): the option's own for the first attempt (None:
            ``plan_turnaround``'s caps), a reason string when too little is left."""
            work = self._work
            if work is None:
                return option.iterations
            geo = construct(oroad, self.vehicle, margin_m=m, max_moves=2 * config.phase_limit)
            n = geo.n_moves if geo.reached_heading else None
            counts = list(option.phase_counts or phase_sequence(config, n, option.probes))
            if oroad.opposing_distance_m >= 2.0 * self.vehicle.min_turn_radius_m:
                counts.append(1)
            if not counts:
                return option.iterations  # nothing to solve: plan_turnaround says why
            cap = min(option.iterations or config.max_iterations, work // sum(counts))
            if cap < MIN_ALTERNATIVE_ITERATIONS:
                return (f"not solved: the alternatives' work budget ({ALTERNATIVES_WORK} "
                        f"iteration-phases) is spent")
            return cap

        def attempt(option: TurnOption) -> tuple[BehaviorPlan | None, RegionMiss | None]:
            """The plan of ``option`` (None when it fails, recorded in ``tried``) and where
            a plan feasible in the rectangle leaves the region."""
            nonlocal solve_s, fail, base
            blocker = _sweep_blocker(road, self.vehicle, option.start_x_m, boxes,
                                     (x_lo, x_hi)) if option.start_x_m else ""
            if not blocker and option.start_x_m > 0:
                blocker = self.lead_stop([self._straight_run(ego, option.start_x_m)], obstacles)
            if blocker:
                tried.append(f"{option.name}: {blocker}")
                return None, None
            oroad = option_road(road, option, boxes)
            key = (oroad, config, option.phase_counts, option.probes)
            res = self._memo.get(key)  # the same problem in an earlier pass: not solved again
            if res is None:
                cap = capped(option, oroad)
                if isinstance(cap, str):
                    tried.append(f"{option.name}: {cap}")
                    return None, None
                res = plan_turnaround(oroad, self.vehicle, config,
                                      phase_counts=option.phase_counts, iterations=cap,
                                      probes=option.probes)
                self._memo[key] = res
                self._work = ALTERNATIVES_WORK if self._work is None else self._work - sum(
                    a.iterations * a.n_phases for a in res.attempts)
                solve_s += res.solve_time_s
            if option.base:
                base = res
            self.last = res
            if not res.feasible or res.trajectory is None:
                why = res.reason or res.result.message
                tried.append(f"{option.name}: {why}")
                fail = fail or failed(BehaviorStatus.SOLVER_FAILED, f"turnaround: {why}")
                return None, None
            tr = res.trajectory
            tr = ManeuverTrajectory(tr.t_s, tr.x_m + option.start_x_m, tr.y_m, tr.yaw_rad,
                                    tr.v_mps, tr.steer_rad, tr.accel_mps2, tr.gear)
            if option.start_x_m:
                pre = straight_move(road, self.vehicle, option.start_x_m)
                tr = ManeuverTrajectory.concatenate([pre, tr.shifted(float(pre.t_s[-1]))])
            viol = check_feasibility(tr, self.vehicle, free_area)
            if viol:
                tried.append(f"{option.name}: {viol[0].message}")
                fail = fail or failed(BehaviorStatus.INFEASIBLE,
                                      f"turnaround: {viol[0].message}", trajectory=tr)
                return None, None
            out = None if region is None else footprint_outside(tr, frame, self.vehicle, region)
            if out is not None:
                tried.append(f"{option.name}: {out.describe()}")
                fail = fail or failed(BehaviorStatus.INFEASIBLE, f"turnaround: {out.describe()}",
                                      trajectory=tr)
                return None, out
            note = "" if option.name == "as requested" else f", {option.name}"
            if every:
                note += f", clear of static obstacle(s) {', '.join(a.name for a in every)}"
            tried.append(f"{option.name}: ok")
            return self._runs(tr, frame, res, note, solve_s), None

        queue = [TurnOption("as requested", 0.0, x_lo, x_hi, base=True)]
        stages = [] if quick else ["more", "shifts"]
        while queue or stages:
            if not queue:
                stage = stages.pop(0)
                if stage == "more" and (every or straight is not None) and base is not None \
                        and not base.feasible:
                    more = _more_moves(config, base)
                    if more:
                        queue = [TurnOption(f"more moves ({', '.join(map(str, more))})", 0.0,
                                            lo, hi, more, MORE_MOVES_ITERATIONS)]
                elif stage == "shifts" and boxes:
                    queue = shift_options(road, self.vehicle, config, lo, hi, boxes)
                continue
            option = queue.pop(0)
            name = option.name
            plan, out = attempt(option)
            if plan is not None:
                self.tried = tuple(tried)
                return plan
            if out is None or straight is not None:
                continue
            # the rectangle is straight, the road is not: the part of it that stays inside
            miss = (name, out)
            assert region is not None
            straight = straight_part(road, frame, self.vehicle, region, x_lo, x_hi, m)
            if straight.empty:
                tried.append(f"a shorter rectangle: {straight.describe(road)}")
                continue
            lo, hi = straight.x_min_m, straight.x_max_m
            rest = [o for o in (_within(q, lo, hi, self.vehicle, m) for q in queue) if o]
            part = f"x {lo:.1f}..{hi:.1f} m, the part of the road straight enough for it"
            short = [TurnOption(f"in a shorter rectangle ({part})", 0.0, lo, hi,
                                probes=False, base=True)] if straight.at_car else []
            s0 = None if quick else room_start(road, self.vehicle, config, lo, hi)
            if s0 is not None and abs(s0) > 1e-3:
                how = "earlier, backing up first" if s0 < 0 else "later, driving ahead first"
                short.append(TurnOption(f"turning {abs(s0):.1f} m {how}, in a shorter "
                                        f"rectangle ({part})", s0, lo, hi, probes=False))
            queue = short + ([] if quick else rest)
        self.tried = tuple(tried)
        if miss is not None:
            assert straight is not None
            names = ", ".join(a.name for a in every)
            return failed(BehaviorStatus.INFEASIBLE,
                          f"turnaround: the road is not wide or straight enough here for a turn "
                          f"inside the drivable region: {straight.describe(road)}; "
                          f"{miss[0]}: {miss[1].describe()}"
                          + (f"; static obstacle(s) {names} in the turn area" if every else "")
                          + f"; tried: {'; '.join(tried)}", solve_s)
        if not every:
            assert fail is not None
            return replace(fail, solve_time_s=solve_s)
        return self._blocked(road, every, tried, solve_s)

    def _blocked(self, road: Road, every: tuple[AreaBox, ...], tried: list[str],
                 solve_s: float) -> BehaviorPlan:
        """The failure with static obstacles: the obstacles that the turn planned without
        them would hit (all of them when it hits none), or the road's own reason."""
        free = plan_turnaround(Road(road.width_m, road.lanes_each_way, road.space_ahead_m,
                                    road.space_behind_m), self.vehicle, self.config)
        solve_s += free.solve_time_s
        if not free.feasible or free.trajectory is None:
            return failed(BehaviorStatus.SOLVER_FAILED,
                          f"turnaround: {free.reason or free.result.message} (even without the "
                          f"static obstacle(s) {', '.join(a.name for a in every)})", solve_s)
        hit = _hit_boxes(free.trajectory, self.vehicle, every) or every
        where = "; ".join(f"{a.name} at x {a.box.x_min_m:.1f}..{a.box.x_max_m:.1f} m, "
                          f"y {a.box.y_min_m:.1f}..{a.box.y_max_m:.1f} m" for a in hit)
        return failed(BehaviorStatus.INFEASIBLE,
                      f"turnaround blocked by static obstacle(s) {', '.join(a.name for a in hit)} "
                      f"in the turn area ({where}, road frame); tried: {'; '.join(tried)}", solve_s)

    def _runs(self, tr: ManeuverTrajectory, frame: RoadFrame, res: TurnaroundResult, note: str,
              solve_s: float) -> BehaviorPlan:
        """The drive runs of the road-frame trajectory ``tr``, one per move."""
        xm, ym = frame.to_map(np.asarray(tr.x_m), np.asarray(tr.y_m))
        kind = "u_turn" if res.kind is TurnaroundKind.U_TURN else "k_turn"
        runs: list[DriveRun] = []
        moves = split_moves(tr)
        for k, (i0, i1, gear) in enumerate(moves):
            path = move_path(xm[i0:i1 + 1], ym[i0:i1 + 1],
                             np.asarray(tr.yaw_rad[i0:i1 + 1]) + frame.yaw_rad,
                             np.asarray(tr.steer_rad[i0:i1 + 1]), gear,
                             self.vehicle.wheelbase_m)
            if path is None:
                continue
            g = Gear.DRIVE if gear > 0 else Gear.REVERSE
            cap = self.config.max_speed_mps if gear > 0 else self.vehicle.max_reverse_speed_mps
            v_move = np.abs(np.asarray(tr.v_mps[i0:i1 + 1]))
            cap = min(cap, float(np.max(v_move)) + 0.5)
            run = make_run(path, g, cap, self.lat_accel_mps2,
                           (Mark(0.0, "turnaround", f"{kind} move {k + 1}/{len(moves)}",
                                 path.length_m, "left"),))
            # no faster along the move than the OCP planned (plus PLAN_SPEED_MARGIN_MPS, at
            # least MIN_MOVE_CAP_MPS to set off): its steering turns at the car's rate limit
            # per second, so a car driving the path faster than planned reaches the full-lock
            # arc with the wheels still coming round (0.4 m outside it)
            seg = np.hypot(np.diff(xm[i0:i1 + 1]), np.diff(ym[i0:i1 + 1]))
            s_tr = np.concatenate([[0.0], np.cumsum(seg)])
            along = np.maximum(np.interp(run.path.s_m, s_tr, v_move) + PLAN_SPEED_MARGIN_MPS,
                               MIN_MOVE_CAP_MPS)
            runs.append(replace(run, v_cap_mps=np.minimum(run.v_cap_mps, along)))
        if not runs:
            return failed(BehaviorStatus.INVALID, "turnaround trajectory has no moves")
        return BehaviorPlan(BehaviorStatus.OK, tuple(runs), tr, solve_s,
                            f"{kind} in {len(runs)} move(s){note}", kind)
