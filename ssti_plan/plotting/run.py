"""Figures of a closed-loop run: the map with route, driven path, obstacles and events;
time traces of speed, acceleration, steering and lateral error; an optional GIF."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult

EVENT_STYLE = {
    "checkpoint": ("*", "tab:green"), "stop_sign": ("s", "tab:red"),
    "lane_change": ("^", "tab:purple"), "turn": ("o", "tab:orange"),
    "collision": ("X", "black"), "road_violation": ("x", "magenta"),
    "follow": ("D", "tab:blue"), "gear": ("P", "tab:brown"), "finish": ("*", "gold"),
}


def _draw_map(ax: plt.Axes, result: RunResult) -> None:
    net = result.network
    for lane in net.lanes():
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
        if len(xy) >= 2:
            ax.plot(xy[:, 0], xy[:, 1], color="0.82", lw=1.0, zorder=1)
    for zone in net.zones:
        xy = np.array([(w.x_m, w.y_m) for w in zone.perimeter.points] +
                      [(zone.perimeter.points[0].x_m, zone.perimeter.points[0].y_m)])
        ax.plot(xy[:, 0], xy[:, 1], color="0.7", lw=0.8, ls="--", zorder=1)


def _event_xy(result: RunResult, t_s: float) -> tuple[float, float]:
    tr = result.trace
    i = int(np.clip(np.searchsorted(tr[:, 0], t_s), 0, len(tr) - 1))
    return float(tr[i, 1]), float(tr[i, 2])


def plot_run(result: RunResult, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(10, 9))
    _draw_map(ax, result)
    for run in result.plan.runs:
        ax.plot(run.path.x_m, run.path.y_m, color="tab:blue", lw=0.8, alpha=0.5, zorder=2)
    tr = result.trace
    if len(tr):
        sc = ax.scatter(tr[::5, 1], tr[::5, 2], c=np.abs(tr[::5, 4]), s=2, cmap="viridis",
                        zorder=3)
        fig.colorbar(sc, ax=ax, shrink=0.6, label="speed [m/s]")
    last: dict[str, tuple[float, float, float, float, float]] = {}
    for _, oid, x, y, yaw, length, width in result.obstacles:
        last[oid] = (x, y, yaw, length, width)
    for oid, (x, y, yaw, length, width) in last.items():
        c, s = np.cos(yaw), np.sin(yaw)
        corners = np.array([[length / 2, width / 2], [-length / 2, width / 2],
                            [-length / 2, -width / 2], [length / 2, -width / 2],
                            [length / 2, width / 2]])
        pts = corners @ np.array([[c, s], [-s, c]]) + [x, y]
        ax.fill(pts[:, 0], pts[:, 1], color="tab:red", alpha=0.5, zorder=4)
        ax.annotate(oid, (x, y), fontsize=7)
    seen = set()
    for e in result.events:
        if e.kind not in EVENT_STYLE or len(tr) == 0:
            continue
        m, c = EVENT_STYLE[e.kind]
        x, y = _event_xy(result, e.t_s)
        ax.scatter([x], [y], marker=m, color=c, s=40, zorder=5,
                   label=e.kind if e.kind not in seen else None)
        seen.add(e.kind)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    j = result.to_json()
    ax.set_title(f"{result.network.name}: completed={j['completed']}, "
                 f"{len(result.checkpoints_reached)} checkpoints, {j['collisions']} collisions, "
                 f"{j['sim_time_s']:.0f} s")
    if seen:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_traces(result: RunResult, out: Path) -> None:
    tr = result.trace
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    if len(tr):
        t = tr[:, 0]
        axes[0].plot(t, tr[:, 4], lw=0.8)
        axes[0].set_ylabel("speed [m/s]")
        axes[1].plot(t, tr[:, 6], lw=0.8, color="tab:orange")
        axes[1].set_ylabel("accel [m/s²]")
        axes[2].plot(t, np.degrees(tr[:, 5]), lw=0.8, color="tab:green")
        axes[2].set_ylabel("steer [deg]")
        if tr.shape[1] > 9:
            axes[3].plot(t, tr[:, 9], lw=0.8, color="tab:red")
        axes[3].set_ylabel("lateral err [m]")
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def animate_run(result: RunResult, out: Path, frames: int = 120) -> None:
    from matplotlib.animation import FuncAnimation, PillowWriter

    tr = result.trace
    fig, ax = plt.subplots(figsize=(7, 7))
    _draw_map(ax, result)
    ax.set_aspect("equal")
    (trail,) = ax.plot([], [], color="tab:blue", lw=1.2)
    (car,) = ax.plot([], [], "o", color="tab:red")
    idx = np.linspace(0, max(len(tr) - 1, 0), frames).astype(int)

    def draw(k: int):
        i = idx[k]
        trail.set_data(tr[: i + 1, 1], tr[: i + 1, 2])
        car.set_data([tr[i, 1]], [tr[i, 2]])
        return trail, car

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=True)
    anim.save(out, writer=PillowWriter(fps=12))
    plt.close(fig)
