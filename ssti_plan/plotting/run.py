"""Figures of a closed-loop run (docs/plotting.md):

- ``run.png``: the part of the map the run used, the planned and the driven path (coloured by
  speed), every timeline event as a marker, obstacle tracks with their start and end, the
  points a reroute excluded, and one zoomed inset around each place where the CIM decided
  something (blockage, back-up, K-/U-turn with the footprints coloured by gear, reroute, pass,
  lane changes, waits, safety stops); the legend below the map.
- ``traces.png``: speed with the plan's speed cap, acceleration, steering with its limit,
  lateral error, the lead gap and time to collision (from the obstacle log), and a gear /
  behaviour band, with a line at every CIM event.
- ``run.gif`` (``--gif``): a camera following the car with its footprint, the obstacles and a
  clock.

Each figure writes a sidecar JSON beside it (``run.png.json``, ...) listing what was drawn
(events with times and positions, insets with their extents, obstacles, excluded points)."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.gridspec import GridSpec
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ssti_plan.plotting import style as S

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult

MAX_INSETS = 6
"""At most this many insets; CIM events are grouped by place until they fit."""
GROUP_RADII_M = (40.0, 80.0, 160.0, 320.0, 640.0, math.inf)
"""The distances [m] tried in turn to group CIM events into insets."""
INSET_MIN_M = 36.0
"""An inset spans at least this many metres each way."""
INSET_REACH_M = 25.0
"""Driven path within this distance [m] of an inset's events widens it."""
WINDOW_BEFORE_S, WINDOW_AFTER_S = 4.0, 10.0
"""An inset shows the path driven from this long before its first event to this long after
its last (and to the end of the manoeuvre its events started)."""
MAX_FOOTPRINTS = 40
SOLO_KINDS = frozenset({"k_turn", "u_turn"})
"""Turnarounds get an inset of their own, framing just the manoeuvre (from 1 s before it to
2 s after its last move), so that its footprints can be told apart."""
SOLO_MIN_M = 22.0
"""A turnaround's inset spans at least this many metres each way."""


@dataclass(frozen=True)
class PlacedEvent:
    """A timeline event at the car's pose when it happened (rear axle, map frame)."""

    index: int
    t_s: float
    kind: str
    where: str
    detail: str
    x_m: float
    y_m: float
    yaw_rad: float

    @property
    def cim(self) -> bool:
        return S.event_style(self.kind).cim


@dataclass(frozen=True)
class Inset:
    """A zoomed view of run.png around a group of CIM events."""

    label: str
    events: tuple[int, ...]  # PlacedEvent.index of the CIM events it was made for
    t_start_s: float
    t_end_s: float
    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def contains(self, x_m: float, y_m: float) -> bool:
        return self.x_min_m <= x_m <= self.x_max_m and self.y_min_m <= y_m <= self.y_max_m


@dataclass(frozen=True)
class ObstacleTrack:
    """One obstacle's logged boxes (every deliberative tick it was near the car)."""

    id: str
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    length_m: float
    width_m: float

    @property
    def moving(self) -> bool:
        return bool(np.hypot(self.x_m[-1] - self.x_m[0], self.y_m[-1] - self.y_m[0]) > 0.5)

    def corners_at(self, k: int) -> np.ndarray:
        return S.box_corners(float(self.x_m[k]), float(self.y_m[k]), float(self.yaw_rad[k]),
                             self.length_m, self.width_m)


# ---- what a run holds, in drawable form -----------------------------------------------------
def _pose_at(tr: np.ndarray, t_s: float) -> tuple[float, float, float]:
    if len(tr) == 0:
        return 0.0, 0.0, 0.0
    i = int(np.clip(np.searchsorted(tr[:, 0], t_s), 0, len(tr) - 1))
    return float(tr[i, 1]), float(tr[i, 2]), float(tr[i, 3])


def place_events(result: RunResult) -> list[PlacedEvent]:
    """The timeline's events (``*_done`` left out) at the car's pose when they happened."""
    out = []
    for k, e in enumerate(S.timeline_events(result.events)):
        x, y, yaw = _pose_at(result.trace, e.t_s)
        out.append(PlacedEvent(k, e.t_s, e.kind, e.where, e.detail, x, y, yaw))
    return out


def obstacle_tracks(result: RunResult) -> list[ObstacleTrack]:
    rows: dict[str, list[tuple[float, ...]]] = {}
    for t, oid, x, y, yaw, length, width in result.obstacles:
        rows.setdefault(oid, []).append((t, x, y, yaw, length, width))
    out = []
    for oid, r in rows.items():
        a = np.array(r)
        out.append(ObstacleTrack(oid, a[:, 0], a[:, 1], a[:, 2], a[:, 3], float(a[0, 4]),
                                 float(a[0, 5])))
    return out


_WP = re.compile(r"\b(\d+)\.(\d+)\.(\d+)\b")


def excluded_points(result: RunResult) -> list[tuple[str, float, float]]:
    """The waypoints a reroute (or the unreachable end) excluded: (id, x, y)."""
    from rndf import WaypointId

    texts = [e.detail.split("excluding", 1)[1] for e in result.events
             if e.kind in ("reroute", "unreachable") and "excluding" in e.detail]
    if result.unreachable is not None:
        texts.extend(str(x) for x in result.unreachable.get("excluded", []))
    seen: dict[str, tuple[str, float, float]] = {}
    for text in texts:
        for m in _WP.finditer(text):
            wid = m.group(0)
            if wid in seen:
                continue
            try:
                w = result.network.waypoint(WaypointId.parse(wid))
            except (KeyError, ValueError):
                continue
            seen[wid] = (wid, float(w.x_m), float(w.y_m))
    return list(seen.values())


DONE_OF = {"k_turn": "turnaround_done", "u_turn": "turnaround_done",
           "back_up": "back_up_done", "lane_change": "lane_change_done",
           "pass": "lane_change_done", "abort_pass": "lane_change_done"}
"""The event that ends the manoeuvre an event starts (its last one within a minute)."""


def _window_end(result: RunResult, events: Sequence[PlacedEvent]) -> float:
    """After the group's last event, to the end of the manoeuvres its events started (their
    ``*_done`` events within a minute) plus WINDOW_AFTER_S."""
    end = max(e.t_s for e in events)
    for ev in events:
        done = DONE_OF.get(ev.kind)
        for e in result.events:
            if e.kind == done and ev.t_s <= e.t_s <= ev.t_s + 60.0:
                end = max(end, e.t_s)
    return end + WINDOW_AFTER_S


def find_insets(result: RunResult, events: Sequence[PlacedEvent],
                max_insets: int = MAX_INSETS) -> list[Inset]:
    """Group the CIM events by place (each within a radius of its group's first event, the
    smallest radius of GROUP_RADII_M that gives at most ``max_insets`` groups) and frame each
    group: its events, the path driven around them and the obstacles there."""
    cim = [e for e in events if e.cim]
    if not cim:
        return []
    groups: list[list[PlacedEvent]] = []
    for radius in GROUP_RADII_M:
        groups = []
        for e in cim:
            for g in groups if e.kind not in SOLO_KINDS else ():
                if g[0].kind not in SOLO_KINDS and \
                        math.hypot(e.x_m - g[0].x_m, e.y_m - g[0].y_m) <= radius:
                    g.append(e)
                    break
            else:
                groups.append([e])
        if len(groups) <= max_insets:
            break
    tr = result.trace
    tracks = obstacle_tracks(result)
    out = []
    for k, g in enumerate(groups):
        solo = g[0].kind in SOLO_KINDS
        if solo:  # the manoeuvre alone
            t0 = g[0].t_s - 1.0
            t1 = _window_end(result, g) - WINDOW_AFTER_S + 2.0
        else:
            t0 = min(e.t_s for e in g) - WINDOW_BEFORE_S
            t1 = _window_end(result, g)
        ex = np.array([(e.x_m, e.y_m) for e in g])
        cx, cy = ex.mean(axis=0)
        reach = math.inf if solo else INSET_REACH_M
        pts = [ex]
        if len(tr):
            m = (tr[:, 0] >= t0) & (tr[:, 0] <= t1)
            seg = tr[m][:, 1:3]
            near = np.hypot(seg[:, 0] - cx, seg[:, 1] - cy) <= min(reach, 60.0)
            pts.append(seg[near])
        for ob in tracks:
            m = (ob.t_s >= t0) & (ob.t_s <= t1)
            xy = np.column_stack([ob.x_m[m], ob.y_m[m]])
            pts.append(xy[np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= INSET_REACH_M])
        a = np.vstack([p for p in pts if len(p)])
        margin = 4.0 if solo else 6.0
        x0, y0 = a.min(axis=0) - margin
        x1, y1 = a.max(axis=0) + margin
        half = max(x1 - x0, y1 - y0, SOLO_MIN_M if solo else INSET_MIN_M) / 2  # square
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        out.append(Inset(chr(ord("A") + k), tuple(e.index for e in g), t0, t1,
                         mx - half, mx + half, my - half, my + half))
    return out


# ---- drawing ----------------------------------------------------------------------------------
def _lane_lines(result: RunResult) -> list[np.ndarray]:
    out = []
    for lane in result.network.lanes():
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
        if len(xy) >= 2:
            out.append(xy)
    return out


def _draw_map(ax: Any, result: RunResult, lines: list[np.ndarray], lw: float = 1.0) -> None:
    ax.add_collection(LineCollection(lines, colors=S.MAP_LANE, linewidths=lw, zorder=1))
    for zone in result.network.zones:
        pts = zone.perimeter.points
        xy = np.array([(w.x_m, w.y_m) for w in pts] + [(pts[0].x_m, pts[0].y_m)])
        ax.plot(xy[:, 0], xy[:, 1], color=S.MAP_ZONE, lw=0.8, ls="--", zorder=1)


def _lane_labels(ax: Any, result: RunResult, inset: Inset) -> list[str]:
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


def _gear_segments(tr: np.ndarray) -> tuple[list[np.ndarray], list[str]]:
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


def _footprint_times(tr: np.ndarray, t0: float, t1: float) -> np.ndarray:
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


def _draw_obstacles(ax: Any, tracks: list[ObstacleTrack], t0: float = -math.inf,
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


def _draw_events(ax: Any, events: Sequence[PlacedEvent], ms: float) -> None:
    kinds: dict[str, list[PlacedEvent]] = {}
    for e in events:
        kinds.setdefault(e.kind, []).append(e)
    for kind, es in kinds.items():
        st = S.event_style(kind)
        ax.scatter([e.x_m for e in es], [e.y_m for e in es], marker=st.marker, color=st.colour,
                   s=ms * (1.6 if st.cim else 1.0), zorder=7, linewidths=1.2,
                   edgecolors="k" if st.marker not in "|_x12" else None)


def plot_run(result: RunResult, out: Path, title: str | None = None) -> Path:
    """run.png and run.png.json (see the module doc)."""
    with matplotlib.rc_context(S.RC):
        return _plot_run(result, Path(out), title)


def _plot_run(result: RunResult, out: Path, title: str | None) -> Path:
    tr = result.trace
    events = place_events(result)
    insets = find_insets(result, events)
    tracks = obstacle_tracks(result)
    excluded = excluded_points(result)
    lines = _lane_lines(result)
    n_in = len(insets)
    cols = 0 if n_in == 0 else (1 if n_in <= 3 else 2)
    rows = max(1, min(n_in, 3))
    fig = Figure(figsize=(10.0 + (6.5 if n_in == 1 else 4.6) * cols, 10.0))
    gs = GridSpec(rows, 2 + cols, figure=fig,
                  width_ratios=[1.0, 1.0] + [1.4 if n_in == 1 else 0.95] * cols,
                  hspace=0.3, wspace=0.2)
    ax = fig.add_subplot(gs[:, :2])
    _draw_map(ax, result, lines)
    for run in result.plan.runs:
        ax.plot(run.path.x_m, run.path.y_m, color=S.PLAN, lw=0.7, alpha=0.5, zorder=2)
    sc = None
    if len(tr) >= 2:
        step = max(1, len(tr) // 6000)
        xy = tr[::step, 1:3]
        segs = np.stack([xy[:-1], xy[1:]], axis=1)
        sc = LineCollection(segs, cmap=S.DRIVEN_CMAP, linewidths=2.0, zorder=3)
        sc.set_array(np.abs(tr[::step, 4][:-1]))
        ax.add_collection(sc)
    drawn_obs = _draw_obstacles(ax, tracks)
    if excluded:
        ax.scatter([p[1] for p in excluded], [p[2] for p in excluded], marker="X", s=90,
                   color=S.EXCLUDED, edgecolors="k", zorder=8)
        for wid, x, y in excluded:
            ax.annotate(f"excluded {wid}", (x, y), fontsize=7, color=S.EXCLUDED,
                        xytext=(5, -9), textcoords="offset points", zorder=8)
    _draw_events(ax, events, 40)
    # the view: what the run used (the driven path, the obstacles, the excluded points)
    pts = [tr[:, 1:3]] if len(tr) else []
    pts += [np.column_stack([o.x_m, o.y_m]) for o in tracks]
    pts += [np.array([(p[1], p[2]) for p in excluded])] if excluded else []
    pts += [np.array([(i.x_min_m, i.y_min_m), (i.x_max_m, i.y_max_m)]) for i in insets]
    if pts:
        a = np.vstack(pts)
        (x0, y0), (x1, y1) = a.min(axis=0), a.max(axis=0)
        pad = max(0.08 * max(x1 - x0, y1 - y0), 25.0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    for ins in insets:
        ax.add_patch(Rectangle((ins.x_min_m, ins.y_min_m), ins.x_max_m - ins.x_min_m,
                               ins.y_max_m - ins.y_min_m, fill=False, ec="k", lw=0.9,
                               zorder=9))
        ax.annotate(ins.label, (ins.x_min_m, ins.y_max_m), fontsize=10, weight="bold",
                    xytext=(2, 2), textcoords="offset points", zorder=9)
    j = result.to_json()
    head = title or result.network.name
    ax.set_title(f"{head}: {j['outcome']}, {len(result.checkpoints_reached)} checkpoints, "
                 f"{j['collisions']} collisions, {j['sim_time_s']:.0f} s simulated")
    inset_docs = []
    for k, ins in enumerate(insets):
        iax = fig.add_subplot(gs[k % rows, 2 + k // rows])
        inset_docs.append(_draw_inset(iax, result, ins, events, tracks, excluded, lines))
    if sc is not None:
        cb = fig.colorbar(sc, ax=ax, orientation="horizontal", fraction=0.035, pad=0.07,
                          aspect=40)
        cb.set_label("speed driven [m/s]")
    kinds = list(dict.fromkeys(e.kind for e in events))
    handles = [Line2D([], [], color=S.PLAN, lw=1, label="planned path (last plan)")]
    handles += [Line2D([], [], color=S.GEAR_COLOURS[g], lw=2, label=f"driven in {g} (insets)")
                for g in ("drive", "reverse")]
    if tracks:
        handles += [Patch(fc=S.OBSTACLE, alpha=0.55, ec="darkred", label="obstacle (last seen)"),
                    Line2D([], [], marker="o", mfc="white", color=S.OBSTACLE, ls="-",
                           label="obstacle track from its start"),
                    Line2D([], [], marker="s", color="darkred", ls="", label="obstacle end")]
    if excluded:
        handles.append(Line2D([], [], marker="X", color=S.EXCLUDED, ls="", ms=8,
                              label="excluded by reroute"))
    handles += [S.legend_handle(k) for k in kinds]
    fig.legend(handles=handles, loc="lower center", ncol=min(7, len(handles)),
               frameon=False, bbox_to_anchor=(0.5, -0.01))
    fig.subplots_adjust(left=0.05, right=0.98, top=0.95, bottom=0.04 + 0.025 *
                        math.ceil(len(handles) / 7))
    sidecar = {
        "kind": "run", "title": ax.get_title(), "map": result.network.name,
        "view_m": [round(v, 2) for v in (*ax.get_xlim(), *ax.get_ylim())],
        "legend": {"outside_map": True, "entries": [h.get_label() for h in handles]},
        "events": [{"index": e.index, "t_s": round(e.t_s, 3), "kind": e.kind,
                    "where": e.where, "detail": e.detail, "x_m": round(e.x_m, 3),
                    "y_m": round(e.y_m, 3), "cim": e.cim, "marker": S.event_style(e.kind).marker,
                    "inset": next((i.label for i in insets if e.index in i.events), None)}
                   for e in events],
        "insets": inset_docs,
        "obstacles": [_track_doc(o) for o in tracks if o.id in drawn_obs],
        "excluded": [{"id": w, "x_m": round(x, 3), "y_m": round(y, 3)} for w, x, y in excluded],
    }
    return S.save(fig, out, sidecar, dpi=100, tight=False)


def _track_doc(o: ObstacleTrack) -> dict[str, Any]:
    return {"id": o.id, "moving": o.moving, "length_m": o.length_m, "width_m": o.width_m,
            "t_start_s": round(float(o.t_s[0]), 3), "t_end_s": round(float(o.t_s[-1]), 3),
            "start_m": [round(float(o.x_m[0]), 3), round(float(o.y_m[0]), 3)],
            "end_m": [round(float(o.x_m[-1]), 3), round(float(o.y_m[-1]), 3)]}


def _draw_inset(ax: Any, result: RunResult, ins: Inset, events: Sequence[PlacedEvent],
                tracks: list[ObstacleTrack], excluded: list[tuple[str, float, float]],
                lines: list[np.ndarray]) -> dict[str, Any]:
    tr = result.trace
    _draw_map(ax, result, lines, lw=2.5)
    lanes = _lane_labels(ax, result, ins)
    if len(tr):
        ax.plot(tr[:, 1], tr[:, 2], color="0.55", lw=0.8, zorder=2)
        w = tr[(tr[:, 0] >= ins.t_start_s) & (tr[:, 0] <= ins.t_end_s)]
        segs, gears = _gear_segments(w)
        ax.add_collection(LineCollection(segs, colors=[S.GEAR_COLOURS[g] for g in gears],
                                         linewidths=1.8, zorder=3))
    v = result.vehicle
    idx = _footprint_times(tr, ins.t_start_s, ins.t_end_s) if len(tr) else np.zeros(0, int)
    rings, colours = [], []
    for i in idx:
        rings.append(S.box_corners(tr[i, 1], tr[i, 2], tr[i, 3], v["length_m"], v["width_m"],
                                   rear_m=v["rear_overhang_m"]))
        colours.append(S.GEAR_COLOURS[S.GEAR_OF_SIGN.get(int(tr[i, 7]), "drive")])
    if rings:
        ax.add_collection(PolyCollection(rings, facecolors="none", edgecolors=colours,
                                         linewidths=0.7, alpha=0.8, zorder=4))
    obs = _draw_obstacles(ax, tracks, ins.t_start_s, ins.t_end_s)
    here = [e for e in events if ins.contains(e.x_m, e.y_m)
            and ins.t_start_s <= e.t_s <= ins.t_end_s]
    _draw_events(ax, here, 60)
    spots: list[list[PlacedEvent]] = []  # CIM events within 1.5 m share one label
    for e in (e for e in here if e.cim):
        spot = next((g for g in spots if math.hypot(e.x_m - g[0].x_m, e.y_m - g[0].y_m)
                     <= 1.5), None)
        if spot is None:
            spots.append([e])
        else:
            spot.append(e)
    for k, g in enumerate(spots):
        text = "\n".join(f"{e.kind} {e.t_s:.0f} s" for e in g)
        ax.annotate(text, (g[0].x_m, g[0].y_m), fontsize=6.5, va="top" if k % 2 else "bottom",
                    xytext=(5, -5 if k % 2 else 5), textcoords="offset points", zorder=9,
                    clip_on=True, bbox={"boxstyle": "round,pad=0.15", "fc": "white",
                                        "alpha": 0.75, "lw": 0})
    ex = [p for p in excluded if ins.contains(p[1], p[2])]
    if ex:
        ax.scatter([p[1] for p in ex], [p[2] for p in ex], marker="X", s=70, color=S.EXCLUDED,
                   edgecolors="k", zorder=8)
    ax.set_xlim(ins.x_min_m, ins.x_max_m)
    ax.set_ylim(ins.y_min_m, ins.y_max_m)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=6)
    kinds = list(dict.fromkeys(e.kind for e in events if e.index in ins.events))
    ax.set_title(f"{ins.label}: {', '.join(kinds)}  ({ins.t_start_s:.0f}-{ins.t_end_s:.0f} s)",
                 fontsize=8)
    return {"label": ins.label, "kinds": kinds, "events": list(ins.events),
            "t_start_s": round(ins.t_start_s, 3), "t_end_s": round(ins.t_end_s, 3),
            "extent_m": [round(x, 2) for x in (ins.x_min_m, ins.x_max_m, ins.y_min_m,
                                               ins.y_max_m)],
            "footprints": [{"t_s": round(float(tr[i, 0]), 3),
                            "gear": S.GEAR_OF_SIGN.get(int(tr[i, 7]), "drive")} for i in idx],
            "obstacles": obs, "lanes": lanes, "excluded": [p[0] for p in ex],
            "events_shown": [e.index for e in here]}


# ---- traces.png -------------------------------------------------------------------------------
def _runs_of(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of equal consecutive values."""
    if len(values) == 0:
        return []
    cut = np.flatnonzero(values[1:] != values[:-1]) + 1
    return list(zip(np.r_[0, cut].tolist(), np.r_[cut, len(values)].tolist(), strict=True))


def speed_cap_mps(result: RunResult) -> np.ndarray:
    """The last plan's speed cap at each trace sample (its nearest planned point within 3 m;
    NaN where the car drove off that plan, e.g. before a reroute)."""
    from scipy.spatial import cKDTree

    tr = result.trace
    runs = result.plan.runs
    if len(tr) == 0 or not runs:
        return np.full(len(tr), np.nan)
    xy = np.vstack([np.column_stack([r.path.x_m, r.path.y_m]) for r in runs])
    cap = np.concatenate([np.asarray(r.v_cap_mps, float) for r in runs])
    d, i = cKDTree(xy).query(tr[:, 1:3], distance_upper_bound=3.0)
    out = np.full(len(tr), np.nan)
    ok = np.isfinite(d)
    out[ok] = cap[i[ok]]
    return out


def lead_gap(result: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the obstacle log (ground truth, every deliberative tick): (t, gap, ttc) of the
    nearest box ahead in the car's corridor (its half width plus the box's half extent across
    the heading plus 0.3 m: a car in the next lane is not a lead): gap from the front bumper
    to the box's near side along the heading [m], time to collision at the closing speed of
    the last tick [s] (inf when not closing)."""
    tr = result.trace
    if not result.obstacles or len(tr) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    ids = [o[1] for o in result.obstacles]
    a = np.array([(o[0], o[2], o[3], o[4], o[5], o[6]) for o in result.obstacles])
    t, x, y, oyaw, length, width = a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5]
    vx, vy = np.zeros(len(a)), np.zeros(len(a))
    uid = np.array(ids)
    for oid in set(ids):
        k = np.flatnonzero(uid == oid)
        if len(k) >= 2:
            dt = np.maximum(np.diff(t[k]), 1e-6)
            vx[k[1:]] = np.diff(x[k]) / dt
            vy[k[1:]] = np.diff(y[k]) / dt
    i = np.clip(np.searchsorted(tr[:, 0], t), 0, len(tr) - 1)
    ex, ey, eyaw, ev = tr[i, 1], tr[i, 2], tr[i, 3], tr[i, 4]
    c, s = np.cos(eyaw), np.sin(eyaw)
    dx = (x - ex) * c + (y - ey) * s
    dy = -(x - ex) * s + (y - ey) * c
    v = result.vehicle
    front = v["length_m"] - v["rear_overhang_m"]
    # the box's half extents along and across the car's heading
    rel = oyaw - eyaw
    half_along = np.abs(length / 2 * np.cos(rel)) + np.abs(width / 2 * np.sin(rel))
    half_across = np.abs(length / 2 * np.sin(rel)) + np.abs(width / 2 * np.cos(rel))
    ahead = (dx > 0) & (np.abs(dy) <= v["width_m"] / 2 + half_across + 0.3)
    gap = np.where(ahead, dx - front - half_along, np.inf)
    closing = ev - (vx * c + vy * s)
    ttc = np.where(ahead & (closing > 0.1) & (gap > 0), np.maximum(gap, 0) / np.maximum(
        closing, 0.1), np.inf)
    times, start = np.unique(t, return_index=True)
    g = np.minimum.reduceat(gap, start)
    q = np.minimum.reduceat(ttc, start)
    return times, g, q


def plot_traces(result: RunResult, out: Path, title: str | None = None) -> Path:
    """traces.png and traces.png.json (see the module doc)."""
    with matplotlib.rc_context(S.RC):
        return _plot_traces(result, Path(out), title)


def _plot_traces(result: RunResult, out: Path, title: str | None) -> Path:
    tr = result.trace
    lt, gap, ttc = lead_gap(result)
    has_lead = bool(np.isfinite(gap).any())
    names = ["speed", "accel", "steer", "lateral_error"] + (["lead"] if has_lead else []) + \
        ["band"]
    ratios = [1.3, 0.9, 1.0, 0.8] + ([1.0] if has_lead else []) + [0.45]
    fig = Figure(figsize=(12, 1.9 * sum(ratios) + 1.0))
    axes = fig.subplots(len(names), 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ax = dict(zip(names, axes, strict=True))
    v = result.vehicle
    steer_lim_deg = math.degrees(math.atan(v["wheelbase_m"] / v["min_turn_radius_m"]))
    panels: dict[str, list[str]] = {}
    if len(tr):
        t = tr[:, 0]
        cap = speed_cap_mps(result)
        ax["speed"].plot(t, tr[:, 4], lw=0.9, label="speed")
        ax["speed"].plot(t, cap, lw=0.9, color="tab:red", ls="--",
                         label="speed cap of the last plan")
        ax["speed"].set_ylabel("speed [m/s]")
        ax["speed"].legend(loc="upper right", ncol=2)
        panels["speed"] = ["speed", "speed cap of the last plan"]
        ax["accel"].plot(t, tr[:, 6], lw=0.8, color="tab:orange")
        ax["accel"].set_ylabel("accel [m/s²]")
        panels["accel"] = ["accel"]
        ax["steer"].plot(t, np.degrees(tr[:, 5]), lw=0.8, color="tab:green", label="steering")
        for sgn in (1, -1):
            ax["steer"].axhline(sgn * steer_lim_deg, color="k", ls=":", lw=0.8,
                                label="limit for R_min" if sgn > 0 else None)
        ax["steer"].set_ylabel("steer [deg]")
        ax["steer"].legend(loc="upper right", ncol=2)
        panels["steer"] = ["steering", f"limit ±{steer_lim_deg:.1f} deg (atan(L / R_min))"]
        if tr.shape[1] > 9:
            ax["lateral_error"].plot(t, tr[:, 9], lw=0.8, color="tab:red")
        ax["lateral_error"].set_ylabel("lat err [m]")
        panels["lateral_error"] = ["lateral error to the path"]
    if has_lead:
        a = ax["lead"]
        a.plot(lt, np.where(np.isfinite(gap), gap, np.nan), color="tab:blue", lw=0.9,
               label="lead gap [m]")
        a.set_ylabel("lead gap [m]")
        b = a.twinx()
        b.plot(lt, np.where(np.isfinite(ttc), np.minimum(ttc, 30.0), np.nan), color="tab:red",
               lw=0.9, label="time to collision [s]")
        b.set_ylabel("TTC [s] (≤ 30)")
        b.set_ylim(0, 31)
        a.legend(handles=[*a.get_lines(), *b.get_lines()], loc="upper right", ncol=2)
        panels["lead"] = ["lead gap (obstacle log, nearest box ahead)", "time to collision"]
    band = ax["band"]
    bands: dict[str, list[dict[str, Any]]] = {"gear": [], "behavior": []}
    if len(tr):
        t = tr[:, 0]
        tend = np.r_[t[1:], t[-1]]
        for a0, a1 in _runs_of(tr[:, 7].astype(int)):
            g = S.GEAR_OF_SIGN.get(int(tr[a0, 7]), "drive")
            band.broken_barh([(t[a0], tend[a1 - 1] - t[a0])], (1.05, 0.9),
                             color=S.GEAR_COLOURS[g])
            bands["gear"].append({"gear": g, "t_start_s": round(float(t[a0]), 3),
                                  "t_end_s": round(float(tend[a1 - 1]), 3)})
        for a0, a1 in _runs_of(tr[:, 8].astype(int)):
            name = result.behaviors[int(tr[a0, 8])]
            band.broken_barh([(t[a0], tend[a1 - 1] - t[a0])], (0.05, 0.9),
                             color=S.BEHAVIOR_COLOURS.get(name, "0.8"))
            bands["behavior"].append({"behavior": name, "t_start_s": round(float(t[a0]), 3),
                                      "t_end_s": round(float(tend[a1 - 1]), 3)})
    band.set_ylim(0, 2)
    band.set_yticks([0.5, 1.5], ["behaviour", "gear"])
    used = list(dict.fromkeys(b["behavior"] for b in bands["behavior"]))
    gears = list(dict.fromkeys(b["gear"] for b in bands["gear"]))
    band.legend(handles=[Patch(color=S.GEAR_COLOURS[g], label=f"gear {g}") for g in gears] +
                [Patch(color=S.BEHAVIOR_COLOURS.get(n, "0.8"), label=n) for n in used],
                loc="upper center", bbox_to_anchor=(0.5, -0.55), ncol=min(10, len(gears) +
                                                                        len(used)),
                frameon=False)
    lines = [e for e in place_events(result) if e.cim]
    for e in lines:
        st = S.event_style(e.kind)
        for a in axes:
            a.axvline(e.t_s, color=st.colour, lw=0.8, alpha=0.8, ls="-", zorder=0)
    top = axes[0]
    for k, e in enumerate(lines):
        top.annotate(f"{e.kind}", (e.t_s, 1.0), xycoords=("data", "axes fraction"),
                     rotation=90, fontsize=6.5, va="bottom", ha="center",
                     color=S.event_style(e.kind).colour, xytext=(0, 2 + 28 * (k % 2)),
                     textcoords="offset points", annotation_clip=False)
    for a in axes[:-1]:
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    j = result.to_json()
    head = title or result.network.name
    fig.suptitle(f"{head}: {j['outcome']} at {j['sim_time_s']:.0f} s; CIM events marked",
                 y=0.995)
    fig.subplots_adjust(left=0.07, right=0.93, top=0.9, bottom=0.09, hspace=0.12)
    sidecar = {"kind": "traces", "title": fig._suptitle.get_text(), "panels": panels,
               "steer_limit_deg": round(steer_lim_deg, 3),
               "event_lines": [{"index": e.index, "t_s": round(e.t_s, 3), "kind": e.kind}
                               for e in lines],
               "bands": bands, "lead": {"shown": has_lead, "min_gap_m": S.rounded(
                   float(np.min(gap)) if len(gap) else math.inf),
                   "min_ttc_s": S.rounded(float(np.min(ttc)) if len(ttc) else math.inf)}}
    return S.save(fig, out, sidecar, dpi=100, tight=False)


# ---- what a figure must show ----------------------------------------------------------------
TURNAROUND_KINDS = frozenset({"k_turn", "u_turn", "back_up"})


def sidecar_problems(result: RunResult, run_doc: dict[str, Any],
                     traces_doc: dict[str, Any] | None = None) -> list[str]:
    """What run.png (``run_doc``: its sidecar) or traces.png (``traces_doc``) fails to show of
    ``result``: a timeline event not listed, a CIM event outside every inset or without its
    inset, a turnaround inset without footprints, an obstacle or excluded point not drawn, a
    CIM event without its line in traces.png. Empty: all shown."""
    out = []
    listed = {(round(e["t_s"], 3), e["kind"]): e for e in run_doc.get("events", [])}
    insets = {i["label"]: i for i in run_doc.get("insets", [])}
    for e in place_events(result):
        doc = listed.get((round(e.t_s, 3), e.kind))
        if doc is None:
            out.append(f"event {e.kind} at {e.t_s:.1f} s not in run.png")
            continue
        if not e.cim:
            continue
        ins = insets.get(doc.get("inset") or "")
        if ins is None:
            out.append(f"CIM event {e.kind} at {e.t_s:.1f} s has no inset")
            continue
        x0, x1, y0, y1 = ins["extent_m"]
        if not (x0 <= e.x_m <= x1 and y0 <= e.y_m <= y1) or doc["index"] not in \
                ins.get("events_shown", []):
            out.append(f"CIM event {e.kind} at {e.t_s:.1f} s not shown in inset {ins['label']}")
        if e.kind in TURNAROUND_KINDS and not ins.get("footprints"):
            out.append(f"inset {ins['label']} of {e.kind} has no footprints")
    drawn = {o["id"] for o in run_doc.get("obstacles", [])}
    for ob in obstacle_tracks(result):
        if ob.id not in drawn:
            out.append(f"obstacle {ob.id} not in run.png")
    shown = {p["id"] for p in run_doc.get("excluded", [])}
    for wid, _, _ in excluded_points(result):
        if wid not in shown:
            out.append(f"excluded point {wid} not in run.png")
    if traces_doc is not None:
        lines = {(round(x["t_s"], 3), x["kind"]) for x in traces_doc.get("event_lines", [])}
        for e in place_events(result):
            if e.cim and (round(e.t_s, 3), e.kind) not in lines:
                out.append(f"CIM event {e.kind} at {e.t_s:.1f} s has no line in traces.png")
    return out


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
    _draw_map(ax, result, _lane_lines(result), lw=2.0)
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
