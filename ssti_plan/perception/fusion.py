"""Fusion of tracked objects with the a priori lane map.

``LaneMap`` is built once per map: an STRtree over the lane polygons plus each lane's
centreline. Per frame:

- ``locate(objects)`` returns, for every object, the lanes its box overlaps (one bulk STRtree
  query for all boxes) with the object's station ``s`` and lateral offset along each lane, the
  extent of the box along the lane and its speed along the lane;
- ``world_view(ego, objects, ...)`` returns a frozen ``WorldView`` with what the CIM asks:
  per lane near the ego, the objects ahead (bumper-to-bumper gap and speed along the lane), the
  objects alongside and behind; the objects in the lanes opposing the ego lane, with those
  approaching flagged; and the objects on the planned path with their distance along it.

Directions: a lane near the ego is *same-direction* when its heading at the ego's foot point is
within 90 degrees of the ego lane's heading and *opposing* otherwise (or when the map lists it in
``LaneShape.opposing``). On an opposing lane, "ahead of the ego" means smaller station (the lane
runs towards the ego) and an object *approaches* when it moves along its lane faster than
``approach_speed_mps``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Protocol

import numpy as np
import shapely

from ssti_plan.perception.lanes import LaneShape
from ssti_plan.perception.types import Pose2D, box_corners_xy


class BoxLike(Protocol):
    """Anything with a box and a velocity: ``TrackedObject`` and ``ObstacleBox`` both are."""

    @property
    def id(self) -> int | str: ...
    @property
    def x_m(self) -> float: ...
    @property
    def y_m(self) -> float: ...
    @property
    def yaw_rad(self) -> float: ...
    @property
    def length_m(self) -> float: ...
    @property
    def width_m(self) -> float: ...
    @property
    def vx_mps(self) -> float: ...
    @property
    def vy_mps(self) -> float: ...


@dataclass(frozen=True)
class LanePlacement:
    """An object's place on one lane.

    lane_id: the lane. station_m: station of the box centre [m]. lateral_m: signed offset of
    the centre from the centreline [m] (+ left). s_min_m, s_max_m: extent of the box corners
    along the lane [m]. speed_along_mps: velocity component along the lane direction at the
    centre [m/s] (negative: moving against the lane). centre_in_lane: the centre lies inside the
    lane polygon (False: only part of the box overlaps the lane).
    """

    lane_id: str
    station_m: float
    lateral_m: float
    s_min_m: float
    s_max_m: float
    speed_along_mps: float
    centre_in_lane: bool


@dataclass(frozen=True)
class ObjectOnMap:
    """An object with every lane its box overlaps, nearest centreline first (empty when the
    object is off the road network)."""

    object_id: int | str
    x_m: float
    y_m: float
    speed_mps: float
    is_moving: bool
    lanes: tuple[LanePlacement, ...]

    @property
    def lane_ids(self) -> tuple[str, ...]:
        """Ids of the overlapped lanes, nearest centreline first."""
        return tuple(p.lane_id for p in self.lanes)

    def placement(self, lane_id: str) -> LanePlacement | None:
        """The placement on ``lane_id``, or None when the object does not overlap it."""
        for p in self.lanes:
            if p.lane_id == lane_id:
                return p
        return None


@dataclass(frozen=True)
class LaneObject:
    """An object as seen from the ego along one lane.

    object_id: the object. lane_id: the lane. gap_m: free distance along the lane [m] (ahead:
    from the ego front bumper to the object's nearest end; behind: from the object's nearest end
    to the ego rear bumper; alongside: 0). station_m, lateral_m: the object's place on the lane.
    speed_along_mps: its velocity along the lane direction [m/s]. closing_speed_mps: the rate at
    which the gap shrinks [m/s] (> 0: getting closer) given the ego speed. is_moving: the
    tracker's classification. approaching: (opposing lanes) it moves towards the ego.
    """

    object_id: int | str
    lane_id: str
    gap_m: float
    station_m: float
    lateral_m: float
    speed_along_mps: float
    closing_speed_mps: float
    is_moving: bool
    approaching: bool = False


@dataclass(frozen=True)
class LaneContext:
    """The ego relative to one nearby lane.

    lane_id: the lane. relation: ``"ego"``, ``"same_direction"`` or ``"opposing"``.
    ego_station_m: station of the ego's rear axle projected on the lane [m]. ego_lateral_m: its
    lateral offset [m]. ahead, alongside, behind: objects on the lane in each zone, nearest
    first.
    """

    lane_id: str
    relation: str
    ego_station_m: float
    ego_lateral_m: float
    ahead: tuple[LaneObject, ...]
    alongside: tuple[LaneObject, ...]
    behind: tuple[LaneObject, ...]


@dataclass(frozen=True)
class PathObject:
    """An object on the planned path. path_index: index of the path lane it is on.
    distance_m: along-path distance from the ego front bumper to its nearest end [m]."""

    object_id: int | str
    lane_id: str
    path_index: int
    distance_m: float
    speed_along_mps: float
    is_moving: bool


@dataclass(frozen=True)
class WorldView:
    """What the CIM reads about the world in one frame (frozen).

    t_s: time [s]. ego_lane_id: the lane the ego is in (None when it is in no lane polygon).
    lanes: per nearby lane id, a ``LaneContext``. opposing_lane_ids: the nearby lanes opposing
    the ego lane. objects: every object with its lane placements. path: objects on the planned
    path, nearest first.
    """

    t_s: float
    ego_lane_id: str | None
    lanes: Mapping[str, LaneContext]
    opposing_lane_ids: tuple[str, ...]
    objects: tuple[ObjectOnMap, ...]
    path: tuple[PathObject, ...]

    def ahead(self, lane_id: str) -> tuple[LaneObject, ...]:
        """Objects ahead of the ego on ``lane_id`` (empty if the lane is not near the ego)."""
        ctx = self.lanes.get(lane_id)
        return ctx.ahead if ctx is not None else ()

    def behind(self, lane_id: str) -> tuple[LaneObject, ...]:
        """Objects behind the ego on ``lane_id``."""
        ctx = self.lanes.get(lane_id)
        return ctx.behind if ctx is not None else ()

    def alongside(self, lane_id: str) -> tuple[LaneObject, ...]:
        """Objects beside the ego on ``lane_id`` (their extent overlaps the ego's)."""
        ctx = self.lanes.get(lane_id)
        return ctx.alongside if ctx is not None else ()

    def lead(self, lane_id: str) -> LaneObject | None:
        """The nearest object ahead on ``lane_id``, None when the lane ahead is clear."""
        a = self.ahead(lane_id)
        return a[0] if a else None

    def opposing_approaching(self) -> tuple[LaneObject, ...]:
        """Objects in the opposing lanes, ahead of the ego and moving towards it, nearest
        first."""
        out = [
            o for lid in self.opposing_lane_ids for o in self.lanes[lid].ahead if o.approaching
        ]
        return tuple(sorted(out, key=lambda o: o.gap_m))

    def opposing_ahead(self) -> tuple[LaneObject, ...]:
        """All objects (static or moving) ahead of the ego in the opposing lanes."""
        out = [o for lid in self.opposing_lane_ids for o in self.lanes[lid].ahead]
        return tuple(sorted(out, key=lambda o: o.gap_m))


@dataclass(frozen=True)
class EgoState:
    """The ego vehicle for fusion: rear-axle pose, speed [m/s] along its heading, overall
    length [m] and rear overhang (rear axle to rear bumper) [m]."""

    pose: Pose2D
    speed_mps: float = 0.0
    length_m: float = 4.8
    rear_overhang_m: float = 1.0

    @property
    def front_offset_m(self) -> float:
        """Rear axle to front bumper [m]."""
        return self.length_m - self.rear_overhang_m


class LaneMap:
    """The lanes of one map with a spatial index, built once and queried every frame.

    neighbour_radius_m: lanes whose centreline passes within this distance of the ego are
    "near" and get a ``LaneContext``. approach_speed_mps: speed towards the ego above which an
    object in an opposing lane counts as approaching.
    """

    def __init__(
        self,
        lanes: Sequence[LaneShape],
        neighbour_radius_m: float = 12.0,
        approach_speed_mps: float = 0.5,
    ) -> None:
        if not lanes:
            raise ValueError("LaneMap: no lanes")
        ids = [ln.lane_id for ln in lanes]
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"LaneMap: duplicate lane ids {dup}")
        if not neighbour_radius_m > 0.0:
            raise ValueError(f"LaneMap: neighbour_radius_m must be > 0, got {neighbour_radius_m}")
        self.lanes: tuple[LaneShape, ...] = tuple(lanes)
        self.neighbour_radius_m = float(neighbour_radius_m)
        self.approach_speed_mps = float(approach_speed_mps)
        self._by_id = {ln.lane_id: k for k, ln in enumerate(self.lanes)}
        self._polys = np.array([ln.polygon for ln in self.lanes], dtype=object)
        shapely.prepare(self._polys)
        self._tree = shapely.STRtree(self._polys)
        self._lines = np.array(
            [shapely.LineString(ln.centerline_xy) for ln in self.lanes], dtype=object
        )
        self._line_tree = shapely.STRtree(self._lines)

    def lane(self, lane_id: str) -> LaneShape:
        """The lane ``lane_id``; KeyError naming it if unknown."""
        try:
            return self.lanes[self._by_id[lane_id]]
        except KeyError:
            raise KeyError(f"LaneMap: unknown lane id {lane_id!r}") from None

    # -- per-object placement ---------------------------------------------------------------

    def locate(self, objects: Sequence[BoxLike]) -> tuple[ObjectOnMap, ...]:
        """Every object with the lanes its box overlaps (see ``LanePlacement``)."""
        if not objects:
            return ()
        prm = np.array(
            [(o.x_m, o.y_m, o.yaw_rad, o.length_m, o.width_m, o.vx_mps, o.vy_mps)
             for o in objects]
        )
        corners = box_corners_xy(prm[:, 0], prm[:, 1], prm[:, 2], prm[:, 3], prm[:, 4])
        boxes = shapely.polygons(corners)
        obj_idx, lane_idx = self._tree.query(boxes, predicate="intersects")
        centre_in = shapely.contains_xy(self._polys[lane_idx], prm[obj_idx, 0], prm[obj_idx, 1])
        per_obj: list[list[LanePlacement]] = [[] for _ in objects]
        # group the pairs by lane: one vectorised projection per lane
        order = np.argsort(lane_idx, kind="stable")
        obj_idx, lane_idx, centre_in = obj_idx[order], lane_idx[order], centre_in[order]
        bounds = np.flatnonzero(np.diff(lane_idx)) + 1
        for grp in np.split(np.arange(lane_idx.size), bounds):
            if grp.size == 0:
                continue
            lane = self.lanes[int(lane_idx[grp[0]])]
            oi = obj_idx[grp]
            pts = np.concatenate((prm[oi, :2], corners[oi].reshape(-1, 2)))
            s, lat, head = lane.project(pts)
            n = oi.size
            s_c, lat_c, head_c = s[:n], lat[:n], head[:n]
            s_corners = s[n:].reshape(n, 4)
            v_along = prm[oi, 5] * np.cos(head_c) + prm[oi, 6] * np.sin(head_c)
            for m in range(n):
                per_obj[int(oi[m])].append(
                    LanePlacement(
                        lane_id=lane.lane_id,
                        station_m=float(s_c[m]),
                        lateral_m=float(lat_c[m]),
                        s_min_m=float(s_corners[m].min()),
                        s_max_m=float(s_corners[m].max()),
                        speed_along_mps=float(v_along[m]),
                        centre_in_lane=bool(centre_in[grp[m]]),
                    )
                )
        out = []
        for k, o in enumerate(objects):
            placements = sorted(per_obj[k], key=lambda p: (not p.centre_in_lane, abs(p.lateral_m)))
            out.append(
                ObjectOnMap(
                    object_id=o.id,
                    x_m=float(o.x_m),
                    y_m=float(o.y_m),
                    speed_mps=math.hypot(o.vx_mps, o.vy_mps),
                    is_moving=bool(getattr(o, "is_moving", math.hypot(o.vx_mps, o.vy_mps) > 0)),
                    lanes=tuple(placements),
                )
            )
        return tuple(out)

    def on_path(self, obj: ObjectOnMap, path_lane_ids: Sequence[str]) -> bool:
        """True when the object overlaps any lane of the path."""
        wanted = set(path_lane_ids)
        return any(p.lane_id in wanted for p in obj.lanes)

    # -- the ego's lane -----------------------------------------------------------------------

    def ego_lane(self, pose: Pose2D) -> str | None:
        """The lane whose polygon contains the rear axle and whose direction is closest to the
        ego heading (within 90 degrees); None when there is none."""
        cand = self._tree.query(shapely.Point(pose.x_m, pose.y_m), predicate="within")
        best: tuple[float, str] | None = None
        for k in np.atleast_1d(cand).tolist():
            lane = self.lanes[int(k)]
            _, lat, head = lane.project(np.array([[pose.x_m, pose.y_m]]))
            dyaw = abs(math.remainder(float(head[0]) - pose.yaw_rad, 2 * math.pi))
            if dyaw >= math.pi / 2:
                continue
            score = abs(float(lat[0])) + dyaw
            if best is None or score < best[0]:
                best = (score, lane.lane_id)
        return best[1] if best is not None else None

    # -- the world view -----------------------------------------------------------------------

    def world_view(
        self,
        ego: EgoState,
        objects: Sequence[BoxLike],
        t_s: float = 0.0,
        path_lane_ids: Sequence[str] = (),
        ego_lane_id: str | None = None,
    ) -> WorldView:
        """The frozen per-frame view (see the module docstring). ``ego_lane_id`` overrides the
        geometric choice of the ego lane (e.g. the route's current lane)."""
        pose = ego.pose
        lane_id = ego_lane_id if ego_lane_id is not None else self.ego_lane(pose)
        if lane_id is not None:
            self.lane(lane_id)  # KeyError naming an unknown lane
        located = self.locate(objects)
        ego_xy = np.array([[pose.x_m, pose.y_m]])
        near = self._line_tree.query(
            shapely.Point(pose.x_m, pose.y_m), predicate="dwithin",
            distance=self.neighbour_radius_m,
        )
        near_ids = [self.lanes[int(k)].lane_id for k in np.atleast_1d(near).tolist()]
        if lane_id is not None and lane_id not in near_ids:
            near_ids.append(lane_id)
        ref_heading = pose.yaw_rad
        explicit_opposing: set[str] = set()
        if lane_id is not None:
            ego_lane = self.lane(lane_id)
            ref_heading = float(ego_lane.project(ego_xy)[2][0])
            explicit_opposing = set(ego_lane.opposing)
        contexts: dict[str, LaneContext] = {}
        opposing: list[str] = []
        for lid in near_ids:
            lane = self.lane(lid)
            s_e, lat_e, head_e = (float(v[0]) for v in lane.project(ego_xy))
            against = abs(math.remainder(head_e - ref_heading, 2 * math.pi)) > math.pi / 2
            if lid == lane_id:
                relation = "ego"
            elif lid in explicit_opposing or against:
                relation = "opposing"
                opposing.append(lid)
            else:
                relation = "same_direction"
            contexts[lid] = self._lane_context(lane, relation, s_e, lat_e, ego, located)
        path = self._path_objects(ego, located, path_lane_ids)
        return WorldView(
            t_s=float(t_s),
            ego_lane_id=lane_id,
            lanes=MappingProxyType(contexts),
            opposing_lane_ids=tuple(opposing),
            objects=located,
            path=path,
        )

    def _lane_context(
        self,
        lane: LaneShape,
        relation: str,
        s_ego: float,
        lat_ego: float,
        ego: EgoState,
        located: tuple[ObjectOnMap, ...],
    ) -> LaneContext:
        sign = -1.0 if relation == "opposing" else 1.0  # +1: ego drives with increasing s
        front = s_ego + sign * ego.front_offset_m
        rear = s_ego - sign * ego.rear_overhang_m
        ahead: list[LaneObject] = []
        alongside: list[LaneObject] = []
        behind: list[LaneObject] = []
        for obj in located:
            p = obj.placement(lane.lane_id)
            if p is None:
                continue
            # work in the ego's driving direction: u = sign * s
            u_min = min(sign * p.s_min_m, sign * p.s_max_m)
            u_max = max(sign * p.s_min_m, sign * p.s_max_m)
            u_front, u_rear = sign * front, sign * rear
            v_obj = sign * p.speed_along_mps  # along the ego direction
            if u_min > u_front:
                gap = u_min - u_front
                closing = ego.speed_mps - v_obj
                zone = ahead
            elif u_max < u_rear:
                gap = u_rear - u_max
                closing = v_obj - ego.speed_mps
                zone = behind
            else:
                gap = 0.0
                closing = 0.0
                zone = alongside
            approaching = (
                relation == "opposing"
                and zone is ahead
                and p.speed_along_mps > self.approach_speed_mps
            )
            zone.append(
                LaneObject(
                    object_id=obj.object_id,
                    lane_id=lane.lane_id,
                    gap_m=float(gap),
                    station_m=p.station_m,
                    lateral_m=p.lateral_m,
                    speed_along_mps=p.speed_along_mps,
                    closing_speed_mps=float(closing),
                    is_moving=obj.is_moving,
                    approaching=approaching,
                )
            )
        key = _gap_key
        return LaneContext(
            lane_id=lane.lane_id,
            relation=relation,
            ego_station_m=s_ego,
            ego_lateral_m=lat_ego,
            ahead=tuple(sorted(ahead, key=key)),
            alongside=tuple(sorted(alongside, key=lambda o: abs(o.lateral_m))),
            behind=tuple(sorted(behind, key=key)),
        )

    def _path_objects(
        self, ego: EgoState, located: tuple[ObjectOnMap, ...], path_lane_ids: Sequence[str]
    ) -> tuple[PathObject, ...]:
        if not path_lane_ids:
            return ()
        lanes = [self.lane(lid) for lid in path_lane_ids]
        s0 = float(lanes[0].project(np.array([[ego.pose.x_m, ego.pose.y_m]]))[0][0])
        front0 = s0 + ego.front_offset_m
        offsets = np.concatenate(([0.0], np.cumsum([ln.length_m for ln in lanes[:-1]])))
        found: dict[int | str, PathObject] = {}
        for obj in located:
            for k, lane in enumerate(lanes):
                p = obj.placement(lane.lane_id)
                if p is None:
                    continue
                dist = float(offsets[k] + p.s_min_m - front0)
                if k == 0 and p.s_max_m < front0:
                    continue  # behind the ego front on the first lane
                dist = max(dist, 0.0)
                prev = found.get(obj.object_id)
                if prev is None or dist < prev.distance_m:
                    found[obj.object_id] = PathObject(
                        object_id=obj.object_id,
                        lane_id=lane.lane_id,
                        path_index=k,
                        distance_m=dist,
                        speed_along_mps=p.speed_along_mps,
                        is_moving=obj.is_moving,
                    )
                break
        return tuple(sorted(found.values(), key=lambda o: o.distance_m))


def _gap_key(o: LaneObject) -> float:
    return o.gap_m
