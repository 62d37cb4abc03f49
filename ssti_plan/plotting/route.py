"""Figure of a route on its map: the network (as ``map plot`` draws it), the MLR's lanes
highlighted by role (route / passing / opposing), the route's path, its lane changes and the
excluded points. Uses the Agg canvas directly (no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.plotting import style as S
from ssti_plan.plotting.map import draw_network
from ssti_plan.routing import EdgeKind, LaneGraph, Route

ROLE_STYLE = {
    "route": {"color": "tab:red", "lw": 3.0, "alpha": 0.55},
    "passing": {"color": "tab:green", "lw": 2.5, "alpha": 0.6},
    "opposing": {"color": "tab:cyan", "lw": 2.5, "alpha": 0.6},
}
"""How each MLR role is drawn (lane centreline over the MLR stretch)."""


def draw_route(ax, graph: LaneGraph, route: Route, mlr: MultiLaneRoute | None = None) -> None:
    """Draw the route (and its MLR) on a matplotlib Axes in the local frame [m]."""
    if mlr is not None:
        for ml in mlr.lanes:
            lo, hi = sorted((ml.s_start_m, ml.s_end_m))
            st = ml.polyline.stations
            ss = np.concatenate(([lo], st[(st > lo) & (st < hi)], [hi]))
            pts = np.array([ml.polyline.point_at(float(s)) for s in ss])
            ax.plot(pts[:, 0], pts[:, 1], solid_capstyle="round", zorder=4,
                    **ROLE_STYLE[ml.role])
    xy = np.array([graph.xy[graph.index[n]] for n in route.nodes]) if route.nodes else None
    if xy is not None and len(xy):
        ax.plot(xy[:, 0], xy[:, 1], color="black", lw=1.2, zorder=5)
        ax.plot(*xy[0], marker="o", color="black", ms=7, zorder=6)
        ax.plot(*xy[-1], marker="s", color="black", ms=7, zorder=6)
        kinds = route.kinds
        for i, k in enumerate(kinds):
            if k is EdgeKind.LANE_CHANGE:
                ax.annotate("", xy=xy[i + 1], xytext=xy[i], zorder=6,
                            arrowprops={"arrowstyle": "->", "color": "magenta", "lw": 1.5})
        for leg in route.legs[:-1]:
            p = graph.xy[graph.index[leg.to_id]]
            ax.plot(p[0], p[1], marker="*", color="gold", mec="black", ms=11, zorder=7)
    for wid in route.excluded.node_ids():
        i = graph.index.get(wid)
        if i is not None:
            ax.plot(*graph.xy[i], marker="x", color="red", ms=10, mew=2.5, zorder=8)
    start = route.start
    if start is not None:
        ax.plot(start.pose.x_m, start.pose.y_m, marker=(3, 0, np.degrees(start.pose.yaw_rad) - 90),
                color="black", ms=10, zorder=8)


def plot_route(graph: LaneGraph, route: Route, out: str | Path, mlr: MultiLaneRoute | None = None,
               title: str | None = None, size_in: float = 10.0, zoom: bool = True) -> Path:
    """Save a figure of ``route`` on its map to ``out``; returns the path. ``zoom`` frames the
    route (with a margin) instead of the whole map."""
    net = graph.network
    fig = Figure(figsize=(size_in, size_in * 0.8))
    ax = fig.add_subplot(1, 1, 1)
    draw_network(ax, net, graph.params.default_lane_width_m, show_waypoints=False)
    draw_route(ax, graph, route, mlr)
    pts = np.array([graph.xy[graph.index[n]] for n in route.nodes]) if zoom else graph.xy
    if len(pts):
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
        pad = 0.08 * max(x1 - x0, y1 - y0, 40.0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    n_lc = len(route.lane_changes)
    ax.set_title(title or f"{net.name}: {len(route.legs)} leg(s), {route.length_m:.0f} m, "
                 f"{n_lc} lane change(s)", fontsize=9)
    handles = [
        Line2D([], [], color="black", lw=1.2, label="route path"),
        Line2D([], [], label="MLR route lanes", **ROLE_STYLE["route"]),
        Line2D([], [], label="MLR passing lanes", **ROLE_STYLE["passing"]),
        Line2D([], [], label="MLR opposing lanes", **ROLE_STYLE["opposing"]),
        Line2D([], [], color="magenta", label="lane change"),
        Line2D([], [], marker="*", color="gold", mec="black", ls="", label="checkpoint reached"),
        Line2D([], [], marker="x", color="red", mew=2.5, ls="", label="excluded"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
              frameon=False)
    legs = []
    for leg in route.legs:
        p = graph.xy[graph.index[leg.to_id]]
        legs.append({"index": leg.index, "from": str(leg.from_id), "to": str(leg.to_id),
                     "checkpoint": leg.checkpoint, "length_m": round(leg.length_m, 2),
                     "end_m": [round(float(p[0]), 2), round(float(p[1]), 2)]})
    sidecar = {"kind": "route", "title": ax.get_title(), "map": net.name, "legs": legs,
               "lane_changes": n_lc, "excluded": sorted(str(w) for w in
                                                       route.excluded.node_ids()),
               "view_m": [round(v, 2) for v in (*ax.get_xlim(), *ax.get_ylim())],
               "legend": {"outside_map": True, "entries": [h.get_label() for h in handles]}}
    return S.save(fig, out, sidecar, dpi=130)
