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
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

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
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.messages import EgoState
from ssti_plan.path import ReferencePath
from ssti_plan.perception.types import ObstacleBox
from ssti_plan.sim.plant import Gear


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
    positive drives ahead) and stays within ``x_min_m <= x <= x_max_m`` [m]; ``phase_counts``
    and ``iterations`` as in ``plan_turnaround``."""

    name: str
    start_x_m: float
    x_min_m: float
    x_max_m: float
    phase_counts: tuple[int, ...] | None = None
    iterations: int | None = None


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
                   boxes: tuple[AreaBox, ...]) -> str:
    """Why the straight move to ``to_x_m`` cannot be driven ("" when it can): the footprint
    swept along the lane (no margin: the car stands where it stands, and moves straight)."""
    swept = _car_box(road, vehicle, 0.0, to_x_m)
    x_min, _, x_max, _ = road.bounds
    if swept.x_min_m < x_min or swept.x_max_m > x_max:
        return "no room for the straight move"
    for a in boxes:
        if _overlap(a.box, swept):
            return f"the straight move is blocked by {a.name}"
    return ""


def _nearest(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)


def shift_options(road: Road, vehicle: VehicleParams, config: TurnaroundConfig,
                  x_lo: float, x_hi: float, boxes: tuple[AreaBox, ...]) -> list[TurnOption]:
    """Turning earlier (in the room before a box) and later (in the room after it): per box,
    the turn's start is the shift nearest zero that gives the free road's construction its
    length, else the middle of the room, within the starts where the car fits; the smaller
    shifts first, at most ``MAX_SHIFT_OPTIONS``."""
    m = config.edge_margin_m
    free = Road(road.width_m, road.lanes_each_way, road.space_ahead_m, road.space_behind_m)
    geo = construct(free, vehicle, margin_m=m, max_moves=2 * config.phase_limit)
    e_lo, e_hi = geo.x_range_m(vehicle, m)
    out: list[TurnOption] = []
    for a in boxes:
        for r_lo, r_hi, when, place in ((x_lo, a.box.x_min_m, "earlier", "before"),
                                        (a.box.x_max_m, x_hi, "later", "after")):
            first, last = r_lo + vehicle.rear_overhang_m + m, r_hi - vehicle.front_length_m - m
            if first > last:
                continue
            lo_s, hi_s = r_lo - e_lo, r_hi - e_hi
            s = _nearest(0.0, lo_s, hi_s) if lo_s <= hi_s else 0.5 * (lo_s + hi_s)
            s = _nearest(s, first, last)
            how = ("backing up first" if s < 0 else "driving ahead first") if abs(s) > 1e-3 \
                else "from where it stands"
            out.append(TurnOption(f"turning {abs(s):.1f} m {when} ({how}, {place} {a.name})",
                                  s, r_lo, r_hi))
    out.sort(key=lambda o: abs(o.start_x_m))
    return out[:MAX_SHIFT_OPTIONS]


def _more_moves(config: TurnaroundConfig, res: TurnaroundResult) -> tuple[int, ...]:
    """The next two odd phase counts after the largest one tried (within phase_limit); none
    when nothing was solved (the start or the room ruled the turn out)."""
    if not res.attempts:
        return ()
    top = max(a.n_phases for a in res.attempts)
    return tuple(n for n in (top + 2, top + 4) if n <= config.phase_limit)


def _hit_boxes(tr: ManeuverTrajectory, vehicle: VehicleParams, boxes: tuple[AreaBox, ...]
               ) -> tuple[AreaBox, ...]:
    """The boxes that the footprints along ``tr`` overlap."""
    c = footprint_corners(tr.x_m, tr.y_m, tr.yaw_rad, vehicle)
    swept = shapely.union_all(shapely.polygons(np.concatenate([c, c[:, :1]], axis=1)))
    return tuple(a for a in boxes if swept.intersects(shapely.box(
        a.box.x_min_m, a.box.y_min_m, a.box.x_max_m, a.box.y_max_m)))


class TurnaroundBehavior:
    """Plans turnarounds (the OCPs are cached inside ``maneuvers`` per phase count)."""

    def __init__(self, vehicle: VehicleParams, config: TurnaroundConfig | None = None,
                 lat_accel_mps2: float = 2.0) -> None:
        self.vehicle = vehicle
        self.config = config or DEFAULT_TURNAROUND_CONFIG
        self.lat_accel_mps2 = lat_accel_mps2
        self.last: TurnaroundResult | None = None
        self.tried: tuple[str, ...] = ()
        """The options of the last ``plan``, in order, each with its outcome."""

    def plan(self, request: TurnaroundRequest, ego: EgoState,
             obstacles: Sequence[ObstacleBox] = ()) -> BehaviorPlan:
        """One run per move (see the module docstring); a typed failure when no turnaround
        is feasible or the solution leaves the rectangle.

        obstacles: map-frame boxes in or near the turn area; the static ones (speed <=
        ``STATIC_MAX_SPEED_MPS``) are avoided, the others ignored (traffic is the CIM's).
        """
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
        region = Road(road.width_m, road.lanes_each_way, road.space_ahead_m, road.space_behind_m,
                      tuple(a.box for a in every)).region()
        tried: list[str] = []
        solve_s = 0.0
        first: TurnaroundResult | None = None
        fail: BehaviorPlan | None = None  # the first option's failure

        def options():
            yield TurnOption("as requested", 0.0, x_lo, x_hi)
            if not every:
                return
            assert first is not None
            more = _more_moves(config, first)
            if more:
                yield TurnOption(f"more moves ({', '.join(map(str, more))})", 0.0, x_lo, x_hi,
                                 more, MORE_MOVES_ITERATIONS)
            yield from shift_options(road, self.vehicle, config, x_lo, x_hi, boxes)

        for option in options():
            blocker = _sweep_blocker(road, self.vehicle, option.start_x_m,
                                     boxes) if option.start_x_m else ""
            if blocker:
                tried.append(f"{option.name}: {blocker}")
                continue
            res = plan_turnaround(option_road(road, option, boxes), self.vehicle, config,
                                  phase_counts=option.phase_counts,
                                  iterations=option.iterations)
            first = first or res
            solve_s += res.solve_time_s
            self.last = res
            if not res.feasible or res.trajectory is None:
                why = res.reason or res.result.message
                tried.append(f"{option.name}: {why}")
                fail = fail or failed(BehaviorStatus.SOLVER_FAILED, f"turnaround: {why}")
                continue
            tr = res.trajectory
            tr = ManeuverTrajectory(tr.t_s, tr.x_m + option.start_x_m, tr.y_m, tr.yaw_rad,
                                    tr.v_mps, tr.steer_rad, tr.accel_mps2, tr.gear)
            if option.start_x_m:
                pre = straight_move(road, self.vehicle, option.start_x_m)
                tr = ManeuverTrajectory.concatenate([pre, tr.shifted(float(pre.t_s[-1]))])
            viol = check_feasibility(tr, self.vehicle, region)
            if viol:
                tried.append(f"{option.name}: {viol[0].message}")
                fail = fail or failed(BehaviorStatus.INFEASIBLE,
                                      f"turnaround: {viol[0].message}", trajectory=tr)
                continue
            tried.append(f"{option.name}: ok")
            self.tried = tuple(tried)
            note = "" if option.start_x_m == 0 and option.phase_counts is None else f", {option.name}"
            if every:
                note += f", clear of static obstacle(s) {', '.join(a.name for a in every)}"
            return self._runs(tr, frame, res, note, solve_s)
        self.tried = tuple(tried)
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
            cap = min(cap, float(np.max(np.abs(tr.v_mps[i0:i1 + 1]))) + 0.5)
            runs.append(make_run(path, g, cap, self.lat_accel_mps2,
                                 (Mark(0.0, "turnaround", f"{kind} move {k + 1}/{len(moves)}",
                                       path.length_m, "left"),)))
        if not runs:
            return failed(BehaviorStatus.INVALID, "turnaround trajectory has no moves")
        return BehaviorPlan(BehaviorStatus.OK, tuple(runs), tr, solve_s,
                            f"{kind} in {len(runs)} move(s){note}", kind)
