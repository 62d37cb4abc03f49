"""Scripted traffic: static boxes and movers that follow lanes with a speed profile.

A mover follows the route (on the lane graph) from its start waypoint through its ``via``
waypoints, along the same smooth paths the ego drives; its speed is piecewise linear in time
(``t_s`` knots) or in distance along its path (``s_m`` knots), so it may speed up, slow down
or stop. Its box centre is on the path. At the end of its path it stops there (``at_end:
stop``, the default) or leaves the map (``at_end: leave``: it turns off the road and is no
longer an obstacle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rndf import RoadNetwork, WaypointId
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.path import ReferencePath
from ssti_plan.perception import ObstacleBox
from ssti_plan.routing import RoutePlanner
from ssti_plan.sim.scenario import Mover, Recorded, StaticObstacle

TIME_EPS_S = 1e-6
"""A recorded vehicle is still there this long after its last state [s]: the simulated clock
sums control steps, so its last time step comes a rounding error late."""


class TrafficError(ValueError):
    """A traffic entry of a scenario cannot be placed (names the entry)."""


@dataclass(frozen=True)
class RecordedTrack:
    """A recorded trajectory as arrays: times [s], centre x, y [m], unwrapped yaw [rad], speed
    [m/s]."""

    spec: Recorded
    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    v_mps: np.ndarray

    @classmethod
    def of(cls, spec: Recorded) -> RecordedTrack:
        pts = spec.points
        yaw = np.unwrap(np.array([p.yaw_rad for p in pts], dtype=float))
        return cls(spec, np.array([p.t_s for p in pts], dtype=float),
                   np.array([p.x_m for p in pts], dtype=float),
                   np.array([p.y_m for p in pts], dtype=float), yaw,
                   np.array([p.v_mps for p in pts], dtype=float))

    def box(self, t_s: float) -> ObstacleBox | None:
        """The box at time ``t_s`` (None once it has left the map)."""
        if t_s > self.t_s[-1] + TIME_EPS_S and self.spec.at_end == "leave":
            return None
        x = float(np.interp(t_s, self.t_s, self.x_m))
        y = float(np.interp(t_s, self.t_s, self.y_m))
        yaw = float(np.interp(t_s, self.t_s, self.yaw_rad))
        v = float(np.interp(t_s, self.t_s, self.v_mps)) if t_s <= self.t_s[-1] else 0.0
        return ObstacleBox(self.spec.id, x, y, yaw, self.spec.length_m, self.spec.width_m,
                           v * math.cos(yaw), v * math.sin(yaw))


@dataclass
class MoverState:
    spec: Mover
    path: ReferencePath
    s_m: float
    v_mps: float
    t_knots: np.ndarray | None
    s_knots: np.ndarray | None
    v_knots: np.ndarray

    def speed_target(self, t_s: float) -> float:
        if self.t_knots is not None:
            return float(np.interp(t_s, self.t_knots, self.v_knots))
        assert self.s_knots is not None
        return float(np.interp(self.s_m, self.s_knots, self.v_knots))


class Traffic:
    """All scripted obstacles of a scenario; :meth:`step` advances the movers."""

    def __init__(self, net: RoadNetwork, routes: RoutePlanner, paths: DrivePlanner,
                 entries: tuple[StaticObstacle | Mover | Recorded, ...]) -> None:
        self.static: list[ObstacleBox] = []
        self.appear_at_s: list[float] = []  # per static box: when it appears [s]
        self.appear_within_m: list[float | None] = []  # ... or how near the ego must come
        self._shown: set[int] = set()
        self.movers: list[MoverState] = []
        self.recorded: list[RecordedTrack] = []
        self.t_s = 0.0
        for e in entries:
            if isinstance(e, StaticObstacle):
                self.static.append(self._place_static(net, paths, e))
                self.appear_at_s.append(e.appear_at_s)
                self.appear_within_m.append(e.appear_within_m)
            elif isinstance(e, Recorded):
                self.recorded.append(RecordedTrack.of(e))
            else:
                self.movers.append(self._place_mover(routes, paths, e))

    @staticmethod
    def _place_static(net: RoadNetwork, paths: DrivePlanner, e: StaticObstacle) -> ObstacleBox:
        if e.waypoint is None:
            assert e.x_m is not None and e.y_m is not None
            return ObstacleBox(e.id, e.x_m, e.y_m, e.yaw_rad, e.length_m, e.width_m)
        wid = WaypointId.parse(e.waypoint)
        try:
            path, s0 = paths.waypoint_station(wid)
        except (KeyError, ValueError) as exc:
            raise TrafficError(f"traffic {e.id!r}: waypoint {e.waypoint} is not a lane "
                               f"waypoint of {net.name!r}") from exc
        x, y, yaw, _ = path.sample(s0 + e.offset_m)
        x -= e.lateral_m * math.sin(yaw)
        y += e.lateral_m * math.cos(yaw)
        return ObstacleBox(e.id, x, y, yaw + e.yaw_rad, e.length_m, e.width_m)

    @staticmethod
    def _place_mover(routes: RoutePlanner, paths: DrivePlanner, e: Mover) -> MoverState:
        stops = [e.start, *e.via]
        nodes: list[WaypointId] = []
        try:
            legs = [routes.route(a, b) for a, b in zip(stops[:-1], stops[1:], strict=True)]
        except Exception as exc:  # NoRoute / KeyError: name the entry
            raise TrafficError(f"traffic {e.id!r}: no route through {stops}: {exc}") from exc
        if legs:
            route = legs[0]
            for extra in legs[1:]:
                route = type(route)(route.legs + extra.legs)
            plan = paths.plan(route)
            path = plan.runs[0].path
        else:
            wid = WaypointId.parse(e.start)
            lane_path, s0 = paths.waypoint_station(wid)
            path = lane_path.slice(s0, lane_path.length_m)
        del nodes
        t_knots = s_knots = None
        if e.speed[0].t_s is not None:
            t_knots = np.array([p.t_s for p in e.speed], dtype=float)
        else:
            s_knots = np.array([p.s_m for p in e.speed], dtype=float)
        v_knots = np.array([p.v_mps for p in e.speed], dtype=float)
        for knots, name in ((t_knots, "t_s"), (s_knots, "s_m")):
            if knots is not None and np.any(np.diff(knots) < 0):
                raise TrafficError(f"traffic {e.id!r}: speed knots must increase in {name}")
        if (t_knots is None) == (s_knots is None) or any(
                (p.t_s is None) != (e.speed[0].t_s is None) for p in e.speed):
            raise TrafficError(f"traffic {e.id!r}: give all speed knots in t_s or all in s_m")
        st = MoverState(e, path, float(e.start_offset_m), 0.0, t_knots, s_knots, v_knots)
        st.v_mps = st.speed_target(0.0)
        return st

    def step(self, t_s: float, dt_s: float) -> None:
        self.t_s = t_s + dt_s
        for m in self.movers:
            v = m.speed_target(t_s)
            m.v_mps = v if m.s_m < m.path.length_m else 0.0
            m.s_m = min(m.s_m + m.v_mps * dt_s, m.path.length_m)

    def boxes(self, ego_xy: tuple[float, float] | None = None) -> list[ObstacleBox]:
        """Every obstacle now (movers with their velocity; static boxes once they appeared:
        after their ``appear_at_s`` and, with ``appear_within_m``, once ``ego_xy`` came that
        near)."""
        out = []
        for i, b in enumerate(self.static):
            if self.appear_at_s[i] > self.t_s + 1e-9:
                continue
            near = self.appear_within_m[i]
            if near is not None and i not in self._shown:
                if ego_xy is None or math.hypot(b.x_m - ego_xy[0], b.y_m - ego_xy[1]) > near:
                    continue
                self._shown.add(i)
            out.append(b)
        for m in self.movers:
            if m.spec.at_end == "leave" and m.s_m >= m.path.length_m:
                continue
            x, y, yaw, _ = m.path.sample(m.s_m)
            out.append(ObstacleBox(m.spec.id, x, y, yaw, m.spec.length_m, m.spec.width_m,
                                   m.v_mps * math.cos(yaw), m.v_mps * math.sin(yaw)))
        for r in self.recorded:
            box = r.box(self.t_s)
            if box is not None:
                out.append(box)
        return out
