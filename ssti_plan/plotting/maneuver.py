"""Figures of maneuvers: the road or corridor, the footprint at intervals, the cusps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.patches import Rectangle

from maneuvers import (
    REVERSE,
    LaneChangePlan,
    Road,
    Trajectory,
    TurnaroundResult,
    VehicleParams,
    footprint_corners,
)


def _footprints(ax, traj: Trajectory, vehicle: VehicleParams, every_s: float) -> None:
    times = np.arange(traj.t_s[0], traj.t_s[-1] + 1e-9, every_s)
    idx = np.unique(np.concatenate([np.searchsorted(traj.t_s, times).clip(0, traj.n - 1),
                                    traj.cusps, [traj.n - 1]]))
    corners = footprint_corners(traj.x_m[idx], traj.y_m[idx], traj.yaw_rad[idx], vehicle)
    for k, c in zip(idx, corners, strict=True):
        color = "tab:red" if traj.gear[k] == REVERSE else "tab:blue"
        ax.add_patch(PolygonPatch(c, closed=True, fill=False, lw=0.8, ec=color, alpha=0.7))


def _path(ax, traj: Trajectory) -> None:
    ax.plot(traj.x_m, traj.y_m, "k-", lw=1.2, label="rear axle")
    if traj.n_cusps:
        c = traj.cusps
        ax.plot(traj.x_m[c], traj.y_m[c], "o", color="tab:orange", ms=7, label="cusp")
    ax.plot(traj.x_m[0], traj.y_m[0], "g^", ms=8, label="start")
    ax.plot(traj.x_m[-1], traj.y_m[-1], "rs", ms=7, label="end")


def _save(fig: Figure, out: str | Path) -> Path:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


def plot_turnaround(result: TurnaroundResult, road: Road, vehicle: VehicleParams,
                    out: str | Path, every_s: float = 1.0) -> Path:
    """Road rectangle, lane lines, obstacle boxes, footprints every ``every_s`` s, cusps."""
    fig = Figure(figsize=(9, 5))
    ax = fig.add_subplot(1, 1, 1)
    x_min, y_min, x_max, y_max = road.bounds
    ax.add_patch(Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, fc="0.93", ec="k"))
    for i in range(1, 2 * road.lanes_each_way):
        y = i * road.lane_width_m
        style = "-" if i == road.lanes_each_way else "--"
        ax.plot([x_min, x_max], [y, y], style, color="goldenrod" if style == "-" else "0.6", lw=1)
    for b in road.obstacles:
        ax.add_patch(Rectangle((b.x_min_m, b.y_min_m), b.x_max_m - b.x_min_m,
                               b.y_max_m - b.y_min_m, fc="0.4", ec="k"))
    title = f"{result.kind.value}: "
    if result.trajectory is not None:
        _footprints(ax, result.trajectory, vehicle, every_s)
        _path(ax, result.trajectory)
        title += (f"{result.cusps} cusps (lower bound {result.moves_lower_bound} moves), "
                  f"{result.trajectory.length_m:.1f} m")
    else:
        title += result.reason
    ax.set_title(title + f"; R_min {vehicle.min_turn_radius_m:g} m, width {road.width_m:g} m")
    ax.set_aspect("equal")
    ax.set_xlim(x_min - 1, x_max + 1)
    ax.set_ylim(y_min - 1, y_max + 1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out)


def plot_lane_change(plan: LaneChangePlan, vehicle: VehicleParams, out: str | Path,
                     every_s: float = 0.5) -> Path:
    """Corridor, lane centres, the obstacle, footprints every ``every_s`` s."""
    fig = Figure(figsize=(11, 4))
    ax = fig.add_subplot(1, 1, 1)
    xs, ys = plan.corridor.exterior.xy
    ax.fill(xs, ys, fc="0.93", ec="k", lw=1)
    ref = plan.reference
    tr = plan.result.trajectory
    s_end = ref.length_m if tr is None else min(ref.length_m, tr.length_m + 20.0)
    for d in (0.0, plan.target_offset_m):
        pts = ref.offset_polyline(d, 0.0, s_end)
        ax.plot(pts[:, 0], pts[:, 1], "--", color="0.6", lw=1)
    for o in plan.obstacles:
        t = np.linspace(0, 2 * np.pi, 60)
        x, y, _ = ref.to_cartesian(o.s_m + o.semi_s_m * np.cos(t), o.d_m + o.semi_d_m * np.sin(t))
        ax.fill(x, y, fc="0.5", ec="k", alpha=0.6)
    if tr is not None:
        _footprints(ax, tr, vehicle, every_s)
        _path(ax, tr)
        ax.set_xlim(tr.x_m.min() - 5, tr.x_m.max() + 5)
        title = (f"lane change: {plan.length_m:.1f} m, {plan.duration_s:.1f} s, "
                 f"max lat accel {plan.max_lat_accel_mps2:.2f} m/s^2")
    else:
        title = f"lane change infeasible: {plan.result.message}"
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, out)
