"""Figure of an RNDF road network in the local metric frame.

Lanes are filled from their polygons and coloured by direction within their segment (the two
direction groups of :func:`rndf.geojson.direction_groups`), with an arrow showing the direction
of travel; waypoints, exits (entry/exit connections), stop signs, checkpoints, zones with their
perimeters and parking spots are drawn on top, with a scale bar; segment, lane and zone ids are
printed where the map is small enough for them to be read (LABEL_LANES_MAX, LABEL_SEGMENTS_MAX),
the figure grows with the map. The title is the map's name, the legend right of the map, and a
sidecar JSON (``OUT.png.json``) lists what was drawn (docs/plotting.md). Uses the Agg canvas
directly (no pyplot state).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

import rndf
from rndf import network_geometry
from rndf.geojson import DEFAULT_SPOT_WIDTH_M, direction_groups
from ssti_plan.plotting import style as S

GROUP_COLOURS = ("tab:blue", "tab:orange")
"""Fill colours of the two direction groups of a segment."""
MAX_LABELS = 80
"""Checkpoint numbers are printed only when the map has at most this many checkpoints."""
LABEL_LANES_MAX = 400
"""Lane ids are printed when the map has at most this many lanes (more would not be read)."""
LABEL_SEGMENTS_MAX = 600
"""Segment ids are printed when the map has at most this many segments."""


def nice_length_m(extent_m: float) -> float:
    """A round scale-bar length [m] (1, 2 or 5 times a power of ten) near a fifth of the
    extent."""
    target = max(extent_m / 5.0, 1e-3)
    exp = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10**exp <= target:
            return m * 10**exp
    return 10.0**exp  # pragma: no cover


def _rings(poly) -> list[np.ndarray]:
    if poly.is_empty:
        return []
    geoms = poly.geoms if poly.geom_type == "MultiPolygon" else [poly]
    return [np.asarray(g.exterior.coords) for g in geoms]


def draw_labels(ax, net: rndf.RoadNetwork, geo) -> dict[str, int | str]:
    """Segment ids (``S3``, bold, at the middle of the segment's lanes), lane ids (``3.1``, a
    third along each lane, clear of the direction arrow at its middle) and zone ids (``Z14``)
    where the map is small enough; returns how many of each were printed."""
    lanes = [lg for lg in geo.lanes() if lg.centerline_m.shape[0] >= 2 and lg.length_m > 0]
    segs: dict[int, list[np.ndarray]] = {}
    n_lanes = 0
    small = len(lanes) <= LABEL_LANES_MAX
    for lg in lanes:
        mid = np.array([np.interp(lg.length_m / 2, lg.stations_m, lg.centerline_m[:, i])
                        for i in (0, 1)])
        segs.setdefault(lg.lane_id.segment, []).append(mid)
        if small:
            s = lg.length_m / 3
            x = np.interp(s, lg.stations_m, lg.centerline_m[:, 0])
            y = np.interp(s, lg.stations_m, lg.centerline_m[:, 1])
            ax.annotate(str(lg.lane_id), (x, y), fontsize=5.5, color="0.15", ha="center",
                        va="center", zorder=9, clip_on=True,
                        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "alpha": 0.6,
                              "lw": 0})
            n_lanes += 1
    n_segs = 0
    if len(segs) <= LABEL_SEGMENTS_MAX:
        for seg, mids in segs.items():
            x, y = np.mean(mids, axis=0)
            ax.annotate(f"S{seg}", (x, y), fontsize=7.5, weight="bold", color="navy",
                        ha="center", va="center", xytext=(0, 9), textcoords="offset points",
                        zorder=9, clip_on=True)
            n_segs += 1
    for zone in net.zones:
        pts = np.array([(w.x_m, w.y_m) for w in zone.perimeter.points])
        if len(pts):
            ax.annotate(f"Z{zone.id}", tuple(pts.mean(axis=0)), fontsize=7.5, weight="bold",
                        color="purple", ha="center", va="center", zorder=9, clip_on=True)
    why = "" if small else f"more than {LABEL_LANES_MAX} lanes: lane ids left out"
    return {"lanes": n_lanes, "segments": n_segs, "zones": len(net.zones), "note": why}


def draw_network(ax, net: rndf.RoadNetwork, default_lane_width_m: float = 3.66,
                 show_waypoints: bool = True, labels: bool = True) -> dict[str, int | str]:
    """Draw ``net`` on a matplotlib Axes (local frame, metres); returns what
    :func:`draw_labels` printed (nothing without ``labels``)."""
    geo = network_geometry(net, default_lane_width_m)
    groups = direction_groups(net, default_lane_width_m)
    polys: list[np.ndarray] = []
    colours: list[str] = []
    for lg in geo.lanes():
        for ring in _rings(lg.polygon):
            polys.append(ring)
            colours.append(GROUP_COLOURS[groups.get(lg.lane_id, 0)])
    if polys:
        ax.add_collection(PolyCollection(polys, facecolors=colours, edgecolors="none",
                                         alpha=0.45, zorder=1))
    lines = [lg.centerline_m for lg in geo.lanes() if lg.centerline_m.shape[0] >= 2]
    if lines:
        ax.add_collection(LineCollection(lines, colors="0.25", linewidths=0.6, zorder=2))
    # direction arrows at the middle of each lane
    arrows = []
    for lg in geo.lanes():
        if lg.centerline_m.shape[0] >= 2 and lg.length_m > 0:
            s = lg.length_m / 2.0
            x = np.interp(s, lg.stations_m, lg.centerline_m[:, 0])
            y = np.interp(s, lg.stations_m, lg.centerline_m[:, 1])
            k = min(int(np.searchsorted(lg.stations_m, s)), lg.headings_rad.shape[0] - 1)
            arrows.append((x, y, math.cos(lg.headings_rad[k]), math.sin(lg.headings_rad[k])))
    if arrows:
        a = np.array(arrows)
        ax.quiver(a[:, 0], a[:, 1], a[:, 2], a[:, 3], color="k", width=0.0025, scale=60,
                  zorder=5)
    if show_waypoints:
        wp = np.array([(w.x_m, w.y_m) for w in net.waypoints()])
        if wp.size:
            ax.plot(wp[:, 0], wp[:, 1], ".", color="0.35", ms=1.5, zorder=3)
    exits = [((net.waypoint(e.from_id).x_m, net.waypoint(e.from_id).y_m),
              (net.waypoint(e.to_id).x_m, net.waypoint(e.to_id).y_m)) for e in net.exits()]
    if exits:
        ax.add_collection(LineCollection(exits, colors="tab:purple", linewidths=0.6,
                                         linestyles="dashed", alpha=0.8, zorder=2))
    stops = np.array([(net.waypoint(s).x_m, net.waypoint(s).y_m) for s in net.stops()])
    if stops.size:
        ax.plot(stops[:, 0], stops[:, 1], "8", color="tab:red", ms=5, mec="k", mew=0.4,
                zorder=6)
    cps = list(net.checkpoints())
    if cps:
        xy = np.array([(net.waypoint(c.waypoint_id).x_m, net.waypoint(c.waypoint_id).y_m)
                       for c in cps])
        ms = 7 if len(cps) <= MAX_LABELS else 4          # keep big maps readable
        ax.plot(xy[:, 0], xy[:, 1], "*", color="tab:green", ms=ms, mec="k", mew=0.3, zorder=7)
        if len(cps) <= MAX_LABELS:
            for c, (x, y) in zip(cps, xy, strict=True):
                ax.annotate(str(c.checkpoint_id), (x, y), textcoords="offset points",
                            xytext=(3, 3), fontsize=6, color="darkgreen", zorder=8)
    for zone in net.zones:
        for ring in _rings(geo.zone_polygon(zone.id)):
            ax.fill(ring[:, 0], ring[:, 1], fc="thistle", ec="purple", lw=1.0, alpha=0.5,
                    zorder=1)
        for spot in zone.spots:
            xy = np.array([(w.x_m, w.y_m) for w in spot.waypoints])
            if xy.shape[0] >= 2:
                d = xy[-1] - xy[0]
                n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-9)
                half = (spot.width_m or DEFAULT_SPOT_WIDTH_M) / 2.0
                quad = np.array([xy[0] + n * half, xy[-1] + n * half, xy[-1] - n * half,
                                 xy[0] - n * half])
                ax.fill(quad[:, 0], quad[:, 1], fc="gold", ec="darkgoldenrod", lw=0.6,
                        alpha=0.8, zorder=4)
    return draw_labels(ax, net, geo) if labels else {"lanes": 0, "segments": 0, "zones": 0,
                                                     "note": "labels off"}


def plot_network(net: rndf.RoadNetwork, out: str | Path, default_lane_width_m: float = 3.66,
                 title: str | None = None, size_in: float | None = None) -> Path:
    """Save a figure of ``net`` to ``out`` (PNG or any format matplotlib infers) and its
    sidecar JSON; returns the path. ``size_in``: the figure's width (default: grows with the
    number of lanes, 10 to 22 inches, so that the ids stay readable)."""
    n_lanes = sum(1 for _ in net.lanes())
    if size_in is None:
        size_in = float(np.clip(10.0 * math.sqrt(max(n_lanes, 1) / 60.0), 10.0, 22.0))
    with matplotlib.rc_context(S.RC):
        fig = Figure(figsize=(size_in, size_in * 0.8))
        ax = fig.add_subplot(1, 1, 1)
        labels = draw_network(ax, net, default_lane_width_m)
        x0, y0, x1, y1 = network_geometry(net, default_lane_width_m).bounds_m()
        pad = 0.03 * max(x1 - x0, y1 - y0, 10.0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal")
        length = nice_length_m(max(x1 - x0, 1.0))
        label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
        ax.add_artist(AnchoredSizeBar(ax.transData, length, label, "lower right", pad=0.5,
                                      frameon=True, size_vertical=max(length / 50, 0.05)))
        frame = net.frame.describe()
        ax.set_xlabel(f"x east [m]   (local frame: {frame})")
        ax.set_ylabel("y north [m]")
        ax.set_title(title or net.name or "RNDF map", fontsize=11)
        handles = [
            Patch(fc=GROUP_COLOURS[0], alpha=0.45, label="lanes, direction A"),
            Patch(fc=GROUP_COLOURS[1], alpha=0.45, label="lanes, direction B (opposing A)"),
            Line2D([], [], color="tab:purple", ls="--", label="exit -> entry"),
            Line2D([], [], marker="8", color="tab:red", ls="", label="stop sign"),
            Line2D([], [], marker="*", color="tab:green", ls="", label="checkpoint"),
            Patch(fc="thistle", ec="purple", label="zone (Z id)"),
            Patch(fc="gold", ec="darkgoldenrod", label="parking spot"),
            Line2D([], [], ls="", marker="$S$", color="navy", label="segment id"),
            Line2D([], [], ls="", marker="$1.1$", color="0.15", ms=12, label="lane id"),
        ]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  frameon=False)
        sidecar = {"kind": "map", "title": ax.get_title(), "map": net.name, "frame": frame,
                   "lanes": n_lanes, "labels": labels, "size_in": round(size_in, 2),
                   "legend": {"outside_map": True, "entries": [h.get_label() for h in handles]}}
        return S.save(fig, out, sidecar, dpi=130)
