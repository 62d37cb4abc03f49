"""The drawing pieces the run figures share: the lanes the run used, the map, lane labels,
footprints coloured by gear, obstacle tracks and event markers."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.collections import LineCollection

from ssti_plan.plotting import style as S
from ssti_plan.plotting.run_content import MAX_FOOTPRINTS, Inset, ObstacleTrack, PlacedEvent

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult


# ---- drawing ----------------------------------------------------------------------------------
def lane_lines(result: RunResult) -> list[np.ndarray]:
    out = []
    for lane in result.network.lanes():
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
        if len(xy) >= 2:
            out.append(xy)
    return out


def draw_map(ax: Any, result: RunResult, lines: list[np.ndarray], lw: float = 1.0) -> None:
    ax.add_collection(LineCollection(lines, colors=S.MAP_LANE, linewidths=lw, zorder=1))
    for zone in result.network.zones:
        pts = zone.perimeter.points
        xy = np.array([(w.x_m, w.y_m) for w in pts] + [(pts[0].x_m, pts[0].y_m)])
        ax.plot(xy[:, 0], xy[:, 1], color=S.MAP_ZONE, lw=0.8, ls="--", zorder=1)


def lane_labels(ax: Any, result: RunResult, inset: Inset) -> list[str]:
    """Lane ids at the first waypoint of each lane inside the inset."""
    shown = []
    for lane in result.network.lanes():
        for w in lane.waypoints:
            if inset.contains(w.x_m, w.y_m):
                ax.annotate(str(lane.id), (w.x_m, w.y_m), fontsize=6, color="0.35",
                            zorder=2, clip_on=True)
                shown.append(str(lane.id))
                break
    return shown


def gear_segments(tr: np.ndarray) -> tuple[list[np.ndarray], list[str]]:
    """The driven path cut where the gear changes: (segments, gear names)."""
    if len(tr) < 2:
        return [], []
    g = tr[:, 7].astype(int)
    cut = np.flatnonzero(np.diff(g)) + 1
    segs, names = [], []
    for a, b in zip(np.r_[0, cut], np.r_[cut, len(tr)], strict=True):
        if b - a >= 1:
            segs.append(tr[max(a - 1, 0):b, 1:3])
            names.append(S.GEAR_OF_SIGN.get(int(g[a]), "drive"))
    return segs, names


def footprint_times(tr: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Indices of the trace where footprints are drawn in an inset: every second while the
    car moves in the window, every gear change, at most MAX_FOOTPRINTS."""
    m = np.flatnonzero((tr[:, 0] >= t0) & (tr[:, 0] <= t1))
    if len(m) == 0:
        return m
    every = max(1, int(round(1.0 / max(float(np.median(np.diff(tr[:, 0]))), 1e-3))))
    idx = m[::every]
    idx = idx[np.abs(tr[idx, 4]) > 0.05]
    gears = m[np.flatnonzero(np.diff(tr[m, 7]))] if len(m) > 1 else m[:0]
    idx = np.unique(np.r_[idx, gears])
    if len(idx) > MAX_FOOTPRINTS:
        idx = idx[np.linspace(0, len(idx) - 1, MAX_FOOTPRINTS).astype(int)]
    return idx


def draw_obstacles(ax: Any, tracks: list[ObstacleTrack], t0: float = -math.inf,
                    t1: float = math.inf, label: bool = True) -> list[str]:
    drawn = []
    for ob in tracks:
        m = np.flatnonzero((ob.t_s >= t0) & (ob.t_s <= t1))
        if len(m) == 0:
            continue
        drawn.append(ob.id)
        a, b = m[0], m[-1]
        if ob.moving:
            ax.plot(ob.x_m[m], ob.y_m[m], color=S.OBSTACLE, lw=0.9, alpha=0.7, zorder=4)
            ax.add_patch(plt_polygon(ob.corners_at(a), fill=False, ec=S.OBSTACLE, lw=0.8,
                                     ls="--", zorder=4))
            ax.plot(ob.x_m[a], ob.y_m[a], "o", color=S.OBSTACLE, ms=4, mfc="white", zorder=5)
        ax.add_patch(plt_polygon(ob.corners_at(b), fc=S.OBSTACLE, ec="darkred", alpha=0.55,
                                 lw=0.8, zorder=4))
        if ob.moving:
            ax.plot(ob.x_m[b], ob.y_m[b], "s", color="darkred", ms=4, zorder=5)
        if label:
            ax.annotate(ob.id, (ob.x_m[b], ob.y_m[b]), fontsize=6.5, color="darkred",
                        xytext=(3, 3), textcoords="offset points", zorder=6, clip_on=True)
    return drawn


def plt_polygon(xy: np.ndarray, **kw: Any) -> Any:
    from matplotlib.patches import Polygon

    return Polygon(xy, closed=True, **kw)


def draw_events(ax: Any, events: Sequence[PlacedEvent], ms: float) -> None:
    kinds: dict[str, list[PlacedEvent]] = {}
    for e in events:
        kinds.setdefault(e.kind, []).append(e)
    for kind, es in kinds.items():
        st = S.event_style(kind)
        ax.scatter([e.x_m for e in es], [e.y_m for e in es], marker=st.marker, color=st.colour,
                   s=ms * (1.6 if st.cim else 1.0), zorder=7, linewidths=1.2,
                   edgecolors="k" if st.marker not in "|_x12" else None)
