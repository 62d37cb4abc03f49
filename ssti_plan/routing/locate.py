"""Locating the vehicle: a pose snaps to the nearest lane point whose heading agrees.

Every piece of every lane centreline (waypoint to waypoint) is a shapely ``LineString`` in one
STRtree, built once per lane graph. A query takes the pieces within a search radius (growing
the radius until something is found or ``max_radius_m`` is passed), projects the pose onto each
(between waypoints, not only at them), drops pieces whose heading differs from the yaw by more
than ``heading_tolerance_rad`` and keeps the nearest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rndf import LaneId, WaypointId
from ssti_plan.routing.lanes import LaneTable, heading_difference_rad


class LocateError(ValueError):
    """No lane near a pose has an agreeing heading (the message gives the pose and radius)."""


@dataclass(frozen=True, slots=True)
class LaneLocation:
    """A pose placed on a lane.

    lane: the lane; piece: the centreline piece from waypoint ``piece`` to ``piece + 1``
    (0-based); s_m: station along the lane [m]; lateral_m: signed offset, left positive [m];
    distance_m: distance from the pose to the foot point [m]; heading_error_rad: |yaw - lane
    heading| (0 when no yaw was given); prev_id / next_id: the waypoints before and after the
    foot point (equal to the same id at the lane's ends); to_next_m: along-lane distance from
    the foot point to ``next_id`` [m].
    """

    lane: LaneId
    piece: int
    s_m: float
    lateral_m: float
    distance_m: float
    heading_error_rad: float
    prev_id: WaypointId
    next_id: WaypointId
    to_next_m: float


@dataclass(frozen=True)
class LocateParams:
    """heading_tolerance_rad: largest accepted |yaw - lane heading|; radius_m: first search
    radius; max_radius_m: give up beyond this distance from any lane [m]."""

    heading_tolerance_rad: float = math.radians(60.0)
    radius_m: float = 10.0
    max_radius_m: float = 100.0


DEFAULT_LOCATE = LocateParams()


class Locator:
    """Nearest-lane queries over one :class:`LaneTable` (STRtree built once)."""

    def __init__(self, lanes: LaneTable, params: LocateParams = DEFAULT_LOCATE) -> None:
        from shapely import STRtree, linestrings

        self.lanes = lanes
        self.params = params
        lane_ids: list[LaneId] = []
        a_list: list[np.ndarray] = []
        piece_lane: list[int] = []
        piece_k: list[int] = []
        for li, (lid, poly) in enumerate(lanes.polylines.items()):
            lane_ids.append(lid)
            m = len(poly) - 1
            if m < 1:
                continue
            a_list.append(np.stack([poly.xy[:-1], poly.xy[1:]], axis=1))
            piece_lane.extend([li] * m)
            piece_k.extend(range(m))
        self._lane_ids = lane_ids
        segs = np.concatenate(a_list) if a_list else np.zeros((0, 2, 2))
        self._a = segs[:, 0, :]
        self._b = segs[:, 1, :]
        self._lane = np.asarray(piece_lane, dtype=np.int64)
        self._k = np.asarray(piece_k, dtype=np.int64)
        d = self._b - self._a
        self._head = np.arctan2(d[:, 1], d[:, 0])
        self._tree = STRtree(linestrings(segs)) if len(segs) else None

    def locate(self, x_m: float, y_m: float, yaw_rad: float | None = None) -> LaneLocation:
        """The nearest lane point to (x, y) whose heading agrees with ``yaw_rad`` (any heading
        when None). Raises :class:`LocateError` when there is none within ``max_radius_m``."""
        from shapely import Point

        if self._tree is None:
            raise LocateError("the map has no lane with two or more waypoints")
        p = np.array([x_m, y_m], dtype=float)
        r = self.params.radius_m
        pt = Point(x_m, y_m)
        while True:
            cand = self._tree.query(pt, predicate="dwithin", distance=r)
            if len(cand):
                best = self._best(p, np.asarray(cand, dtype=np.int64), yaw_rad)
                if best is not None:
                    return best
            if r >= self.params.max_radius_m:
                break
            r = min(r * 3.0, self.params.max_radius_m)
        what = "" if yaw_rad is None else f" with a heading within {math.degrees(self.params.heading_tolerance_rad):.0f} deg of {math.degrees(yaw_rad):.1f} deg"
        raise LocateError(
            f"no lane{what} within {self.params.max_radius_m:.0f} m of ({x_m:.2f}, {y_m:.2f})"
        )

    def _best(self, p: np.ndarray, cand: np.ndarray, yaw: float | None) -> LaneLocation | None:
        a, b = self._a[cand], self._b[cand]
        d = b - a
        len2 = (d * d).sum(axis=1)
        t = np.clip(((p - a) * d).sum(axis=1) / np.where(len2 > 0, len2, 1.0), 0.0, 1.0)
        foot = a + t[:, None] * d
        dist = np.hypot(*(p - foot).T)
        if yaw is not None:
            err = np.array([heading_difference_rad(yaw, h) for h in self._head[cand]])
            ok = err <= self.params.heading_tolerance_rad
            if not ok.any():
                return None
            dist = np.where(ok, dist, np.inf)
        else:
            err = np.zeros(len(cand))
        j = int(np.argmin(dist))
        piece = int(cand[j])
        lid = self._lane_ids[int(self._lane[piece])]
        poly = self.lanes.polyline(lid)
        k = int(self._k[piece])
        seg = math.sqrt(float(len2[j]))
        s = float(poly.stations[k] + t[j] * seg)
        cross = float(d[j, 0] * (p[1] - a[j, 1]) - d[j, 1] * (p[0] - a[j, 0]))
        lateral = cross / seg if seg > 0 else 0.0
        at_end = t[j] >= 1.0 and k + 1 == len(poly) - 1
        nxt = k + 1
        return LaneLocation(
            lane=lid, piece=k, s_m=s, lateral_m=lateral, distance_m=float(dist[j]),
            heading_error_rad=float(err[j]), prev_id=poly.ids[k], next_id=poly.ids[nxt],
            to_next_m=0.0 if at_end else float(poly.stations[nxt] - s),
        )
