"""Figures of maneuvers (docs/plotting.md): the road or corridor with the obstacle boxes, the
footprint at intervals coloured by gear, the cusps, start and end; below it speed, steering
and lateral acceleration against time with their limits; the legend right of the plan (never
over the start). Each figure writes a sidecar JSON (``FIGURE.png.json``) of what it drew."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from maneuvers import (
    REVERSE,
    LaneChangePlan,
    Road,
    Trajectory,
    TurnaroundResult,
    VehicleParams,
    footprint_corners,
)
from ssti_plan.plotting import style as S


def _gear(traj: Trajectory, k: int) -> str:
    return "reverse" if traj.gear[k] == REVERSE else "drive"


def _footprints(ax: Any, traj: Trajectory, vehicle: VehicleParams,
                every_s: float) -> list[dict[str, Any]]:
    times = np.arange(traj.t_s[0], traj.t_s[-1] + 1e-9, every_s)
    idx = np.unique(np.concatenate([np.searchsorted(traj.t_s, times).clip(0, traj.n - 1),
                                    traj.cusps, [traj.n - 1]])).astype(int)
    corners = footprint_corners(traj.x_m[idx], traj.y_m[idx], traj.yaw_rad[idx], vehicle)
    gears = [_gear(traj, int(k)) for k in idx]
    ax.add_collection(PolyCollection(list(corners), facecolors="none",
                                     edgecolors=[S.GEAR_COLOURS[g] for g in gears],
                                     linewidths=0.8, alpha=0.75, zorder=3))
    return [{"t_s": round(float(traj.t_s[k]), 3), "gear": g} for k, g in
            zip(idx, gears, strict=True)]


def _path(ax: Any, traj: Trajectory) -> dict[str, Any]:
    ax.plot(traj.x_m, traj.y_m, "k-", lw=1.2, zorder=4)
    if traj.n_cusps:
        c = traj.cusps
        ax.plot(traj.x_m[c], traj.y_m[c], "o", color="tab:orange", ms=7, zorder=5)
    ax.plot(traj.x_m[0], traj.y_m[0], "g^", ms=9, mec="k", zorder=6)
    ax.plot(traj.x_m[-1], traj.y_m[-1], "rs", ms=8, mec="k", zorder=6)
    return {"start_m": [round(float(traj.x_m[0]), 3), round(float(traj.y_m[0]), 3)],
            "end_m": [round(float(traj.x_m[-1]), 3), round(float(traj.y_m[-1]), 3)],
            "cusps": [[round(float(traj.x_m[k]), 3), round(float(traj.y_m[k]), 3)]
                      for k in traj.cusps]}


def _handles(obstacle_label: str, extra: list[Any] | None = None) -> list[Any]:
    return [Line2D([], [], color="k", lw=1.2, label="rear axle path"),
            Line2D([], [], color=S.GEAR_COLOURS["drive"], lw=1.5, label="footprint, drive"),
            Line2D([], [], color=S.GEAR_COLOURS["reverse"], lw=1.5, label="footprint, reverse"),
            Line2D([], [], marker="o", color="tab:orange", ls="", label="cusp"),
            Line2D([], [], marker="^", color="g", mec="k", ls="", ms=8, label="start"),
            Line2D([], [], marker="s", color="r", mec="k", ls="", label="end"),
            Patch(fc="0.45", ec="k", label=obstacle_label), *(extra or [])]


def _panels(fig: Figure, gs: Any, traj: Trajectory | None,
            vehicle: VehicleParams) -> dict[str, Any]:
    """Speed, steering and lateral acceleration against time, drawn by gear, with the
    vehicle's limits."""
    names = ("speed [m/s]", "steering [deg]", "lateral accel [m/s²]")
    limits = (vehicle.max_speed_mps, math.degrees(vehicle.max_steer_rad),
              vehicle.max_lat_accel_mps2)
    axes = [fig.add_subplot(gs[i]) for i in range(3)]
    out: dict[str, Any] = {}
    for ax, name, lim in zip(axes, names, limits, strict=True):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        if name != names[0]:
            ax.axhline(-lim, color="k", ls=":", lw=0.8)
        ax.axhline(lim, color="k", ls=":", lw=0.8)
        out[name] = {"limit": round(lim, 4)}
    if traj is None:
        return out
    series = (traj.v_mps, np.degrees(traj.steer_rad),
              traj.lateral_accel_mps2(vehicle.wheelbase_m))
    rev = traj.gear == REVERSE
    for ax, name, y in zip(axes, names, series, strict=True):
        for mask, g in ((~rev, "drive"), (rev, "reverse")):
            if mask.any():
                ax.plot(traj.t_s, np.where(mask, y, np.nan), color=S.GEAR_COLOURS[g], lw=1.0)
        out[name].update(max_abs=round(float(np.max(np.abs(y))), 4))
    if vehicle.max_speed_mps > 3 * float(np.max(np.abs(traj.v_mps)) + 0.1):
        axes[0].set_ylim(top=1.3 * float(np.max(np.abs(traj.v_mps)) + 0.1))  # limit far off
    return out


def _layout(width_in: float, plan_h_in: float) -> tuple[Figure, Any, Any]:
    fig = Figure(figsize=(width_in, plan_h_in + 2.8))
    gs = fig.add_gridspec(2, 1, height_ratios=[plan_h_in, 2.3], hspace=0.35)
    top = fig.add_subplot(gs[0])
    bottom = gs[1].subgridspec(1, 3, wspace=0.35)
    return fig, top, bottom


def plot_turnaround(result: TurnaroundResult, road: Road, vehicle: VehicleParams,
                    out: str | Path, every_s: float = 1.0) -> Path:
    """Road rectangle, lane lines, obstacle boxes, footprints every ``every_s`` s, cusps;
    speed, steering and lateral acceleration below."""
    with matplotlib.rc_context(S.RC):
        x_min, y_min, x_max, y_max = road.bounds
        aspect = (y_max - y_min + 2) / max(x_max - x_min + 2, 1.0)
        fig, ax, bottom = _layout(11, float(np.clip(8.0 * aspect + 0.8, 2.2, 6.0)))
        ax.add_patch(Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, fc="0.93",
                               ec="k"))
        for i in range(1, 2 * road.lanes_each_way):
            y = i * road.lane_width_m
            centre = i == road.lanes_each_way
            ax.plot([x_min, x_max], [y, y], "-" if centre else "--",
                    color="goldenrod" if centre else "0.6", lw=1)
        boxes = []
        for b in road.obstacles:
            ax.add_patch(Rectangle((b.x_min_m, b.y_min_m), b.x_max_m - b.x_min_m,
                                   b.y_max_m - b.y_min_m, fc="0.45", ec="k", zorder=2))
            boxes.append([round(v, 3) for v in (b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m)])
        title = f"{result.kind.value}: "
        traj = result.trajectory
        drawn: dict[str, Any] = {}
        if traj is not None:
            drawn["footprints"] = _footprints(ax, traj, vehicle, every_s)
            drawn.update(_path(ax, traj))
            title += (f"{result.cusps} cusps (lower bound {result.moves_lower_bound} moves), "
                      f"{traj.length_m:.1f} m")
        else:
            title += result.reason
        ax.set_title(title + f"; R_min {vehicle.min_turn_radius_m:g} m, width "
                     f"{road.width_m:g} m")
        ax.set_aspect("equal")
        ax.set_xlim(x_min - 1, x_max + 1)
        ax.set_ylim(y_min - 1, y_max + 1)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        handles = _handles("obstacle box")
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  frameon=False)
        panels = _panels(fig, bottom, traj, vehicle)
        sidecar = {"kind": "turnaround", "title": ax.get_title(), "obstacles": boxes,
                   "legend": {"outside_plan": True,
                              "entries": [h.get_label() for h in handles]},
                   "panels": panels, **drawn}
        return S.save(fig, out, sidecar, dpi=120)


def plot_lane_change(plan: LaneChangePlan, vehicle: VehicleParams, out: str | Path,
                     every_s: float = 0.5) -> Path:
    """Corridor, lane centres, the obstacle boxes (and the NMPC's ellipses around them,
    dotted), footprints every ``every_s`` s; speed, steering and lateral acceleration below."""
    with matplotlib.rc_context(S.RC):
        fig, ax, bottom = _layout(12, 2.4)
        xs, ys = plan.corridor.exterior.xy
        ax.fill(xs, ys, fc="0.93", ec="k", lw=1)
        ref = plan.reference
        tr = plan.result.trajectory
        s_end = ref.length_m if tr is None else min(ref.length_m, tr.length_m + 20.0)
        for d in (0.0, plan.target_offset_m):
            pts = ref.offset_polyline(d, 0.0, s_end)
            ax.plot(pts[:, 0], pts[:, 1], "--", color="0.6", lw=1)
        boxes = []
        for o in plan.obstacles:
            # the box the ellipse circumscribes (Obstacle.from_box: semi-axes sqrt(2) x half)
            hl, hw = o.semi_s_m / math.sqrt(2.0), o.semi_d_m / math.sqrt(2.0)
            u = np.linspace(0.0, 1.0, 12)
            s_ring = np.concatenate([o.s_m - hl + 2 * hl * u, np.full(12, o.s_m + hl),
                                     o.s_m + hl - 2 * hl * u, np.full(12, o.s_m - hl)])
            d_ring = np.concatenate([np.full(12, o.d_m - hw), o.d_m - hw + 2 * hw * u,
                                     np.full(12, o.d_m + hw), o.d_m + hw - 2 * hw * u])
            x, y, _ = ref.to_cartesian(s_ring, d_ring)
            ax.fill(x, y, fc="0.45", ec="k", zorder=2)
            t = np.linspace(0, 2 * np.pi, 60)
            ex, ey, _ = ref.to_cartesian(o.s_m + o.semi_s_m * np.cos(t),
                                         o.d_m + o.semi_d_m * np.sin(t))
            ax.plot(ex, ey, ":", color="0.3", lw=0.8, zorder=2)
            boxes.append({"s_m": round(o.s_m, 3), "d_m": round(o.d_m, 3),
                          "length_m": round(2 * hl, 3), "width_m": round(2 * hw, 3)})
        drawn: dict[str, Any] = {}
        if tr is not None:
            drawn["footprints"] = _footprints(ax, tr, vehicle, every_s)
            drawn.update(_path(ax, tr))
            ax.set_xlim(tr.x_m.min() - 5, tr.x_m.max() + 5)
            title = (f"lane change: {plan.length_m:.1f} m, {plan.duration_s:.1f} s, "
                     f"max lat accel {plan.max_lat_accel_mps2:.2f} m/s^2")
        else:
            title = f"lane change infeasible: {plan.result.message}"
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        handles = _handles("obstacle box", [Line2D([], [], ls=":", color="0.3",
                                                   label="NMPC constraint ellipse")])
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  frameon=False)
        panels = _panels(fig, bottom, tr, vehicle)
        sidecar = {"kind": "lane_change", "title": title, "obstacles": boxes,
                   "legend": {"outside_plan": True,
                              "entries": [h.get_label() for h in handles]},
                   "panels": panels, **drawn}
        return S.save(fig, out, sidecar, dpi=120)
