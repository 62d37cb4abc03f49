"""The drive plan: a route turned into drivable path runs (Basic Mobility's geometry).

A route (ordered graph nodes with edge kinds) becomes a sequence of :class:`DriveRun` s, each a
continuous :class:`~ssti_plan.path.ReferencePath` driven in one gear:

* along a lane: the lane's smooth centreline (a spline through its RNDF waypoints, cached per
  lane, :mod:`ssti_plan.drive_plan_map`) between the stations of consecutive route waypoints;
* through an intersection (an RNDF exit, :mod:`ssti_plan.drive_plan_turns`): a cubic Hermite
  curve from the exit waypoint, heading along its lane, to the entry waypoint, heading along
  the next lane;
* a lane change (:mod:`ssti_plan.drive_plan_changes`): a quintic-smoothstep blend of the two
  lane centrelines, its comfortable length at the speed limit (the paper: longer, smoother
  changes at speed), ending at the route's lane-change target and starting that much earlier
  where the route was already on the old lane, or ending further along the new lane where the
  route goes on along it; where that room is not there, the speed over the change is capped
  to the speed at which the available length is still a comfortable change ("slow down when
  too short");
* in a zone (:mod:`ssti_plan.drive_plan_zones`): Hermite curves between perimeter points and spot waypoints; a parking spot is
  entered forward and left in reverse (a reverse run out of the spot and a backward arc that
  turns the car toward its next target), so a spot visit adds two gear changes.

Each run carries a speed cap per path sample (MDF speed limit of the segment or zone, the
lateral-acceleration limit ``sqrt(a_lat / |kappa|)``, the vehicle's top speed) and *marks*:
checkpoints, stop signs, turns, lane changes, spot visits, with their stations. The path's yaw
is the direction of travel; in a reverse run the vehicle heading is yaw + pi.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.ndimage import gaussian_filter1d

from controllers import wrap_angle_rad
from maneuvers import LaneChangeComfort, VehicleParams
from rndf import LaneId, Mission, RoadNetwork, WaypointId
from ssti_plan.drive_plan_build import (
    DEFAULT_DRIVE_PLAN_PARAMS,
    MPH_TO_MPS,
    DrivePlanParams,
    PlanError,
    _Point,
    _RunBuilder,
)
from ssti_plan.drive_plan_changes import LaneChangeSteps
from ssti_plan.drive_plan_map import FloatArray
from ssti_plan.drive_plan_turns import TurnSteps
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath, smoothstep5
from ssti_plan.path_join import join_path
from ssti_plan.routing import EdgeKind, Route


@dataclass(frozen=True)
class Mark:
    """Something at a station of a run: kind in {checkpoint, stop_sign, turn, lane_change,
    u_turn, spot, area}; ``end_s_m`` for marks that span a stretch."""

    s_m: float
    kind: str
    label: str
    end_s_m: float | None = None
    side: str | None = None
    value: float | None = None


@dataclass(frozen=True, eq=False)
class DriveRun:
    """One continuous path in one gear."""

    path: ReferencePath
    gear: Gear
    v_cap_mps: FloatArray
    marks: tuple[Mark, ...]
    nodes: tuple[tuple[WaypointId, float], ...] = ()
    lanes: tuple[tuple[float, float, LaneId | None], ...] = ()  # (s0, s1, lane or None)
    #: road beyond the path's end [m]: the rest of the lane it ends on, unbounded where an
    #: exit leaves from there; 0 at a dead end (the finish must not put the bumper past it)
    room_after_m: float = math.inf

    def marks_of(self, kind: str) -> tuple[Mark, ...]:
        return tuple(m for m in self.marks if m.kind == kind)

    def lane_at(self, s_m: float) -> LaneId | None:
        for s0, s1, lane in self.lanes:
            if s0 - 1e-6 <= s_m <= s1 + 1e-6:
                return lane
        return None


@dataclass(frozen=True, eq=False)
class DrivePlan:
    runs: tuple[DriveRun, ...]
    route: Route

    @property
    def length_m(self) -> float:
        return sum(r.path.length_m for r in self.runs)

    def checkpoints(self) -> tuple[str, ...]:
        return tuple(m.label for r in self.runs for m in r.marks_of("checkpoint"))


def _joined(run: DriveRun, start: tuple[float, float, float]) -> DriveRun:
    """``run`` starting at the car's pose ``start`` (see :mod:`ssti_plan.path_join`): the
    caps, marks, nodes and lanes moved to the joined path's stations."""
    join = join_path(run.path, *start) if run.gear is Gear.DRIVE else None
    if join is None:
        return run

    def at(s: float) -> float:
        return float(join.new_station(s))

    v_cap = np.interp(join.old_station(join.path.s_m), run.path.s_m, run.v_cap_mps)
    marks = tuple(dataclasses.replace(m, s_m=at(m.s_m),
                                      end_s_m=None if m.end_s_m is None else at(m.end_s_m))
                  for m in run.marks)
    return dataclasses.replace(
        run, path=join.path, v_cap_mps=v_cap, marks=marks,
        nodes=tuple((w, at(s)) for w, s in run.nodes),
        lanes=tuple((at(a), at(b), lane) for a, b, lane in run.lanes))


class DrivePlanner(LaneChangeSteps, TurnSteps):
    """Builds drive plans for routes on one map (lane splines cached)."""

    def __init__(self, network: RoadNetwork, mission: Mission | None, vehicle: VehicleParams,
                 params: DrivePlanParams = DEFAULT_DRIVE_PLAN_PARAMS,
                 comfort: LaneChangeComfort | None = None,
                 default_lane_width_m: float = 3.66) -> None:
        self.net = network
        self.vehicle = vehicle
        self.params = params
        self.comfort = comfort or LaneChangeComfort()
        self.default_lane_width_m = default_lane_width_m
        self._lanes: dict[LaneId, tuple[ReferencePath, FloatArray]] = {}
        self._lane_pos: dict[LaneId, dict[WaypointId, int]] = {}
        self._segment_ids = frozenset(seg.id for seg in self.net.segments)
        self._skip: dict[LaneId, float] = {}  # lane -> station the next along step starts at
        self._end_yaw = 0.0  # the car's heading at the end of the last reverse-out
        # (lane, station): the plan's first lane change from that lane starts past it
        self._change_floor: tuple[LaneId, float] | None = None
        self._zones: dict[int, shapely.Geometry | None] = {}
        self.limits: dict[int, float] = {}
        if mission is not None:
            for sl in mission.speed_limits:
                if sl.max_mph is not None and sl.max_mph > 0:
                    self.limits[int(sl.id)] = float(sl.max_mph) * MPH_TO_MPS
        self.stops = {w for lane in network.lanes() for w in lane.stops}
        self.checkpoint_of = {}
        for lane in network.lanes():
            for c in lane.checkpoints:
                self.checkpoint_of[c.waypoint_id] = int(c.checkpoint_id)
        for spot in network.spots():
            for c in spot.checkpoints:
                self.checkpoint_of[c.waypoint_id] = int(c.checkpoint_id)

    # ---- the plan ------------------------------------------------------------------------
    def plan(self, route: Route, start_xy_yaw: tuple[float, float, float] | None = None,
             change_after_m: float = 0.0) -> DrivePlan:
        """The drive plan of ``route`` (from the car's pose ``start_xy_yaw`` when given: the
        lane from the car to the route's first waypoint leads in). ``change_after_m``: the
        route's first lane change, from the lane the car is on, starts at least this far
        ahead of the car (a plan made while the car moves: the change it would start at
        once could not be held for its gap, behaviors/route_change.py); a PlanError when the
        change has no room beyond that."""
        nodes, kinds = route.nodes, route.kinds
        if len(nodes) < 2 and not (len(nodes) == 1 and start_xy_yaw is not None
                                   and self.is_lane_waypoint(nodes[0])):
            # (from a pose, a route to the lane point just ahead is the lane up to it)
            raise PlanError("a route needs at least two nodes to drive")
        if not route.length_m <= self.params.max_route_length_m:
            raise PlanError(f"the route is {route.length_m / 1000:.1f} km long; drive plans "
                            f"are built for at most {self.params.max_route_length_m / 1000:g} "
                            "km (is a waypoint mistyped?)")
        leg_end_positions: dict[int, str] = {}
        pos = 0
        for leg in route.legs:
            pos += len(leg.nodes) - (1 if pos else 0) - (0 if pos else 1)
            if leg.checkpoint is not None:
                leg_end_positions[pos] = str(leg.checkpoint)
        self._skip.clear()
        runs: list[_RunBuilder] = [_RunBuilder(Gear.DRIVE)]
        cur = runs[-1]
        self._start_node(cur, nodes[0], start_xy_yaw)
        first = cur.pts[0]
        self._change_floor = (first.lane, first.lane_s + change_after_m) \
            if change_after_m > 0.0 and first.lane is not None and first.lane_s is not None \
            else None
        if len(nodes) == 1:  # the car stands on the lane before the route's only node
            if 0 in leg_end_positions:
                cur.marks.append((cur.last, "checkpoint", leg_end_positions[0], None, None,
                                  float(self.checkpoint_of.get(nodes[0], -1))))
                cur.at[len(cur.marks) - 1] = self.node_xy(nodes[0])
            if len(cur.pts) < 2:
                raise PlanError(f"the car stands at {nodes[0]}: the route has no length "
                                "to drive")
        heading = self._initial_heading(nodes[0], nodes[1] if len(nodes) > 1 else nodes[0],
                                        start_xy_yaw)
        for i, kind in enumerate(kinds):
            u, v = nodes[i], nodes[i + 1]
            nxt = nodes[i + 2] if i + 2 < len(nodes) else None
            if kind is not EdgeKind.ALONG:
                self._skip.pop(u.lane_id, None)  # (the car leaves that lane here)
            if kind is EdgeKind.ALONG:
                self._along(cur, u, v)
            elif kind is EdgeKind.EXIT or kind is EdgeKind.U_TURN:
                self._exit(cur, u, v, heading, "u_turn" if kind is EdgeKind.U_TURN else "turn",
                           nxt)
            elif kind is EdgeKind.LANE_CHANGE:
                turn_next = i + 1 < len(kinds) and kinds[i + 1] is EdgeKind.EXIT
                self._lane_change(cur, u, v, nxt if turn_next else None,
                                  self._room_on_b(nodes, kinds, i, leg_end_positions))
            elif kind is EdgeKind.ZONE:
                if u.b != 0 and v.b == u.b and v.c < u.c:
                    # out of a parking spot: reverse run, then forward again
                    cur = self._reverse_out(runs, u, v, nxt)
                    heading = self._end_yaw
                else:
                    self._zone_step(cur, u, v, heading, nxt)
            else:  # pragma: no cover - EdgeKind is closed
                raise PlanError(f"step {i} {u}->{v}: unknown edge kind {kind}")
            cur.node_idx.append((v, cur.last))
            if kind is EdgeKind.EXIT and u.b == 0 and self.is_lane_waypoint(v):
                self._zone_reversal(cur, nodes, i, v, leg_end_positions)
            if v in self.stops:
                cur.marks.append((cur.last, "stop_sign", str(v), None, None, None))
                cur.at[len(cur.marks) - 1] = self.node_xy(v)
            if (i + 1) in leg_end_positions:
                cur.marks.append((cur.last, "checkpoint", leg_end_positions[i + 1], None, None,
                                  float(self.checkpoint_of.get(v, -1))))
                cur.at[len(cur.marks) - 1] = self.node_xy(v)
            if len(cur.pts) >= 2 and not (kind is EdgeKind.ZONE and len(cur.pts) < 2):
                a, b = cur.pts[-2], cur.pts[-1]
                heading = math.atan2(b.y - a.y, b.x - a.x)
                if cur.gear is Gear.REVERSE:
                    heading = wrap_angle_rad(heading + math.pi)
        done = tuple(self._finish(r) for r in runs if len(r.pts) >= 2)
        if not done:
            raise PlanError("the route has no length to drive (its nodes all lie at one point)")
        if start_xy_yaw is not None:
            done = (_joined(done[0], start_xy_yaw),) + done[1:]
        room = self._room_after(nodes[-1])
        if math.isfinite(room):
            done = done[:-1] + (dataclasses.replace(done[-1], room_after_m=room),)
        return DrivePlan(done, route)

    def _room_after(self, w: WaypointId) -> float:
        """Road beyond node ``w`` at the end of a route [m]: the rest of its lane, unbounded
        where the lane goes on through an exit from its last waypoint or ``w`` is not a lane
        waypoint (a zone's perimeter or a spot has its own margins)."""
        if not self.is_lane_waypoint(w):
            return math.inf
        lane = self.net.lane(w.lane_id)
        last = lane.waypoints[-1].id
        if any(e.from_id == last for e in lane.exits):
            return math.inf
        path, s = self.waypoint_station(w)
        return max(path.length_m - s, 0.0)

    def _initial_heading(self, a: WaypointId, b: WaypointId,
                         start: tuple[float, float, float] | None) -> float:
        if start is not None:
            return start[2]
        if self.is_lane_waypoint(a):
            path, s = self.waypoint_station(a)
            return float(path.sample(s)[2])
        xa, ya = self.node_xy(a)
        xb, yb = self.node_xy(b)
        return math.atan2(yb - ya, xb - xa)

    def _start_node(self, run: _RunBuilder, w: WaypointId,
                    start: tuple[float, float, float] | None) -> None:
        x, y = self.node_xy(w)
        lane = w.lane_id if self.is_lane_waypoint(w) else None
        s = self.waypoint_station(w)[1] if lane is not None else None
        if start is not None and lane is not None and s is not None:
            self._lead_in(run, lane, s, start, self.speed_limit(w.a), w.a)
        run.add(_Point(x, y, lane, s, w.a, self.speed_limit(w.a)))
        run.node_idx.append((w, run.last))

    def _lead_in(self, run: _RunBuilder, lane: LaneId, s_w: float,
                 start: tuple[float, float, float], cap: float, area: int) -> None:
        """The lane from the car to the route's first waypoint, when the car stands on that
        lane behind it (a route from a pose starts at the next waypoint ahead): the path
        follows the lane's own curve there, not a straight line from the car."""
        path, _ = self.lane_path(lane)
        p = self.params
        proj = path.project(start[0], start[1], hint_s_m=s_w, window_m=p.lead_in_max_m)
        err = wrap_angle_rad(start[2] - proj.heading_error_rad)  # the lane's yaw at the car
        if not (p.ds_m < s_w - proj.s_m <= p.lead_in_max_m) or abs(err) > math.pi / 3 \
                or abs(proj.lateral_m) > p.lead_in_max_offset_m:
            return
        i0 = int(np.searchsorted(path.s_m, proj.s_m + 1e-6, side="right"))
        i1 = int(np.searchsorted(path.s_m, s_w - 1e-6, side="left"))
        x0, y0, _, _ = path.sample(proj.s_m)
        run.add(_Point(x0, y0, lane, proj.s_m, area, cap))
        for i in range(i0, i1):
            run.add(_Point(float(path.x_m[i]), float(path.y_m[i]), lane, float(path.s_m[i]),
                           area, cap))

    def _along(self, run: _RunBuilder, u: WaypointId, v: WaypointId) -> None:
        path, su = self.waypoint_station(u)
        _, sv = self.waypoint_station(v)
        if sv < su - 1e-9:
            raise PlanError(f"along-lane step {u}->{v} goes backwards on lane {u.lane_id}")
        cap = self.speed_limit(u.a)
        skip = self._skip.get(u.lane_id)
        if skip is not None and skip >= sv - 1e-6:
            return  # a step already driven (a turn or a lane change ended past ``v``)
        if skip is not None:
            su = max(su, self._skip.pop(u.lane_id))
        if su >= sv - 1e-6:
            return  # an empty step (a repeated waypoint)
        # the path's own samples strictly inside (su, sv), then sv itself (interpolated)
        i0 = int(np.searchsorted(path.s_m, su + 1e-6, side="right"))
        i1 = int(np.searchsorted(path.s_m, sv - 1e-6, side="left"))
        xe, ye, _, _ = path.sample(sv)
        xs = path.x_m[i0:i1].tolist() + [xe]
        ys = path.y_m[i0:i1].tolist() + [ye]
        ss = path.s_m[i0:i1].tolist() + [sv]
        lane, area, add = u.lane_id, u.a, run.add
        for x, y, st in zip(xs, ys, ss, strict=True):
            add(_Point(x, y, lane, st, area, cap))

    def _smooth_path(self, xy: FloatArray) -> tuple[ReferencePath, FloatArray]:
        """A smooth path through a dense polyline: resample uniformly, Gaussian-smooth the
        coordinates (sigma ``smooth_sigma_m``, ends pinned) so the small heading kinks where
        pieces join do not become curvature spikes, then spline. Returns the path and the
        station of every input point."""
        poly, knots = ReferencePath.through(xy, ds_m=self.params.ds_m, spline=False)
        sigma = self.params.smooth_sigma_m / self.params.ds_m
        if len(poly.s_m) < 8 or sigma <= 0:
            return ReferencePath.through(xy, ds_m=self.params.ds_m)
        x = gaussian_filter1d(poly.x_m, sigma, mode="nearest")
        y = gaussian_filter1d(poly.y_m, sigma, mode="nearest")
        # pin the ends: blend back to the exact end points over ~3 sigma
        n = len(x)
        w = np.clip(np.minimum(np.arange(n), np.arange(n)[::-1]) / (3.0 * sigma), 0.0, 1.0)
        w = smoothstep5(w)
        x = w * x + (1 - w) * poly.x_m
        y = w * y + (1 - w) * poly.y_m
        path, inner = ReferencePath.through(np.column_stack([x, y]), ds_m=self.params.ds_m)
        # map the input points' polyline stations onto the smoothed path's stations
        return path, np.interp(knots, poly.s_m, inner)

    def _finish(self, run: _RunBuilder) -> DriveRun:
        xy = np.array([(p.x, p.y) for p in run.pts])
        path, knots = self._smooth_path(xy)
        caps_pts = np.array([p.cap for p in run.pts])
        # cap per path sample: the cap of the point the sample comes from (step-wise)
        owner = np.clip(np.searchsorted(knots, path.s_m, side="right") - 1, 0, len(knots) - 1)
        cap = caps_pts[owner]
        curve = np.sqrt(self.params.lat_accel_mps2 / np.maximum(np.abs(path.kappa_1pm), 1e-9))
        v_cap = np.minimum(cap, curve)
        if run.gear is Gear.REVERSE:
            v_cap = np.minimum(v_cap, self.vehicle.max_reverse_speed_mps)
        marks = []
        for k, (i, kind, label, j, side, value) in enumerate(run.marks):
            s = float(knots[i])
            if k in run.at:
                # a stop line or checkpoint is where the path passes its waypoint (a turn that
                # starts before the waypoint must not move the stop)
                s = path.project(*run.at[k], hint_s_m=s, window_m=25.0).s_m
            marks.append(Mark(s, kind, label, None if j is None else float(knots[j]), side,
                              value))
        lanes: list[tuple[float, float, LaneId | None]] = []
        for k, p in enumerate(run.pts):
            s = float(knots[k])
            if lanes and lanes[-1][2] == p.lane:
                lanes[-1] = (lanes[-1][0], s, p.lane)
            else:
                lanes.append((s, s, p.lane))
        return DriveRun(path, run.gear, v_cap, tuple(sorted(marks, key=lambda m: m.s_m)),
                        tuple((w, float(knots[i])) for w, i in run.node_idx), tuple(lanes))
