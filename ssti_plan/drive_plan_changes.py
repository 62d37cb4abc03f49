"""The route's lane changes in the drive plan (:mod:`ssti_plan.drive_plan`): a quintic
blend of the two lanes' centrelines, as long as is comfortable at the speed limit where the
road allows (before the change's waypoint on the lane it leaves, or on along the lane it goes
into), shorter and driven slower where it does not; ending before a turn's corner; and, for a
plan made while the car moves, not before a given distance ahead (so its gap can still be
held, :mod:`ssti_plan.behaviors.route_change`).

:class:`LaneChangeSteps` is a part of :class:`~ssti_plan.drive_plan.DrivePlanner`: it uses the
planner's lane paths, stations, speed limits and vehicle
(:class:`~ssti_plan.drive_plan_map.PlanMap`).
"""

from __future__ import annotations

import numpy as np

from maneuvers import LaneChangeComfort, lane_change_length
from rndf import LaneId, WaypointId
from ssti_plan.drive_plan_build import PlanError, _Point, _RunBuilder
from ssti_plan.drive_plan_map import PlanMap
from ssti_plan.path import ReferencePath, fillet, smoothstep5
from ssti_plan.routing import EdgeKind

#: a route lane change followed by a turn ends this much before where the turn's corner fillet
#: would start on the target lane [m]
TURN_RESERVE_SLACK_M = 1.0
#: a lane change stretched along the lane it goes into ends this far before where the route
#: leaves that lane (a turn's corner, a zone) or lane A ends [m]
LANE_END_SLACK_M = 1.0


class LaneChangeSteps(PlanMap):
    """The lane-change step of the drive planner (its state: ``_skip``, the stations where
    the next along-lane steps start; ``_change_floor``, where the plan's first change may
    start)."""

    comfort: LaneChangeComfort
    _skip: dict[LaneId, float]
    _change_floor: tuple[LaneId, float] | None

    def _room_on_b(self, nodes: tuple[WaypointId, ...], kinds: tuple[EdgeKind, ...], i: int,
                   checkpoints_at: dict[int, str]) -> float | None:
        """How far along the lane it goes into the route's lane change ``i`` may end: the
        route goes on along that lane (each step ``ALONG``) up to a checkpoint, a stop sign,
        a turn (less the turn's corner), another lane change (less what that one needs) or
        its end: that waypoint's station [m]. None: the change ends at its waypoint ``v``
        (a checkpoint or a stop there, or not a lane waypoint)."""
        v = nodes[i + 1]
        if not self.is_lane_waypoint(v) or v in self.stops or (i + 1) in checkpoints_at:
            return None
        j, last = i + 1, v
        while j < len(kinds) and kinds[j] is EdgeKind.ALONG and nodes[j + 1].lane_id == v.lane_id:
            last = nodes[j + 1]
            j += 1
            if last in self.stops or j in checkpoints_at:
                break
        pb, s_last = self.waypoint_station(last)
        if j < len(kinds) and nodes[j] == last and kinds[j] is not EdgeKind.ALONG:
            if kinds[j] is EdgeKind.LANE_CHANGE:
                lat = pb.project(*self.node_xy(nodes[j + 1])).lateral_m
                s_last -= lane_change_length(self.speed_limit(last.a), max(abs(lat), 0.5),
                                             self.vehicle, self.comfort).comfortable_m
            elif kinds[j] is EdgeKind.EXIT or kinds[j] is EdgeKind.U_TURN:
                s_last -= self._turn_reserve_m(pb, s_last, nodes[j + 1]) + LANE_END_SLACK_M
            else:
                s_last -= LANE_END_SLACK_M
        return s_last

    def _lane_change(self, run: _RunBuilder, u: WaypointId, v: WaypointId,
                     turn_to: WaypointId | None = None, room_b_m: float | None = None
                     ) -> None:
        """The change from lane waypoint ``u`` onto ``v`` of the lane beside. ``turn_to``: the
        route turns at ``v`` into that waypoint; the change then ends early enough on ``v``'s
        lane for the turn's corner fillet to start on that lane (with the change ending at
        ``v`` itself the turn had no room behind and came out tighter than the car can
        steer: DARPA sample 1.1.4 -> 1.2.6 -> 4.1.1 at 1.11 x the curvature limit).
        ``room_b_m``: the route goes on along ``v``'s lane up to this station; a change that
        has less than its comfortable length before ``v`` ends further along, up to there,
        instead of being driven slower (the route's change is the graph's shortest, made at
        the first waypoint it can reach: on a lanelet map with waypoints 2 m apart it came
        out 11 m long at 8 m/s, from where the car stood)."""
        pa, _ = self.lane_path(u.lane_id)
        pb, sv = self.waypoint_station(v)
        xb, yb, _, _ = pb.sample(sv)
        end_on_a = pa.project(xb, yb).s_m
        lateral = abs(pa.project(xb, yb).lateral_m)
        side = "left" if pa.project(xb, yb).lateral_m > 0 else "right"
        cap = self.speed_limit(u.a)
        lengths = lane_change_length(cap, max(lateral, 0.5), self.vehicle, self.comfort)
        # how far back on lane A may the change start? to where this run joined lane A
        k = run.last
        while k > 0 and run.pts[k - 1].lane == u.lane_id and run.pts[k - 1].lane_s is not None \
                and not any(m[0] == k - 1 or (m[3] is not None and m[3] >= k - 1)
                            for m in run.marks if m[1] in ("turn", "lane_change", "u_turn")):
            k -= 1
        earliest = run.pts[k].lane_s if run.pts[k].lane_s is not None else end_on_a
        floor, self._change_floor = self._change_floor, None
        if floor is not None and floor[0] == u.lane_id:
            earliest = max(earliest, floor[1])
        sv_end = sv
        # lane A ends before v is abreast (a change from A's last waypoint to a far one of
        # B): the change is made beside A, then B is followed to v (blended past A's end,
        # the path cut across where only B is: DARPA sample 1.1.4 -> 1.2.6, 47 m on)
        # (a change that starts at A's last waypoint is a merge where A tapers into B: it has
        # no room beside A, and keeps the blend past A's end, Victorville 2.1.13 -> 2.2.14)
        xa1, ya1, _, _ = pa.sample(pa.length_m)
        at_a_end = pb.project(xa1, ya1)
        beside_a = pa.length_m - earliest
        slowest = lane_change_length(0.5, max(lateral, 0.5), self.vehicle,
                                     self.comfort).minimal_m
        inside_b = 1e-6 < at_a_end.s_m < pb.length_m - 1e-6
        if end_on_a >= pa.length_m - 1e-6 and inside_b and at_a_end.s_m < sv - 1.0 \
                and beside_a >= slowest:
            sv_end = max(at_a_end.s_m, float(pb.s_m[0]))
        reserve = self._turn_reserve_m(pb, sv, turn_to)
        if reserve > 0.0:
            # the car slows for the turn anyway: the change keeps at least the length that
            # is comfortable at the turn's speed (a shorter one is driven slower, below)
            slow = lane_change_length(min(cap, self.params.turn_speed_mps), max(lateral, 0.5),
                                      self.vehicle, self.comfort).comfortable_m
            xb, yb, _, _ = pb.sample(sv - reserve)
            spare = pa.project(xb, yb).s_m - earliest - slow
            if spare < 0.0:  # only room the change at the turn's speed does not need
                reserve = max(reserve + spare, 0.0)
            sv_end = min(sv_end, max(sv - reserve, float(pb.s_m[0])))
        if sv_end < sv:
            xb, yb, _, _ = pb.sample(sv_end)
            end_on_a = pa.project(xb, yb).s_m
        elif room_b_m is not None and end_on_a - earliest < lengths.comfortable_m:
            # the comfortable length from the earliest start, on along lane B (not past lane
            # A's end: the blend follows both)
            want_a = min(earliest + lengths.comfortable_m, pa.length_m - LANE_END_SLACK_M)
            xa, ya, _, _ = pa.sample(want_a)
            sv_end = min(max(pb.project(xa, ya).s_m, sv), room_b_m, pb.length_m)
            if sv_end > sv + 1e-6:
                xb, yb, _, _ = pb.sample(sv_end)
                end_on_a = pa.project(xb, yb).s_m
                self._skip[v.lane_id] = sv_end
            else:
                sv_end = sv
        start_on_a = max(earliest, end_on_a - lengths.comfortable_m)
        avail = end_on_a - start_on_a
        if avail < 1.0:
            raise PlanError(f"lane change {u}->{v}: no room on lane {u.lane_id}")
        if avail < lengths.comfortable_m:
            # the speed at which ``avail`` is a comfortable change (bisection on the speed)
            lo, hi = 0.5, cap
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                if lane_change_length(mid, max(lateral, 0.5), self.vehicle,
                                      self.comfort).comfortable_m <= avail:
                    lo = mid
                else:
                    hi = mid
            cap = lo
        # drop the points already emitted past the change's start, then blend the lanes
        while len(run.pts) > 1 and run.pts[-1].lane == u.lane_id and \
                (run.pts[-1].lane_s or 0.0) > start_on_a + 1e-6:
            run.pts.pop()
        run.node_idx = [(w, min(i, run.last)) for w, i in run.node_idx]
        run.marks = [(min(m[0], run.last),) + m[1:] for m in run.marks]
        end = run.pts[-1]
        if end.lane == u.lane_id and end.lane_s is not None and start_on_a > end.lane_s:
            # on along lane A to where the change starts (past ``u``: a change stretched
            # or held back), the lane's own curve, not a chord
            for st in pa.s_m[(pa.s_m > end.lane_s + 1e-6) & (pa.s_m < start_on_a - 1e-6)]:
                x, y, _, _ = pa.sample(float(st))
                run.add(_Point(x, y, u.lane_id, float(st), u.a, self.speed_limit(u.a)))
        xa0, ya0, _, _ = pa.sample(start_on_a)
        start_on_b = pb.project(xa0, ya0).s_m
        n = max(int(avail / self.params.ds_m), 8)
        i0 = run.last
        for uu in np.linspace(0.0, 1.0, n + 1):
            w = float(smoothstep5(np.array(uu)))
            ax, ay, _, _ = pa.sample(start_on_a + uu * (end_on_a - start_on_a))
            sb = start_on_b + uu * (sv_end - start_on_b)
            bx, by, _, _ = pb.sample(sb)
            on_b = uu >= 1.0
            run.add(_Point((1 - w) * ax + w * bx, (1 - w) * ay + w * by,
                           v.lane_id if on_b else None, sb if on_b else None, u.a, cap))
        run.marks.append((i0, "lane_change", f"{u}->{v}", run.last, side, avail))
        if sv_end < sv - 1e-6:  # on along lane B to v, where the turn can start earlier
            ss = pb.s_m[(pb.s_m > sv_end + 1e-6) & (pb.s_m < sv - 1e-6)].tolist() + [sv]
            for st in ss:
                x, y, _, _ = pb.sample(float(st))
                run.add(_Point(x, y, v.lane_id, float(st), v.a, self.speed_limit(v.a)))

    def _turn_reserve_m(self, pb: ReferencePath, sv: float, turn_to: WaypointId | None
                        ) -> float:
        """How far before the exit waypoint at station ``sv`` of lane path ``pb`` the corner
        fillet of the turn into ``turn_to`` starts (0: no turn, or none needed) [m]."""
        if turn_to is None:
            return 0.0
        h1 = self.node_heading_rad(turn_to)
        if h1 is None:
            return 0.0
        x, y, h0, _ = pb.sample(sv)
        r_turn = self.vehicle.min_turn_radius_m * self.params.turn_radius_factor
        f = fillet((x, y), float(h0), self.node_xy(turn_to), h1, r_turn)
        return 0.0 if f is None else f[0] + TURN_RESERVE_SLACK_M
