"""Building :class:`~ssti_plan.drive_plan.DriveRun` s from point sequences and splicing a
behaviour's run in front of a drive plan."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from rndf import LaneId
from ssti_plan.drive_plan import DrivePlan, DrivePlanner, DriveRun, Mark
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath
from ssti_plan.path_join import join_path

FloatArray = NDArray[np.float64]


def thin(points_xy: FloatArray, spacing_m: float) -> FloatArray:
    """Every point at least ``spacing_m`` from the last kept one (the last point kept)."""
    pts = np.asarray(points_xy, dtype=float)
    keep = [0]
    for i in range(1, len(pts)):
        if math.dist(pts[i], pts[keep[-1]]) >= spacing_m:
            keep.append(i)
    if keep[-1] != len(pts) - 1:
        if len(keep) > 1 and math.dist(pts[-1], pts[keep[-1]]) < 0.5 * spacing_m:
            keep[-1] = len(pts) - 1
        else:
            keep.append(len(pts) - 1)
    return pts[keep]


def smooth_path(points_xy: FloatArray, ds_m: float = 0.5, sigma_m: float = 1.0
                ) -> ReferencePath:
    """A smooth path through a dense polyline: uniform resampling, a Gaussian smoothing of the
    coordinates with the ends pinned, then a spline."""
    poly = ReferencePath.from_points(points_xy, ds_m=ds_m, spline=False)
    sigma = sigma_m / ds_m
    if len(poly.s_m) < 8 or sigma <= 0:
        return ReferencePath.from_points(points_xy, ds_m=ds_m)
    x = gaussian_filter1d(poly.x_m, sigma, mode="nearest")
    y = gaussian_filter1d(poly.y_m, sigma, mode="nearest")
    n = len(x)
    w = np.clip(np.minimum(np.arange(n), np.arange(n)[::-1]) / (3.0 * sigma), 0.0, 1.0)
    x = w * x + (1 - w) * poly.x_m
    y = w * y + (1 - w) * poly.y_m
    return ReferencePath.from_points(np.column_stack([x, y]), ds_m=ds_m)


def lane_points(paths: DrivePlanner, lane: LaneId, s0_m: float, s1_m: float,
                step_m: float = 1.0) -> FloatArray:
    """Points of the lane's smooth centreline from station s0 to s1 (clamped to the lane)."""
    path, _ = paths.lane_path(lane)
    a = float(np.clip(s0_m, 0.0, path.length_m))
    b = float(np.clip(s1_m, 0.0, path.length_m))
    if b - a < 1e-6:
        return np.zeros((0, 2))
    ss = np.linspace(a, b, max(int((b - a) / step_m), 1) + 1)
    return np.array([path.sample(s)[:2] for s in ss])


def make_run(path: ReferencePath, gear: Gear, cap_mps: float, lat_accel_mps2: float,
             marks: Sequence[Mark] = (), lanes: Sequence[tuple[float, float, LaneId | None]] = ()
             ) -> DriveRun:
    """A run on ``path``: speed cap per sample = min(cap, sqrt(a_lat / |kappa|))."""
    curve = np.sqrt(lat_accel_mps2 / np.maximum(np.abs(path.kappa_1pm), 1e-9))
    v_cap = np.minimum(np.full(len(path.s_m), cap_mps), curve)
    return DriveRun(path, gear, v_cap, tuple(sorted(marks, key=lambda m: m.s_m)), (),
                    tuple(lanes))


def _shift_mark(m: Mark, ds: float) -> Mark:
    return Mark(m.s_m + ds, m.kind, m.label, None if m.end_s_m is None else m.end_s_m + ds,
                m.side, m.value)


def join_runs(a: DriveRun, b: DriveRun) -> DriveRun:
    """Run ``a`` followed by run ``b`` (same gear; b starts where a ends, within a few cm)."""
    if a.gear is not b.gear:
        raise ValueError(f"join_runs: gears differ ({a.gear} then {b.gear})")
    path = a.path.concat(b.path)
    ds = path.length_m - b.path.length_m
    n_b = len(path.s_m) - len(a.path.s_m)
    v_cap = np.concatenate([a.v_cap_mps, b.v_cap_mps[len(b.v_cap_mps) - n_b:]])
    marks = a.marks + tuple(_shift_mark(m, ds) for m in b.marks)
    nodes = a.nodes + tuple((w, s + ds) for w, s in b.nodes)
    lanes = a.lanes + tuple((s0 + ds, s1 + ds, ln) for s0, s1, ln in b.lanes)
    return DriveRun(path, a.gear, v_cap, marks, nodes, lanes)


def trim_head(run: DriveRun, s0_m: float) -> DriveRun:
    """``run`` from its station ``s0_m`` on, re-based to start at 0: the marks that end
    after it (one spanning it starts there), its nodes and lanes from there."""
    s0 = float(min(max(s0_m, 0.0), run.path.length_m - 0.05))
    if s0 <= 1e-6:
        return run
    path = run.path.slice(s0, run.path.length_m)
    v_cap = np.interp(path.s_m + s0, run.path.s_m, run.v_cap_mps)
    marks = tuple(Mark(max(m.s_m - s0, 0.0), m.kind, m.label,
                       None if m.end_s_m is None else m.end_s_m - s0, m.side, m.value)
                  for m in run.marks
                  if (m.s_m if m.end_s_m is None else m.end_s_m) >= s0 - 1e-6)
    nodes = tuple((w, s - s0) for w, s in run.nodes if s >= s0 - 1e-6)
    lanes = tuple((max(a - s0, 0.0), b - s0, ln) for a, b, ln in run.lanes if b >= s0 - 1e-6)
    return dataclasses.replace(run, path=path, v_cap_mps=v_cap, marks=marks, nodes=nodes,
                               lanes=lanes)


def splice(prefix: Sequence[DriveRun], plan: DrivePlan, paths: DrivePlanner,
           cap_mps: float, lat_accel_mps2: float) -> DrivePlan:
    """A drive plan that drives ``prefix`` then ``plan``: the last prefix run is joined to the
    plan's first run by the lane centreline between them when both are forward (the plan of
    a route from a pose starts at the first waypoint after the pose)."""
    runs = list(prefix)
    if not runs:
        return plan
    first = plan.runs[0]
    last = runs[-1]
    if last.gear is Gear.DRIVE and first.gear is Gear.DRIVE:
        x1, y1 = float(last.path.x_m[-1]), float(last.path.y_m[-1])
        x2, y2 = float(first.path.x_m[0]), float(first.path.y_m[0])
        gap = math.hypot(x2 - x1, y2 - y1)
        if gap > 0.05:
            bridge = ReferencePath.from_points(np.array([[x1, y1], [x2, y2]]), ds_m=0.5)
            runs[-1] = join_runs(last, make_run(bridge, Gear.DRIVE, cap_mps, lat_accel_mps2))
        runs[-1] = join_runs(runs[-1], first)
        return DrivePlan(tuple(runs) + plan.runs[1:], plan.route)
    return DrivePlan(tuple(runs) + plan.runs, plan.route)


JOIN_PIECE_M = 60.0
"""The stretch of a run beyond a receding prefix that the join back onto it is fitted on [m]."""
JOIN_SPACING_M = 0.5
"""Sample spacing of that stretch [m]. The join resamples at the stretch's first spacing,
so a slice starting a millimetre before a sample made the next join resample 60 m every
millimetre: 800 000 samples after three ticks, and the memory ran out."""


def _uniform(path: ReferencePath, s0_m: float, s1_m: float, ds_m: float) -> ReferencePath:
    """The part of ``path`` between stations s0 and s1 resampled every ``ds_m`` (linear
    interpolation of position, yaw and curvature; re-based to start at s = 0)."""
    n = max(int(math.ceil((s1_m - s0_m) / ds_m)), 1) + 1
    q = np.linspace(s0_m, s1_m, n)
    return ReferencePath(q - s0_m, np.interp(q, path.s_m, path.x_m),
                         np.interp(q, path.s_m, path.y_m), np.interp(q, path.s_m, path.yaw_rad),
                         np.interp(q, path.s_m, path.kappa_1pm))


def patch_run(run: DriveRun, s_car_m: float, prefix: ReferencePath,
              prefix_cap_mps: FloatArray | None = None) -> DriveRun | None:
    """``run`` driven from the car (at station ``s_car_m``) on along ``prefix`` (a path that
    starts at the car: the receding NMPC's), then back onto the run's own path where the
    prefix ends, by a smooth join from the prefix's end pose
    (:func:`ssti_plan.path_join.join_path`). The part behind the car stays as it was.

    Stations up to the car are unchanged (the CIM compares stations of the run it released:
    a run re-based at the car every tick made it take an obstacle 25 m ahead as passed);
    between the car and the prefix's end they move in proportion along the prefix; beyond it
    through the join's station map. Every mark keeps its place in ``marks`` (Basic Mobility
    counts passed marks by index). The speed caps are the run's, mapped the same way, and on
    the prefix also at most ``prefix_cap_mps`` (one value per prefix sample: the NMPC's speed
    plan). None when the prefix ends within 2 m of the run's end or within 0.5 m of the car.
    """
    length = run.path.length_m
    xe, ye, yaw_e, _ = prefix.sample(prefix.length_m)
    s_join = run.path.project(xe, ye, hint_s_m=s_car_m + prefix.length_m,
                              window_m=prefix.length_m + 20.0).s_m
    if s_join >= length - 2.0 or s_join <= s_car_m + 0.5:
        return None
    # the join is fitted on the next JOIN_PIECE_M of the run only (a spline through the whole
    # rest of a route run, hundreds of metres, took 0.3 s a tick), and only its merge is
    # kept: past the merge point the run's own samples follow unchanged (refitting them every
    # tick smoothed a right turn 36 m ahead a little more each time, 1.7 m after 40 ticks,
    # and the car drove past the turn)
    piece_end = min(s_join + JOIN_PIECE_M, length)
    piece_old = _uniform(run.path, s_join, piece_end, JOIN_SPACING_M)
    join = join_path(piece_old, xe, ye, yaw_e)
    if join is None:
        merge_old, merge_new = s_join, 0.0
        tail = run.path.slice(s_join, length)
    else:
        merge_new = float(join.merge_s_m)
        merge_old = s_join + float(join.old_station(np.array(merge_new)))
        if merge_old >= length - 0.5:
            return None
        tail = join.path.slice(0.0, merge_new).concat(run.path.slice(merge_old, length))
    path = prefix.concat(tail)
    s_car = max(s_car_m, 0.0)
    if s_car > 0.05:
        path = run.path.slice(0.0, s_car).concat(path)
    a = path.length_m - tail.length_m - prefix.length_m  # the prefix's first station
    off = a + prefix.length_m  # the tail's first station
    span = s_join - s_car
    grow = merge_new - (merge_old - s_join)  # the merge's change of length

    def to_new(s_old: FloatArray) -> FloatArray:
        s = np.asarray(s_old, dtype=float)
        if join is None:
            beyond = s - s_join
        else:
            beyond = np.where(s <= merge_old, join.new_station(np.maximum(s - s_join, 0.0)),
                              s - s_join + grow)
        inside = a + np.clip((s - s_car) / span, 0.0, 1.0) * prefix.length_m
        return np.where(s >= s_join, off + beyond, np.where(s <= s_car, s, inside))

    def to_old(s_new: FloatArray) -> FloatArray:
        s = np.asarray(s_new, dtype=float)
        if join is None:
            beyond = s - off
        else:
            beyond = np.where(s - off <= merge_new,
                              join.old_station(np.maximum(s - off, 0.0)), s - off - grow)
        inside = s_car + np.clip(s - a, 0.0, None) / max(prefix.length_m, 1e-9) * span
        return np.where(s >= off, s_join + beyond, np.where(s <= a, np.minimum(s, s_car), inside))

    v_cap = np.interp(to_old(path.s_m), run.path.s_m, run.v_cap_mps)
    if prefix_cap_mps is not None:
        on_prefix = (path.s_m >= a) & (path.s_m <= off)
        lim = np.interp(path.s_m[on_prefix] - a, prefix.s_m,
                        np.asarray(prefix_cap_mps, dtype=float))
        v_cap[on_prefix] = np.minimum(v_cap[on_prefix], lim)

    def at(s: float) -> float:
        return float(to_new(s))

    marks = tuple(dataclasses.replace(m, s_m=at(m.s_m),
                                      end_s_m=None if m.end_s_m is None else at(m.end_s_m))
                  for m in run.marks)
    return dataclasses.replace(
        run, path=path, v_cap_mps=v_cap, marks=marks,
        nodes=tuple((w, at(s)) for w, s in run.nodes),
        lanes=tuple((at(a0), at(b0), lane) for a0, b0, lane in run.lanes))
