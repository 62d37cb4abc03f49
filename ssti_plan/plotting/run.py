"""``run.png``, the figure of a closed-loop run (docs/plotting.md): the part of the map the
run used, the planned and the driven path (coloured by speed), every timeline event as a
marker, obstacle tracks with their start and end, the points a reroute excluded, and one zoomed
inset around each place where the CIM decided something (blockage, back-up, K-/U-turn with the
footprints coloured by gear, reroute, pass, lane changes, waits, safety stops); the legend
below the map.

The other figures of a run: ``traces.png`` (``plotting.traces``) and ``run.gif``
(``plotting.run_gif``). Each figure writes a sidecar JSON beside it (``run.png.json``, ...)
listing what was drawn (events with times and positions, insets with their extents,
obstacles, excluded points); ``plotting.sidecar_check`` says what a figure must show."""

from __future__ import annotations

import math
from collections.abc import Sequence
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
from ssti_plan.plotting.run_content import (
    Inset,
    ObstacleTrack,
    PlacedEvent,
    excluded_points,
    find_insets,
    obstacle_tracks,
    place_events,
)
from ssti_plan.plotting.run_drawing import (
    draw_events,
    draw_map,
    draw_obstacles,
    footprint_times,
    gear_segments,
    lane_labels,
    lane_lines,
)

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult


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
    lines = lane_lines(result)
    n_in = len(insets)
    cols = 0 if n_in == 0 else (1 if n_in <= 3 else 2)
    rows = max(1, min(n_in, 3))
    fig = Figure(figsize=(10.0 + (6.5 if n_in == 1 else 4.6) * cols, 10.0))
    gs = GridSpec(rows, 2 + cols, figure=fig,
                  width_ratios=[1.0, 1.0] + [1.4 if n_in == 1 else 0.95] * cols,
                  hspace=0.3, wspace=0.2)
    ax = fig.add_subplot(gs[:, :2])
    draw_map(ax, result, lines)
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
    drawn_obs = draw_obstacles(ax, tracks)
    if excluded:
        ax.scatter([p[1] for p in excluded], [p[2] for p in excluded], marker="X", s=90,
                   color=S.EXCLUDED, edgecolors="k", zorder=8)
        for wid, x, y in excluded:
            ax.annotate(f"excluded {wid}", (x, y), fontsize=7, color=S.EXCLUDED,
                        xytext=(5, -9), textcoords="offset points", zorder=8)
    draw_events(ax, events, 40)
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
    draw_map(ax, result, lines, lw=2.5)
    lanes = lane_labels(ax, result, ins)
    if len(tr):
        ax.plot(tr[:, 1], tr[:, 2], color="0.55", lw=0.8, zorder=2)
        w = tr[(tr[:, 0] >= ins.t_start_s) & (tr[:, 0] <= ins.t_end_s)]
        segs, gears = gear_segments(w)
        ax.add_collection(LineCollection(segs, colors=[S.GEAR_COLOURS[g] for g in gears],
                                         linewidths=1.8, zorder=3))
    v = result.vehicle
    idx = footprint_times(tr, ins.t_start_s, ins.t_end_s) if len(tr) else np.zeros(0, int)
    rings, colours = [], []
    for i in idx:
        rings.append(S.box_corners(tr[i, 1], tr[i, 2], tr[i, 3], v["length_m"], v["width_m"],
                                   rear_m=v["rear_overhang_m"]))
        colours.append(S.GEAR_COLOURS[S.GEAR_OF_SIGN.get(int(tr[i, 7]), "drive")])
    if rings:
        ax.add_collection(PolyCollection(rings, facecolors="none", edgecolors=colours,
                                         linewidths=0.7, alpha=0.8, zorder=4))
    obs = draw_obstacles(ax, tracks, ins.t_start_s, ins.t_end_s)
    here = [e for e in events if ins.contains(e.x_m, e.y_m)
            and ins.t_start_s <= e.t_s <= ins.t_end_s]
    draw_events(ax, here, 60)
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
