"""The rest of the mission planned anew by the Navigator (a part of
:class:`~ssti_plan.behaviors.navigator.Navigator`): a reroute's route adopted, the check
before a turnaround whether the way on leaves before the blockage or the reroute after it
would find a route, the poses a reroute starts from, the plan from the car's pose (a replan,
or a resume after standing at the end of a plan that was not final), and the end of a
mission no route reaches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ssti_plan.behaviors.navigator_types import (
    NavigatorParts,
    NavOutput,
    Unreachable,
    _Active,
    _boxes,
)
from ssti_plan.behaviors.reroute import reroute
from ssti_plan.cim import CimEgo, CimState, Decision, reroute_request
from ssti_plan.collision import VehicleDims
from ssti_plan.drive_plan import DrivePlan, PlanError
from ssti_plan.messages import EgoState, Event
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import NoRoute, Pose
from ssti_plan.routing.locate import LocateError

#: a route on from where the car stands is preferred to turning around when it is at most
#: this much longer than the route after the turnaround (the turn costs time and room) [m]
TURNAROUND_PENALTY_M = 100.0

#: standing this long at the end of a non-final plan with nothing to do ends in a new plan of
#: the rest of the mission from the car's pose [s]
RESUME_AFTER_S = 3.0
#: after a turnaround, the car counts as turned into the opposing lane when its heading is
#: within this of that lane's (after a K-turn's last move it can be 80 deg off) [rad]
TURNED_MAX_RAD = math.radians(120.0)


class Replans(NavigatorParts):
    """The Navigator's new plans of the rest of the mission (its state: the reroutes that
    failed, the stalled lead's group, standing at a plan's end since)."""

    group: int
    reroute_failures: int
    unreachable: Unreachable | None
    _checker: Any
    _held_since: float | None
    _stall_since: float | None
    _stall_group: int | None

    def _adopt(self, out: Any, ego: EgoState, events: list[Event], where: str,
               message: str) -> NavOutput:
        """Drive the new route of a successful reroute (its MLR and plan; the CIM afresh)."""
        self.reroute_failures = 0
        self._stall_group = None
        self._stall_since = None
        self._turn_lane = None
        self._turn_runs = ()
        self._hold_run = None
        self._turn_failure = None
        self.exclusion = out.exclusion
        self.mlr = out.mlr
        self.plan = out.plan
        self.group = 0
        self.state = CimState(since_s=ego.t_s)
        self.active = _Active(key=("rerouted",), runs=len(out.plan.runs), final=True)
        events.append(Event(ego.t_s, "reroute", where, message))
        return NavOutput(plan=out.plan, final=True)

    def _blockage_shape(self, st: CimState, tracks: Sequence[Any], radius_m: float = 25.0
                        ) -> Any:
        """The footprints of the stationary objects within ``radius_m`` of the blocked point
        (shapely, map frame; None without one): what a new route must not drive through."""
        import shapely

        if st.blocked_lane is None or st.blocked_s_m is None \
                or not 0 <= st.blocked_lane < len(self.mlr):
            return None
        bx, by = self.mlr[st.blocked_lane].polyline.point_at(st.blocked_s_m)
        polys = []
        for tr in tracks:
            if math.hypot(tr.x_m - bx, tr.y_m - by) > radius_m \
                    or math.hypot(tr.vx_mps, tr.vy_mps) >= self.params.static_speed_mps:
                continue
            c, s = math.cos(tr.yaw_rad), math.sin(tr.yaw_rad)
            hl, hw = 0.5 * tr.length_m, 0.5 * tr.width_m
            polys.append(shapely.Polygon([(tr.x_m + c * a - s * b, tr.y_m + s * a + c * b)
                                          for a, b in ((hl, hw), (-hl, hw), (-hl, -hw),
                                                       (hl, -hw))]))
        return shapely.union_all(polys) if polys else None

    def _path_clear(self, plan: DrivePlan, tracks: Sequence[Any], ego: EgoState,
                    check_m: float = 60.0, margin_m: float = 0.3) -> bool:
        """Whether the first ``check_m`` of a new plan's first run keeps ``margin_m`` from
        every static object near the car (python-fcl on the footprints along the path; a
        turn out of the intersection in front of a closure can sweep across it)."""
        from ssti_plan.collision import CollisionChecker, Trajectory

        statics = [b for b in _boxes(tracks, ego, check_m + 20.0)
                   if b.speed_mps < self.params.static_speed_mps]
        if not statics or not plan.runs:
            return True
        path = plan.runs[0].path
        s = np.asarray(path.s_m)
        k = max(int(np.searchsorted(s, min(check_m, float(s[-1])))), 1) + 1
        if self._checker is None:
            v = self.vehicle
            self._checker = CollisionChecker(VehicleDims(v.length_m, v.width_m,
                                                         v.rear_overhang_m), margin_m)
        t = s[:k] - s[0] + np.arange(k) * 1e-6  # poses in order; the time is only an index
        self._checker.set_obstacles(statics)
        res = self._checker.check(Trajectory(t, np.asarray(path.x_m)[:k],
                                             np.asarray(path.y_m)[:k],
                                             np.asarray(path.yaw_rad)[:k]))
        return not res.collides

    def _precheck(self, d: Decision, ego: EgoState, done_cps: int, events: list[Event],
                  where: str, tracks: Sequence[Any] = ()) -> NavOutput | None:
        """Before turning around: would the reroute after it find a route? From the car's
        position placed on the lane it would turn into (that lane's heading), with the
        blocked points excluded; the mission ends as unreachable now instead of after the
        turnaround when it would not. And is there a way on without turning (an exit between
        the car and the blockage, such as the intersection it stopped at)? When that route is
        no longer than the one after the turnaround plus ``TURNAROUND_PENALTY_M``, it is
        taken instead. None: turn around."""
        assert d.turnaround is not None
        lane = d.turnaround.opposing_lane
        first = min(done_cps, len(self.checkpoints) - 1)
        request = reroute_request(self.mlr, d.state)
        shape = self._blockage_shape(d.state, tracks)
        out = reroute(self.routes, self.paths, self.checkpoints, first,
                      self._on_lane(ego, lane), request, self.exclusion, blockage=shape)
        here = reroute(self.routes, self.paths, self.checkpoints, first,
                       Pose(ego.x_m, ego.y_m, ego.yaw_rad), request, self.exclusion,
                       blockage=shape)
        if here.success and here.plan is not None and here.mlr is not None and (
                not out.success or out.plan is None
                or here.plan.length_m <= out.plan.length_m + TURNAROUND_PENALTY_M) \
                and self._path_clear(here.plan, tracks, ego):
            events[:] = [e for e in events if e.kind not in ("u_turn", "k_turn")]
            return self._adopt(here, ego, events, where,
                               f"{here.message} (no turnaround needed: the way on leaves "
                               "before the blockage)")
        if out.unreachable:
            events[:] = [e for e in events if e.kind not in ("u_turn", "k_turn")]
            return self._unreachable(ego, out, first, events, where)
        return None

    def _on_lane(self, ego: EgoState, lane: int) -> Pose:
        """The car's position projected on MLR lane ``lane``, with that lane's heading."""
        poly = self.mlr[lane].polyline
        s = poly.project(ego.x_m, ego.y_m).s_m
        s0, s1 = (s, s + 1.0) if s + 1.0 <= poly.length_m else (s - 1.0, s)
        (x0, y0), (x1, y1) = poly.point_at(s0), poly.point_at(s1)
        x, y = poly.point_at(s)
        return Pose(float(x), float(y), math.atan2(y1 - y0, x1 - x0))

    def _reroute_poses(self, ego: EgoState, cim_ego: CimEgo) -> list[Pose]:
        """Where the reroute starts. After a turnaround: the car's position placed on the lane
        it turned into, with that lane's heading (the heading after the last move of a K-turn
        is not the lane's: the locator would place the raw pose on another lane, or
        nowhere), then the raw pose. Otherwise the raw pose, then the position placed on the
        CIM's lane."""
        raw = Pose(ego.x_m, ego.y_m, ego.yaw_rad)
        if self._turn_lane is not None and 0 <= self._turn_lane < len(self.mlr):
            turned = self._on_lane(ego, self._turn_lane)
            # a turnaround that timed out before the car turned: it still faces the way it
            # came, so the lane it would have turned into is not where it goes on from
            if abs(math.remainder(turned.yaw_rad - ego.yaw_rad, 2 * math.pi)) \
                    < TURNED_MAX_RAD:
                return [turned, raw]
        return [raw, self._on_lane(ego, cim_ego.lane)]

    def _unreachable(self, ego: EgoState, out: Any, first: int, events: list[Event],
                     where: str) -> NavOutput:
        """No route to the rest of the mission around the blocked points: the mission ends."""
        nr = out.no_route
        leg = nr.leg if nr is not None else 0
        cp_index = first + leg
        cp = self.checkpoints[cp_index] if cp_index < len(self.checkpoints) else None
        excluded = tuple(str(w) for w in sorted(out.exclusion.node_ids()))
        reason = nr.reason if nr is not None else out.message
        if self._turn_failure:
            reason += f" (no turnaround: {self._turn_failure.removeprefix('turnaround: ')})"
        self.unreachable = Unreachable(
            leg=cp_index, from_id=None if nr is None or nr.from_id is None else str(nr.from_id),
            to_id=None if nr is None or nr.to_id is None else str(nr.to_id), checkpoint=cp,
            excluded=excluded, reason=reason, t_s=ego.t_s)
        events.append(Event(ego.t_s, "unreachable", where, self.unreachable.sentence()))
        return NavOutput(stop_ahead_m=0.0, unreachable=self.unreachable)

    def _replan_from_pose(self, ego: EgoState, done_cps: int, events: list[Event],
                          where: str, why: str, poses: Sequence[Pose] = (),
                          change_after_m: float = 0.0) -> NavOutput | None:
        """The rest of the mission from the car's pose (or the first of ``poses`` that has a
        route), with a new MLR; the CIM starts afresh (None: no plan from here).
        ``change_after_m``: its first lane change starts at least this far ahead."""
        fwd = None
        start = Pose(ego.x_m, ego.y_m, ego.yaw_rad)
        for pose in poses or (start,):
            fwd = self._route_from((pose.x_m, pose.y_m, pose.yaw_rad), done_cps,
                                   change_after_m)
            if fwd is not None and fwd.route is not None:
                start = pose
                break
        if fwd is None or fwd.route is None:
            return None
        self.mlr = MultiLaneRoute.build(self.routes.graph, fwd.route,
                                        start_xy=(start.x_m, start.y_m))
        self.plan = fwd
        self.group = 0
        self.state = CimState(since_s=ego.t_s)
        self.lane_change_failures = 0
        self._failed_change = ()
        self.active = _Active(key=("replanned",), runs=len(fwd.runs), final=True)
        events.append(Event(ego.t_s, "replan", where, why))
        return NavOutput(plan=fwd, final=True)

    def _resume(self, ego: EgoState, held: bool, done_cps: int, events: list[Event],
                where: str) -> NavOutput | None:
        """A way out of standing at the end of a plan that was not final (a pass aborted
        after its lane change, a manoeuvre whose follow-up never came) while the CIM sees
        nothing to do: after ``RESUME_AFTER_S`` the rest of the mission is planned from the
        car's pose (a reroute without new exclusions)."""
        if not held:
            self._held_since = None
            return None
        if self._held_since is None:
            self._held_since = ego.t_s
        if ego.t_s - self._held_since < RESUME_AFTER_S:
            return None
        self._held_since = None
        fwd = self._route_from((ego.x_m, ego.y_m, ego.yaw_rad), done_cps)
        if fwd is None:
            return None
        self.plan = fwd
        self.active = _Active(key=("resumed",), runs=len(fwd.runs), final=True)
        events.append(Event(ego.t_s, "resume", where,
                            "standing at the end of a non-final plan: the mission goes on "
                            "from here"))
        return NavOutput(plan=fwd, final=True)

    def _route_from(self, pose: tuple[float, float, float], done_cps: int,
                    change_after_m: float = 0.0) -> DrivePlan | None:
        """The drive plan of the rest of the mission from a pose (None when nothing is left
        or there is no route); its first lane change at least ``change_after_m`` ahead."""
        if done_cps >= len(self.checkpoints):
            return None
        try:
            route = self.routes.mission(list(self.checkpoints), start=Pose(*pose),
                                        exclude=self.exclusion, first_checkpoint=done_cps)
            return self.paths.plan(route, start_xy_yaw=pose, change_after_m=change_after_m)
        except (NoRoute, LocateError, PlanError, ValueError):
            return None
