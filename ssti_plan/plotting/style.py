"""The one style of every figure (run, traces, maneuvers, maps, routes): colours of gears,
behaviours and events, fonts, the footprint and obstacle-box geometry, and saving a figure
together with its sidecar JSON (``FIGURE.png.json``: what was drawn, for people and tests).

Figures are drawn on the Agg canvas directly (``matplotlib.figure.Figure``, no pyplot state),
so they are safe in threads (the HTTP service renders simulations in worker threads)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

RC = {"font.size": 8.5, "axes.titlesize": 10, "axes.labelsize": 8.5, "legend.fontsize": 7.5,
      "xtick.labelsize": 7.5, "ytick.labelsize": 7.5, "axes.grid": False,
      "figure.dpi": 100, "savefig.dpi": 110}
"""Matplotlib settings every figure is drawn with (``with matplotlib.rc_context(RC)``)."""

MAP_LANE = "0.78"
"""Lane centrelines in run figures."""
MAP_ZONE = "0.6"
PLAN = "tab:blue"
"""The planned path."""
DRIVEN_CMAP = "viridis"
"""The driven path coloured by speed."""
OBSTACLE = "tab:red"
EXCLUDED = "crimson"

GEAR_COLOURS = {"drive": "tab:blue", "reverse": "tab:red", "park": "0.45"}
"""Footprints, driven segments and the gear band by gear."""
GEAR_OF_SIGN = {1: "drive", -1: "reverse", 0: "park"}

BEHAVIOR_COLOURS = {
    "drive": "#c7e9c0", "follow": "#9ecae1", "stop": "#fdae6b", "wait": "#fdd0a2",
    "change_lane": "#bcbddc", "pass": "#807dba", "abort_pass": "#dadaeb",
    "back_up": "#fb6a4a", "k_turn": "#ef3b2c", "u_turn": "#cb181d", "reverse": "#fcbba1",
    "safe_stop": "#636363",
}
"""The behaviour band of traces.png (behaviours not listed get grey)."""


@dataclass(frozen=True)
class EventStyle:
    marker: str
    colour: str
    cim: bool  # a CIM decision (blockage, turnaround, reroute, pass, ...): gets an inset


EVENT_STYLES: dict[str, EventStyle] = {
    "start": EventStyle("o", "tab:green", False),
    "checkpoint": EventStyle("*", "tab:green", False),
    "finish": EventStyle("*", "gold", False),
    "stop_sign": EventStyle("s", "tab:red", False),
    "turn": EventStyle("o", "tab:orange", False),
    "spot": EventStyle("h", "goldenrod", False),
    "gear": EventStyle("P", "tab:brown", False),
    "follow": EventStyle("D", "tab:blue", True),
    "acc.engaged": EventStyle("d", "tab:cyan", False),
    "acc.released": EventStyle("d", "lightblue", False),
    "turnaround_plan": EventStyle(".", "0.3", False),
    "end": EventStyle("X", "0.2", False),
    "lane_change": EventStyle("^", "tab:purple", True),
    "blocked": EventStyle("X", "darkred", True),
    "back_up": EventStyle("v", "tab:red", True),
    "k_turn": EventStyle("<", "firebrick", True),
    "u_turn": EventStyle(">", "firebrick", True),
    "reroute": EventStyle("p", "magenta", True),
    "pass": EventStyle("^", "indigo", True),
    "abort_pass": EventStyle("v", "indigo", True),
    "wait": EventStyle("|", "darkorange", True),
    "gap_wait": EventStyle("|", "orange", True),
    "turn_hold": EventStyle("_", "darkorange", True),
    "turn_resume": EventStyle("_", "olive", True),
    "resume": EventStyle("1", "olive", True),
    "replan": EventStyle("2", "teal", True),
    "safe_stop": EventStyle("8", "black", True),
    "safety.stop": EventStyle("8", "black", True),
    "safety.cut": EventStyle("8", "dimgray", True),
    "plan_rejected": EventStyle("x", "black", True),
    "lane_change_failed": EventStyle("x", "tab:purple", True),
    "lane_change_abort": EventStyle("v", "tab:purple", True),
    "unreachable": EventStyle("X", "black", True),
    "collision": EventStyle("X", "black", True),
    "road_violation": EventStyle("x", "magenta", True),
}
"""Marker and colour of each event kind; ``cim``: the kinds that get an inset in run.png."""
OTHER_EVENT = EventStyle(".", "0.4", False)


def event_style(kind: str) -> EventStyle:
    return EVENT_STYLES.get(kind, OTHER_EVENT)


def timeline_events(events: Iterable[Any]) -> list[Any]:
    """The events of the printed timeline (``*_done`` ends are left out, as in
    :func:`ssti_plan.sim.record.timeline`)."""
    return [e for e in events if not e.kind.endswith("_done")]


def box_corners(x_m: float, y_m: float, yaw_rad: float, length_m: float, width_m: float,
                rear_m: float | None = None) -> np.ndarray:
    """The closed ring (5 x 2) of a box of ``length_m`` x ``width_m`` at a pose: centred on
    (x, y), or, with ``rear_m``, reaching ``rear_m`` behind it (a car's rear overhang behind
    its rear axle)."""
    back = length_m / 2 if rear_m is None else rear_m
    front = length_m - back
    h = width_m / 2
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    local = np.array([[front, h], [-back, h], [-back, -h], [front, -h], [front, h]])
    return local @ np.array([[c, s], [-s, c]]) + (x_m, y_m)


def legend_handle(kind: str) -> Line2D:
    st = event_style(kind)
    return Line2D([], [], marker=st.marker, color=st.colour, ls="", ms=7, label=kind)


def rounded(v: float, nd: int = 3) -> float | None:
    """A JSON-safe float (None for NaN / inf)."""
    return round(float(v), nd) if math.isfinite(v) else None


def save(fig: Figure, out: str | Path, sidecar: Mapping[str, Any], dpi: int = 110,
         tight: bool = True) -> Path:
    """Write ``fig`` to ``out`` and ``sidecar`` (what was drawn) to ``out`` + ``.json``;
    returns the figure's path. Folders are made."""
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=dpi, bbox_inches="tight" if tight else None)
    doc = {"figure": path.name, **sidecar}
    sidecar_path(path).write_text(json.dumps(doc, indent=1) + "\n", "utf-8")
    return path


def sidecar_path(figure: str | Path) -> Path:
    """Where the sidecar JSON of a figure is: ``run.png`` -> ``run.png.json``."""
    p = Path(figure)
    return p.with_name(p.name + ".json")


def read_sidecar(figure: str | Path) -> dict[str, Any]:
    return json.loads(sidecar_path(figure).read_text("utf-8"))
