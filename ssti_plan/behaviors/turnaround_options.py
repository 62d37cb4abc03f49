"""Static obstacles in the turn area and the ways of turning around them (the alternatives
``TurnaroundBehavior`` tries): each static obstacle as a road-frame box clipped to the
rectangle (:class:`AreaBox`, ``turn_area_boxes``; ``merge_boxes`` when the OCP has too few
slots), a box across the whole road shortening the rectangle (``usable_range``), one way of
turning (:class:`TurnOption`, its rectangle ``option_road``), the straight move to a turn that
starts earlier or later (``straight_move``, ``_sweep_blocker``), where such a turn starts
(``room_start``, ``shift_options``), more moves (``_more_moves``) and the boxes a turn hits
(``_hit_boxes``).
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
    TurnaroundResult,
    VehicleParams,
    construct,
    footprint_corners,
    plan_backup,
)
from maneuvers import Trajectory as ManeuverTrajectory
from ssti_plan.behaviors.turnaround_moves import RoadFrame
from ssti_plan.perception.types import ObstacleBox

STATIC_MAX_SPEED_MPS = 0.5
"""Obstacles faster than this are traffic to wait for, not turn-area geometry [m/s]."""
MAX_SHIFT_OPTIONS = 4
"""Turning earlier / later: the options tried at most (the smaller shifts first)."""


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



def _within(option: TurnOption, lo: float, hi: float, vehicle: VehicleParams,
            margin_m: float) -> TurnOption | None:
    """``option`` limited to ``lo..hi`` (None when its start no longer holds the car)."""
    s = option.start_x_m
    if s - vehicle.rear_overhang_m - margin_m < lo or s + vehicle.front_length_m + margin_m > hi:
        return None
    return replace(option, x_min_m=max(option.x_min_m, lo), x_max_m=min(option.x_max_m, hi))
