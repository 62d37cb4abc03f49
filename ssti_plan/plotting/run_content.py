"""What a run holds, in drawable form: the timeline events placed on the map, the obstacle
tracks, the points a reroute excluded, and the zoomed insets around each place where the CIM
decided something (grouped by distance)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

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
