"""The drive plan: a route turned into drivable path runs (Basic Mobility's geometry).

A route (ordered graph nodes with edge kinds) becomes a sequence of :class:`DriveRun` s, each a
continuous :class:`~ssti_plan.path.ReferencePath` driven in one gear:

* along a lane: the lane's smooth centreline (a spline through its RNDF waypoints, cached per
  lane, :mod:`ssti_plan.drive_plan_map`) between the stations of consecutive route waypoints;
* through an intersection (an RNDF exit): a cubic Hermite curve from the exit waypoint, heading
  along its lane, to the entry waypoint, heading along the next lane;
* a lane change (:mod:`ssti_plan.drive_plan_changes`): a quintic-smoothstep blend of the two
  lane centrelines, its comfortable length at the speed limit (the paper: longer, smoother
  changes at speed), ending at the route's lane-change target and starting that much earlier
  where the route was already on the old lane, or ending further along the new lane where the
  route goes on along it; where that room is not there, the speed over the change is capped
  to the speed at which the available length is still a comfortable change ("slow down when
  too short");
* in a zone: Hermite curves between perimeter points and spot waypoints; a parking spot is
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
from ssti_plan.dubins import DubinsPath, dubins_path, dubins_paths
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath, fillet, hermite_turn, max_curvature, smoothstep5
from ssti_plan.path_join import join_path
from ssti_plan.routing import EdgeKind, Route

LOOP_SLACK_RAD = math.pi / 3
#: a zone exit's or entry's path may leave the zone's polygon and the lanes by this much
#: [m2] (the footprint's corner over the perimeter line where the car crosses it)
LINK_TOLERANCE_M2 = 0.5
#: a zone link that the zone radius can only make as a loop may use this x R_min
LINK_TIGHT_FACTOR = 1.02
#: points this close along about the same heading are joined straight [m], [rad]
SHORT_HOP_M = 2.0
SHORT_HOP_RAD = math.radians(15.0)
#: a turn back through a zone with a mission checkpoint on the exit's lane before where a
#: turnaround on the road would land, plus this [m], is driven through the zone
ZONE_CHECKPOINT_SLACK_M = 5.0
"""A Dubins turn path may turn by at most this much more than the exit's heading change
(more is a loop around, off the intersection) [rad]."""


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


def _short_hop(p0: tuple[float, float], h0: float, p1: tuple[float, float], h1: float
               ) -> bool:
    """Two points closer than ``SHORT_HOP_M`` along about the same heading (both headings
    and the chord within ``SHORT_HOP_RAD``): joined by the straight line. A Dubins word at
    the zone radius cannot turn the few degrees in a metre and loops round instead (UCFE
    61.0.3 -> 35.1.1, 1.1 m apart: a 50 m loop over the kerb)."""
    chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    if chord >= SHORT_HOP_M:
        return False
    if chord < 1e-6:
        return abs(wrap_angle_rad(h1 - h0)) < SHORT_HOP_RAD
    c = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
    return all(abs(wrap_angle_rad(h - c)) < SHORT_HOP_RAD for h in (h0, h1))


class DrivePlanner(LaneChangeSteps):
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

    def _exit(self, run: _RunBuilder, u: WaypointId, v: WaypointId, heading: float,
              kind: str, nxt: WaypointId | None = None) -> None:
        h0 = self.node_heading_rad(u)
        h0 = heading if h0 is None else h0
        p0 = (run.pts[-1].x, run.pts[-1].y)
        p1 = self.node_xy(v)
        h1 = self.node_heading_rad(v)
        if h1 is None:
            h1 = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        if math.hypot(p1[0] - p0[0], p1[1] - p0[1]) < 1e-6:
            return
        cap = min(self.speed_limit(u.a), self.speed_limit(v.a), self.params.turn_speed_mps)
        dh = wrap_angle_rad(h1 - h0)
        r_turn = self.vehicle.min_turn_radius_m * self.params.turn_radius_factor
        f = fillet(p0, h0, p1, h1, r_turn) if kind == "turn" else None
        use_dubins: DubinsPath | None = None
        if f is not None and (f[0] > 0 or f[1] > 0):
            retract, extend, _ = f
            retract = min(retract, self._room_behind(run, u))
            # the turn may end past v only along v's lane (a perimeter point or a spot has none)
            extend = min(extend, self._room_ahead(v, nxt)) if self.is_lane_waypoint(v) else 0.0
            if retract > 0 and run.pts[-1].lane is not None:
                self._retract_to(run, run.pts[-1].lane, (run.pts[-1].lane_s or 0.0) - retract)
                p0 = (run.pts[-1].x, run.pts[-1].y)
                h0 = self.node_heading_rad(u) if run.pts[-1].lane_s is None else float(
                    self.lane_path(run.pts[-1].lane)[0].sample(run.pts[-1].lane_s)[2])
            if extend > 0:
                pb, sv = self.waypoint_station(v)
                s_end = min(sv + extend, pb.length_m)
                x1, y1, h1, _ = pb.sample(s_end)
                p1 = (x1, y1)
                self._skip[v.lane_id] = s_end
            # with the room there is: the largest radius that now needs no more cutting
            f = fillet(p0, h0, p1, h1, r_turn)
            if f is not None and (f[0] > 1e-6 or f[1] > 1e-6):
                # not enough room for the fillet: a Dubins path at the turn radius respects
                # the car's curvature limit whenever it does not loop around
                dub = dubins_path(p0[0], p0[1], h0, p1[0], p1[1], h1, r_turn)
                chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
                # (not one that loops around outside the intersection: a turn by much more
                # than the heading change, as a 100 deg left turn made as a 270 deg loop)
                if dub.length_m < 1.5 * chord + r_turn and \
                        dub.turning_rad <= abs(dh) + LOOP_SLACK_RAD:
                    use_dubins = dub
                else:
                    natural = fillet(p0, h0, p1, h1, 1e-3)
                    f = natural if natural is not None and natural[2] > 1.0 else None
        i0 = run.last
        if v.b == 0 and nxt is not None and nxt.a == v.a:
            # into a zone: enter heading as far toward the next zone target as a short,
            # curvature-feasible connection allows (else straight on); the zone step turns
            # the rest inside the zone
            tx, ty = self.node_xy(nxt)
            want = math.atan2(ty - p1[1], tx - p1[0])
            r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
            chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
            pts = None
            for frac in (1.0, 0.75, 0.5, 0.25):
                h_in = h0 + frac * wrap_angle_rad(want - h0)
                cand = dubins_path(p0[0], p0[1], h0, p1[0], p1[1], h_in, r)
                if cand.length_m <= 1.5 * chord + 2.0:
                    pts = cand.sample(self.params.ds_m)[:, :2]
                    break
            if pts is None:
                pts = self._dubins(p0, h0, p1, h0)
        elif use_dubins is not None and u.b != 0 and v.b != 0:
            pts = use_dubins.sample(self.params.ds_m)[:, :2]  # the path that was checked
        elif u.b == 0 or v.b == 0:
            pts = self._zone_link(p0, h0, p1, h1, u if u.b == 0 else v, v if u.b == 0 else u)
        else:
            pts = self._turn_points(p0, h0, p1, h1, f)
        for x, y in pts[1:]:
            run.add(_Point(float(x), float(y), None, None, v.a, cap))
        side = "straight" if abs(dh) < math.radians(30) else ("left" if dh > 0 else "right")
        run.marks.append((i0, kind, f"{u}->{v}", run.last, side, dh))
        if self.is_lane_waypoint(v):
            pb, sv = self.waypoint_station(v)
            run.pts[-1].lane = v.lane_id
            run.pts[-1].lane_s = max(sv, self._skip.get(v.lane_id, sv))

    def _dubins(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                h1: float, zone: int | None = None) -> FloatArray:
        """The shortest Dubins path at the zone turn radius; inside a zone, the shortest word
        whose swept width (the car's half width) stays inside the zone's perimeter."""
        r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if _short_hop(p0, h0, p1, h1):
            return np.array([p0, p1])
        region = self._zone_region(zone) if zone is not None else None
        cands = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1, r)
        if cands[0].length_m > 1.5 * chord + 2.0 and abs(wrap_angle_rad(h1 - h0)) < math.pi / 3:
            # a short hop with a small heading change: the Dubins answer is a loop around;
            # a gentle Hermite curve is the sensible path when its curvature is small enough
            pts = hermite_turn(p0, h0, p1, h1, n=max(int(chord / self.params.ds_m), 6))
            if max_curvature(pts) * self.vehicle.min_turn_radius_m <= 0.9:
                return pts
        if region is None:
            return cands[0].sample(self.params.ds_m)[:, :2]
        for cand in cands:
            pts = cand.sample(self.params.ds_m)
            if region.contains(self._swept(pts[:, 0], pts[:, 1], pts[:, 2])):
                return pts[:, :2]
        return cands[0].sample(self.params.ds_m)[:, :2]

    def _zone_reversal(self, run: _RunBuilder, nodes: tuple[WaypointId, ...], i: int,
                       v: WaypointId, leg_ends: dict[int, str] | None = None) -> None:
        """Mark a turn back through a zone (``zone_u_turn``, value: the swept area off the
        ground [m2]): the route left lane L for the zone and comes out of it at ``v`` on
        another lane of L's segment, heading the other way, with no checkpoint in the zone,
        and the path through the zone leaves the ground (the zone's polygon and the two
        lanes' strips) by more than 0.01 m2. The Navigator makes such a reversal a
        turnaround on the road (behaviors/route_turn.py): UT Austin's zone 7 is entered and
        left by the same perimeter point, too cramped for any one-move turn."""
        k = i
        while k >= 0 and not self.is_lane_waypoint(nodes[k]):
            k -= 1
        if k < 0:
            return
        w = nodes[k]
        if w.lane_id.segment != v.lane_id.segment or w.lane_id == v.lane_id \
                or any(nodes[j] in self.checkpoint_of for j in range(k + 1, i + 1)):
            return
        # a mission checkpoint on the exit's lane before where a turnaround on the road would
        # land (abreast the car, which stops before w) stays a drive through the zone: the
        # turnaround would pass it by (UT Austin 1.1.14 -> 7.0.7 -> 1.2.2, checkpoint 16:
        # the car turned and turned again between the two zone reversals for ever)
        if leg_ends:
            pw0, sw0 = self.waypoint_station(w)
            front = self.vehicle.length_m - self.vehicle.rear_overhang_m
            xl, yl, _, _ = pw0.sample(sw0 - front)
            pv0, _ = self.waypoint_station(v)
            s_land = pv0.project(xl, yl).s_m
            for j in range(i + 1, len(nodes)):
                if not self.is_lane_waypoint(nodes[j]) or nodes[j].lane_id != v.lane_id:
                    break
                if j in leg_ends and self.waypoint_station(nodes[j])[1] \
                        < s_land + ZONE_CHECKPOINT_SLACK_M:
                    return
        idx = next((q for n, q in reversed(run.node_idx) if n == w), None)
        if idx is None or run.last - idx < 2:
            return
        pw, sw = self.waypoint_station(w)
        pv, sv = self.waypoint_station(v)
        if abs(wrap_angle_rad(pv.sample(sv)[2] - pw.sample(sw)[2])) < 2.0 * math.pi / 3.0:
            return
        xy = np.array([(p.x, p.y) for p in run.pts[idx:]])
        d = np.diff(xy, axis=0)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        yaw = np.r_[yaw, yaw[-1]]
        ground = []
        try:
            zpts = [(q.x_m, q.y_m) for q in self.net.zone(nodes[i].a).perimeter.points]
            if len(zpts) >= 3:
                ground.append(shapely.make_valid(shapely.Polygon(zpts)))
        except KeyError:
            pass
        for lid in (w.lane_id, v.lane_id):
            width = self.net.lane(lid).width_m or self.default_lane_width_m
            ground.append(shapely.LineString(self.lane_path(lid)[0].xy)
                          .buffer(0.5 * width, cap_style="flat"))
        out = float(shapely.area(shapely.difference(
            self._swept(xy[:, 0], xy[:, 1], yaw), shapely.union_all(ground))))
        if out > 0.01:
            run.marks.append((idx, "zone_u_turn", f"{w}->{v}", run.last, "left", out))

    def _zone_link(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                   h1: float, perimeter: WaypointId, other: WaypointId) -> FloatArray:
        """The path of an exit between a zone's perimeter point and a lane (or a spot): of
        the Dubins words at the zone turn radius, the shortest whose swept footprint stays on
        the ground there (the zone's polygon, the lane's strip, the strip between the two
        points); when none does (a turn back out of the zone by the point it entered at),
        the same through a point deep inside the zone (its pole of inaccessibility, where
        the room to turn is), at any heading there; else the word leaving the ground least.
        The shortest word alone looped outside both: UT Austin 7.0.2 -> 1.2.4, in and out of
        zone 7 by its entry, was a 270 degree loop over the kerb, the car off the road 7 s."""
        r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if _short_hop(p0, h0, p1, h1):
            return np.array([p0, p1])
        cands = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1, r)
        if cands[0].length_m > 1.5 * chord + 2.0 and abs(wrap_angle_rad(h1 - h0)) < math.pi / 3:
            pts = hermite_turn(p0, h0, p1, h1, n=max(int(chord / self.params.ds_m), 6))
            if max_curvature(pts) * self.vehicle.min_turn_radius_m <= 0.9:
                return pts
            # a sideways step too sharp for the zone radius: the words at (about) the car's
            # own radius too, which have an S where the zone radius only has loops (UCFE
            # 61.0.3 -> 35.1.1: a 50 m loop over the kerb for a 3 m step)
            tight = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1,
                                 self.vehicle.min_turn_radius_m * LINK_TIGHT_FACTOR)
            cands = sorted(cands + tight, key=lambda c: c.length_m)
        ground = [shapely.LineString([p0, p1]).buffer(0.5 * self.default_lane_width_m)]
        zone_poly = None
        try:
            z = self.net.zone(perimeter.a)
            zpts = [(w.x_m, w.y_m) for w in z.perimeter.points]
            if len(zpts) >= 3:
                zone_poly = shapely.make_valid(shapely.Polygon(zpts))
                ground.append(zone_poly)
        except KeyError:
            pass
        if self.is_lane_waypoint(other):
            lane = self.net.lane(other.lane_id)
            width = lane.width_m or self.default_lane_width_m
            ground.append(shapely.LineString(self.lane_path(other.lane_id)[0].xy)
                          .buffer(0.5 * width, cap_style="flat"))
        region = shapely.union_all(ground)
        shapely.prepare(region)

        def outside(pts: FloatArray) -> float:
            return float(shapely.area(shapely.difference(
                self._swept(pts[:, 0], pts[:, 1], pts[:, 2]), region)))

        def best_of(words: list[DubinsPath]) -> tuple[FloatArray, float]:
            """The shortest word leaving the ground by at most LINK_TOLERANCE_M2 (a corner
            of the footprint over the perimeter line where the car leaves the zone), else
            the one leaving it least."""
            out: tuple[FloatArray, float] | None = None
            for w in words:
                pts = w.sample(self.params.ds_m)
                o = outside(pts)
                if o <= LINK_TOLERANCE_M2:
                    return pts, o
                if out is None or o < out[1]:
                    out = (pts, o)
            assert out is not None
            return out

        direct, miss = best_of(cands)
        if miss <= LINK_TOLERANCE_M2 or zone_poly is None or zone_poly.is_empty:
            return direct[:, :2]
        from shapely.ops import polylabel

        c = polylabel(zone_poly if zone_poly.geom_type == "Polygon"
                      else max(zone_poly.geoms, key=lambda g: g.area), tolerance=0.5)
        best: tuple[FloatArray, float, float] | None = None
        for hc in np.linspace(-math.pi, math.pi, 12, endpoint=False):
            a, oa = best_of(dubins_paths(p0[0], p0[1], h0, c.x, c.y, float(hc), r))
            b, ob = best_of(dubins_paths(c.x, c.y, float(hc), p1[0], p1[1], h1, r))
            both = np.vstack([a, b[1:]])
            key = (oa + ob, len(both))
            if best is None or key < (best[1], best[2]):
                best = (both, key[0], key[1])
        assert best is not None
        return (best[0] if best[1] < 0.5 * miss else direct)[:, :2]

    def _swept(self, x: FloatArray, y: FloatArray, yaw: FloatArray,
               reverse: bool = False) -> shapely.Geometry:
        """The area the car's footprint sweeps along rear-axle poses (heading = direction of
        travel, flipped in reverse); every 4th footprint, which at 0.5 m spacing leaves no
        gap wider than a few centimetres for a 4.8 m car."""
        v = self.vehicle
        h = yaw + (math.pi if reverse else 0.0)
        front, rear, half = v.length_m - v.rear_overhang_m, v.rear_overhang_m, 0.5 * v.width_m
        corners = np.array([[front, half], [-rear, half], [-rear, -half], [front, -half]])
        idx = np.unique(np.r_[np.arange(0, len(x), 4), len(x) - 1])
        c, s = np.cos(h[idx]), np.sin(h[idx])
        px = x[idx, None] + c[:, None] * corners[:, 0] - s[:, None] * corners[:, 1]
        py = y[idx, None] + s[:, None] * corners[:, 0] + c[:, None] * corners[:, 1]
        polys = shapely.polygons(np.stack([px, py], axis=-1))
        return shapely.union_all(polys)

    def _zone_region(self, zone: int) -> shapely.Geometry | None:
        if zone not in self._zones:
            try:
                z = self.net.zone(zone)
            except KeyError:
                self._zones[zone] = None
                return None
            pts = [(w.x_m, w.y_m) for w in z.perimeter.points]
            # the footprint may reach this far past the perimeter line (the simulator's
            # drivable region allows more: see drivable_region)
            poly = shapely.Polygon(pts).buffer(self.params.zone_edge_margin_m) \
                if len(pts) >= 3 else None
            if poly is not None:
                shapely.prepare(poly)
            self._zones[zone] = poly
        return self._zones[zone]

    def _turn_points(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                     h1: float, f: tuple[float, float, float] | None) -> FloatArray:
        """Points from p0 to p1: a straight-arc-straight fillet when there is a corner, else a
        Hermite curve."""
        ds = self.params.ds_m
        if f is None:
            chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
            return hermite_turn(p0, h0, p1, h1, n=max(int(chord / ds), 6))
        _, _, radius = f
        dh = wrap_angle_rad(h1 - h0)
        d0 = np.array([math.cos(h0), math.sin(h0)])
        d1 = np.array([math.cos(h1), math.sin(h1)])
        t, u = np.linalg.solve(np.column_stack([d0, -d1]), np.array(p1) - np.array(p0))
        tangent = radius * math.tan(abs(dh) / 2.0)
        a = np.array(p0) + max(t - tangent, 0.0) * d0
        b = np.array(p1) + min(u + tangent, 0.0) * d1
        sgn = 1.0 if dh > 0 else -1.0
        centre = a + radius * np.array([-d0[1], d0[0]]) * sgn
        a0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
        n_arc = max(int(abs(dh) * radius / ds), 4)
        ang = a0 + sgn * np.linspace(0.0, abs(dh), n_arc + 1)
        arc = centre + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        parts = [np.array([p0])]
        la = float(np.linalg.norm(a - np.array(p0)))
        if la > ds:
            parts.append(np.linspace(p0, a, max(int(la / ds), 2))[1:])
        parts.append(arc)
        lb = float(np.linalg.norm(np.array(p1) - b))
        if lb > ds:
            parts.append(np.linspace(b, p1, max(int(lb / ds), 2))[1:])
        elif lb > 1e-6:
            parts.append(np.array([p1]))
        return np.vstack(parts)

    def _room_behind(self, run: _RunBuilder, u: WaypointId) -> float:
        """How far back along its current lane the run may be cut (to where it joined the
        lane, and never into a previous turn or lane change)."""
        if not run.pts or run.pts[-1].lane is None or run.pts[-1].lane_s is None:
            return 0.0
        lane = run.pts[-1].lane
        floor_idx = max([m[3] if m[3] is not None else m[0] for m in run.marks
                         if m[1] in ("turn", "lane_change", "u_turn")] + [0])
        k = run.last
        while k > floor_idx and run.pts[k - 1].lane == lane and run.pts[k - 1].lane_s is not None:
            k -= 1
        return max(0.0, (run.pts[-1].lane_s or 0.0) - (run.pts[k].lane_s or 0.0) - 0.5)

    def _room_ahead(self, v: WaypointId, nxt: WaypointId | None) -> float:
        pb, sv = self.waypoint_station(v)
        end = pb.length_m
        if nxt is not None and self.is_lane_waypoint(nxt) and nxt.lane_id == v.lane_id:
            end = self.waypoint_station(nxt)[1]
        return max(0.0, end - sv - 1.0)

    def _retract_to(self, run: _RunBuilder, lane: LaneId, s_keep: float) -> None:
        """Drop the points of ``lane`` past station ``s_keep`` and end the run exactly there."""
        while len(run.pts) > 1 and run.pts[-1].lane == lane and \
                (run.pts[-1].lane_s or 0.0) > s_keep + 1e-6:
            run.pts.pop()
        path, _ = self.lane_path(lane)
        x, y, _, _ = path.sample(s_keep)
        if run.pts[-1].lane == lane and (run.pts[-1].lane_s or 0.0) < s_keep - 1e-6:
            run.add(_Point(x, y, lane, s_keep, run.pts[-1].area, run.pts[-1].cap))
        run.node_idx = [(w, min(i, run.last)) for w, i in run.node_idx]
        run.marks = [(min(m[0], run.last),) + m[1:] for m in run.marks]

    def _zone_step(self, run: _RunBuilder, u: WaypointId, v: WaypointId, heading: float,
                   nxt: WaypointId | None) -> None:
        p0, p1 = (run.pts[-1].x, run.pts[-1].y), self.node_xy(v)
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if chord < 1e-6:
            return
        if v.b != 0:
            # into a spot: arrive heading along the spot (toward its second waypoint)
            spot = self.net.spot(f"{v.a}.{v.b}")
            w1, w2 = spot.waypoints[0], spot.waypoints[-1]
            h1 = math.atan2(w2.y_m - w1.y_m, w2.x_m - w1.x_m)
            cap = self.params.spot_speed_mps
        elif nxt is not None and self.is_lane_waypoint(nxt):
            # leaving the zone: arrive at the perimeter exit already heading along the lane
            h1 = float(self.node_heading_rad(nxt) or 0.0)
            cap = min(self.params.zone_speed_mps, self.speed_limit(u.a))
        else:
            target = self.node_xy(nxt) if nxt is not None else p1
            h1 = math.atan2(target[1] - p1[1], target[0] - p1[0]) if nxt is not None else \
                math.atan2(p1[1] - p0[1], p1[0] - p0[0])
            cap = min(self.params.zone_speed_mps, self.speed_limit(u.a))
        if u.b == 0 or v.b == 0:
            pts = self._dubins(p0, heading, p1, h1, zone=u.a if u.a == v.a else None)
        else:
            pts = np.linspace(p0, p1, max(int(chord / self.params.ds_m), 6))
        for x, y in pts[1:]:
            run.add(_Point(float(x), float(y), None, None, u.a, cap))
        if v.b != 0 and v.c > 1:
            run.marks.append((run.last, "spot", f"{v.a}.{v.b}", None, None, None))

    def _reverse_out(self, runs: list[_RunBuilder], u: WaypointId, v: WaypointId,
                     nxt: WaypointId | None) -> _RunBuilder:
        """Leave a spot: reverse straight to its entry waypoint, then along a backward arc
        that turns the car toward the next target; a new forward run starts there."""
        rev = _RunBuilder(Gear.REVERSE)
        runs.append(rev)
        p0, p1 = self.node_xy(u), self.node_xy(v)
        cap = self.params.spot_speed_mps
        rev.add(_Point(p0[0], p0[1], None, None, u.a, cap))
        rev.node_idx.append((u, 0))
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        for x, y in np.linspace(p0, p1, max(int(chord / self.params.ds_m), 4))[1:]:
            rev.add(_Point(float(x), float(y), None, None, u.a, cap))
        car_yaw = math.atan2(p0[1] - p1[1], p0[0] - p1[0])  # the car faces into the spot
        if nxt is not None:
            tx, ty = self.node_xy(nxt)
            want = math.atan2(ty - p1[1], tx - p1[0])
            turn = wrap_angle_rad(want - car_yaw)
            ang = max(-self.params.max_reverse_arc_rad, min(self.params.max_reverse_arc_rad, turn))
            r = self.vehicle.min_turn_radius_m * self.params.reverse_arc_radius_factor
            region = self._zone_region(u.a)
            chosen: FloatArray | None = None
            # the arc that turns the car furthest toward its target and stays in the zone
            for a in (ang, 0.66 * ang, 0.33 * ang):
                if abs(a) <= math.radians(5):
                    break
                pts = self._reverse_arc(p1, car_yaw, a, r)
                d = np.diff(np.vstack([[p1], pts]), axis=0)
                yaw_path = np.arctan2(d[:, 1], d[:, 0])
                if region is None or region.contains(
                        self._swept(pts[:, 0], pts[:, 1], yaw_path, reverse=True)):
                    chosen, car_yaw = pts, wrap_angle_rad(car_yaw + a)
                    break
            if chosen is not None:
                for x, y in chosen:
                    rev.add(_Point(float(x), float(y), None, None, u.a, cap))
        self._end_yaw = car_yaw
        fwd = _RunBuilder(Gear.DRIVE)
        runs.append(fwd)
        last = rev.pts[-1]
        fwd.add(_Point(last.x, last.y, None, None, u.a, self.params.zone_speed_mps))
        fwd.node_idx.append((v, 0))
        return fwd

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

    def _reverse_arc(self, p1: tuple[float, float], car_yaw: float, ang: float, r: float
                     ) -> FloatArray:
        """Points of a backward arc of radius r from p1 that changes the car's heading by
        ``ang``. Reversing with the wheels steered right (centre on the right) turns the
        heading left (yaw rate = v tan(steer) / L with v < 0), so for +ang the centre lies on
        the -sign(ang) side of the car."""
        sgn = 1.0 if ang > 0 else -1.0
        cx = p1[0] + r * math.cos(car_yaw - sgn * math.pi / 2)
        cy = p1[1] + r * math.sin(car_yaw - sgn * math.pi / 2)
        a0 = math.atan2(p1[1] - cy, p1[0] - cx)
        steps = max(int(abs(ang) * r / self.params.ds_m), 6)
        a = a0 + sgn * abs(ang) * np.arange(1, steps + 1) / steps
        return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])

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
