"""The map as the drive planner (:mod:`ssti_plan.drive_plan`) reads it: each lane's smooth
centreline (a spline through its RNDF waypoints, cached per lane) and the station of each of
its waypoints, where the path passes a node and its heading there, and the speed limit of a
segment or zone.

:class:`PlanMap` is the part of :class:`~ssti_plan.drive_plan.DrivePlanner` its steps (lane
changes, turns, zones) build on; these are the planner's public lane queries, which the
simulator, traffic and metrics use too.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from maneuvers import VehicleParams
from rndf import LaneId, RoadNetwork, SegmentId, WaypointId
from ssti_plan.drive_plan_build import DrivePlanParams, PlanError
from ssti_plan.path import ReferencePath

FloatArray = NDArray[np.float64]


class PlanMap:
    """The drive planner's map queries (its state, set by ``DrivePlanner.__init__``: the
    lane paths and waypoint positions cached, the map's segment ids, the MDF's speed
    limits, stop signs and checkpoints)."""

    net: RoadNetwork
    vehicle: VehicleParams
    params: DrivePlanParams
    default_lane_width_m: float
    limits: dict[int, float]
    stops: set[WaypointId]
    checkpoint_of: dict[WaypointId, int]
    _lanes: dict[LaneId, tuple[ReferencePath, FloatArray]]
    _lane_pos: dict[LaneId, dict[WaypointId, int]]
    _segment_ids: frozenset[SegmentId]

    def lane_path(self, lid: LaneId) -> tuple[ReferencePath, FloatArray]:
        """The lane's smooth centreline and the station of each of its waypoints."""
        if lid not in self._lanes:
            lane = self.net.lane(lid)
            xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
            if len(xy) < 2:
                raise PlanError(f"lane {lid} has fewer than two waypoints")
            length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
            if not length <= self.params.max_lane_length_m:
                raise PlanError(f"lane {lid} is {length / 1000:.1f} km long; drive plans are "
                                f"built for lanes of at most "
                                f"{self.params.max_lane_length_m / 1000:g} km (is a waypoint of "
                                "it mistyped? see the map's outlier_coordinate warnings)")
            self._lanes[lid] = ReferencePath.filleted(xy, ds_m=self.params.ds_m)
        return self._lanes[lid]

    def is_lane_waypoint(self, w: WaypointId) -> bool:
        """Whether ``w`` is a waypoint of a lane of this map (not a zone's perimeter point or
        spot)."""
        return w.b != 0 and w.a in self._segment_ids and self.net.has_lane(w.lane_id)

    def waypoint_station(self, w: WaypointId) -> tuple[ReferencePath, float]:
        """The lane path through lane waypoint ``w`` and ``w``'s station on it [m];
        :class:`PlanError` when ``w`` is not on its lane."""
        path, knots = self.lane_path(w.lane_id)
        pos = self._lane_pos.get(w.lane_id)
        if pos is None:
            lane = self.net.lane(w.lane_id)
            pos = self._lane_pos[w.lane_id] = {p.id: i for i, p in enumerate(lane.waypoints)}
        idx = pos.get(w)
        if idx is None:
            raise PlanError(f"waypoint {w} is not on lane {w.lane_id}")
        return path, float(knots[idx])

    def node_xy(self, w: WaypointId) -> tuple[float, float]:
        """Where the path passes a node: on a lane, the point of the lane's (corner-rounded)
        centreline at the waypoint's station; elsewhere the waypoint itself."""
        if self.is_lane_waypoint(w):
            path, s = self.waypoint_station(w)
            x, y, _, _ = path.sample(s)
            return x, y
        p = self.net.waypoint(w)
        return p.x_m, p.y_m

    def speed_limit(self, area: int) -> float:
        return min(self.limits.get(area, self.params.default_speed_mps),
                   self.vehicle.max_speed_mps)

    def node_heading_rad(self, w: WaypointId) -> float | None:
        """The lane path's heading at lane waypoint ``w`` [rad]; None off the lanes."""
        if self.is_lane_waypoint(w):
            path, s = self.waypoint_station(w)
            return float(path.sample(s)[2])
        return None
