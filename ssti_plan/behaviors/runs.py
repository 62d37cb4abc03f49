"""Building :class:`~ssti_plan.drive_plan.DriveRun` s from point sequences and splicing a
behaviour's run in front of a drive plan."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from rndf import LaneId
from ssti_plan.drive_plan import DrivePlan, DrivePlanner, DriveRun, Mark
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath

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
