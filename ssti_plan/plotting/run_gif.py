"""``run.gif`` (``--gif``): a camera following the car with its footprint, the obstacles and a
clock."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from ssti_plan.plotting import style as S
from ssti_plan.plotting.run_drawing import draw_map, lane_lines, plt_polygon

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult


# ---- run.gif --------------------------------------------------------------------------------
GIF_VIEW_M = 70.0
"""The following camera's view [m] (square)."""


def animate_run(result: RunResult, out: Path, frames: int = 120, fps: int = 12) -> Path:
    """run.gif: a camera following the car (GIF_VIEW_M square), its footprint coloured by
    gear, the obstacles as logged at that time, the path driven so far and a clock; the
    sidecar lists the frames' times and what each showed."""
    with matplotlib.rc_context(S.RC):
        return _animate_run(result, Path(out), frames, fps)


def _animate_run(result: RunResult, out: Path, frames: int, fps: int) -> Path:
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    tr = result.trace
    fig = Figure(figsize=(6, 6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_map(ax, result, lane_lines(result), lw=2.0)
    for run in result.plan.runs:
        ax.plot(run.path.x_m, run.path.y_m, color=S.PLAN, lw=0.6, alpha=0.4, zorder=2)
    ax.set_aspect("equal", adjustable="box")
    (trail,) = ax.plot([], [], color="tab:blue", lw=1.4, zorder=3)
    car = plt_polygon(np.zeros((5, 2)), fc="none", ec="tab:blue", lw=1.6, zorder=6)
    ax.add_patch(car)
    obs = PolyCollection([], facecolors=S.OBSTACLE, edgecolors="darkred", alpha=0.6, zorder=5)
    ax.add_collection(obs)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9,
                    bbox={"fc": "white", "alpha": 0.8, "lw": 0})
    idx = np.linspace(0, max(len(tr) - 1, 0), frames).astype(int) if len(tr) else np.zeros(0, int)
    log_t = np.array([o[0] for o in result.obstacles]) if result.obstacles else np.zeros(0)
    v = result.vehicle
    beh = result.behaviors
    shown: list[dict[str, Any]] = []

    def draw(k: int):
        i = idx[k]
        x, y, yaw = tr[i, 1], tr[i, 2], tr[i, 3]
        gear = S.GEAR_OF_SIGN.get(int(tr[i, 7]), "drive")
        trail.set_data(tr[: i + 1, 1], tr[: i + 1, 2])
        car.set_xy(S.box_corners(x, y, yaw, v["length_m"], v["width_m"],
                                 rear_m=v["rear_overhang_m"]))
        car.set_edgecolor(S.GEAR_COLOURS[gear])
        rings, ids = [], []
        if len(log_t):
            j = int(np.clip(np.searchsorted(log_t, tr[i, 0]), 0, len(log_t) - 1))
            t_log = log_t[j]
            for o in result.obstacles[np.searchsorted(log_t, t_log):
                                      np.searchsorted(log_t, t_log, side="right")]:
                rings.append(S.box_corners(o[2], o[3], o[4], o[5], o[6]))
                ids.append(o[1])
        obs.set_verts(rings)
        half = GIF_VIEW_M / 2
        ax.set_xlim(x - half, x + half)
        ax.set_ylim(y - half, y + half)
        clock.set_text(f"t = {tr[i, 0]:6.1f} s   v = {tr[i, 4]:4.1f} m/s\n{gear}, "
                       f"{beh[int(tr[i, 8])]}")
        if len(shown) < len(idx):
            shown.append({"t_s": round(float(tr[i, 0]), 2), "gear": gear, "obstacles": ids})
        return trail, car, obs, clock

    ax.set_title(f"{result.network.name}: following the car")
    if len(idx):
        anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
        anim.save(out, writer=PillowWriter(fps=fps))
    sidecar = {"kind": "gif", "frames": shown, "view_m": GIF_VIEW_M, "fps": fps}
    S.sidecar_path(out).write_text(json.dumps(sidecar) + "\n", "utf-8")
    return out
