"""3. Clearance: the ego's footprint against the logged obstacles (exact distances where the
separating-axis bound is close), the time to collision and the cut-in severity."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely

from ssti_plan.collision import VehicleDims
from ssti_plan.perception.types import box_corners_xy
from ssti_plan.sim.metrics.drivable import StrictRoad, lane_membership
from ssti_plan.sim.metrics.results import (
    _COL,
    CUT_IN_WINDOW_S,
    MIN_SPEED_MPS,
    ClearanceMetrics,
    FloatArray,
    Limits,
)
from ssti_plan.sim.metrics.signal import _episodes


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
