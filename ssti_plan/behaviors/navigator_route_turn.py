"""Route U-turns too tight to drive (:mod:`ssti_plan.behaviors.route_turn`), made by the
Navigator as turnarounds (a part of :class:`~ssti_plan.behaviors.navigator.Navigator`): the
plan cut before such a U-turn, the turnaround into the U-turn's lane at its end (after an
approaching mover), its exit counted as blocked when no turn fits, and the rest of the
mission from the lane the car turned into.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from rndf import WaypointId
from ssti_plan.behaviors.navigator_replan import Replans
from ssti_plan.behaviors.navigator_turnaround import Turnarounds
from ssti_plan.behaviors.navigator_types import EVENT_OF, NavOutput, _Active, _boxes
from ssti_plan.behaviors.reroute import reroute
from ssti_plan.behaviors.route_turn import RouteTurn, closing_mover, cut_before_u_turn
from ssti_plan.cim import (
    CimEgo,
    CimMode,
    CimState,
    Decision,
    RerouteRequest,
    TurnaroundRequest,
    turn_area_mover,
)
from ssti_plan.drive_plan import DrivePlan
from ssti_plan.messages import BehaviorKind, EgoState, Event, Gear, TurnSignal
from ssti_plan.routing import Pose

#: a route U-turn is made as a turnaround at most this many times in a mission
MAX_SAME_ROUTE_TURNS = 2


class RouteTurns(Replans, Turnarounds):
    """The route U-turn steps of the Navigator (its state: the pending route U-turn, whether
    its moves are driven, the ones made, the wait before one)."""

    turnaround_times_s: list[float]
    _verify_region: Any
    _gap_hold: str | None
    _route_turn: RouteTurn | None
    _route_turning: bool
    _turns_made: dict[str, int]
    _route_wait_since: float | None

    def _cut_route_turn(self, plan: DrivePlan) -> DrivePlan | None:
        """``plan`` cut before its first U-turn the car cannot drive (it stops there and the
        Navigator turns around), remembering the U-turn; None when it has none."""
        v = self.vehicle
        cut = cut_before_u_turn(plan, v.min_turn_radius_m, v.length_m - v.rear_overhang_m)
        if cut is None or self._turns_made.get(cut[1].label, 0) >= MAX_SAME_ROUTE_TURNS:
            # (the same route U-turn made as a turnaround again and again: the mission's way
            # keeps coming back to it; it is driven as planned instead)
            return None
        self._route_turn = cut[1]
        return cut[0]

    def _with_route_turn(self, out: NavOutput) -> NavOutput:
        """A new plan of this tick, cut before a U-turn the car cannot drive (not final)."""
        if out.plan is None or self._route_turning:
            return out
        self._route_turn = None
        cut = self._cut_route_turn(out.plan)
        if cut is None:
            return out
        if self.active.final:
            self.active.final = False
        return replace(out, plan=cut, final=False)

    def _on_turn_lane(self, ego: EgoState) -> CimEgo | None:
        """The car on the MLR lane the pending route U-turn leaves (the car stands where the
        route leaves that lane, which may be outside its stretch on the MLR: a route from a
        zone's entry starts there); None when the car is not within half a lane of it."""
        rt = self._route_turn
        if rt is None:
            return None
        best: tuple[float, int, float] | None = None
        for j, ml in enumerate(self.mlr.lanes):
            if str(ml.lane) != rt.from_lane:
                continue
            pr = ml.polyline.project(ego.x_m, ego.y_m)
            if abs(pr.lateral_m) <= 0.5 * ml.width_m and (best is None
                                                           or abs(pr.lateral_m) < best[0]):
                best = (abs(pr.lateral_m), j, pr.s_m)
        if best is None:
            return None
        return CimEgo(best[1], best[2], ego.v_mps, ego.t_s)

    def _in_a_lane(self, x_m: float, y_m: float) -> bool:
        """Whether a point lies in one of the MLR's lanes (not its zone crossings)."""
        loc = self.mlr.locate(x_m, y_m)
        return loc.inside and self.mlr[loc.index].lane is not None

    def _start_route_turn(self, ego: EgoState, cim_ego: CimEgo, world: Any,
                          tracks: Sequence[Any], done_cps: int, events: list[Event],
                          where: str) -> NavOutput:
        """At the end of a plan cut before a route U-turn the car cannot drive: the
        turnaround into the U-turn's lane, planned like a blockage's (the lane's and the
        opposing lanes' road, static objects avoided, other places along the lane when none
        fits here); an approaching mover is waited for first. When no turn fits, the
        U-turn's exit counts as blocked: the reroute around it, or unreachable."""
        rt = self._route_turn
        assert rt is not None
        p = self.params
        mover = turn_area_mover(self.mlr, cim_ego, world, p)
        why = None
        if mover is not None:
            o, t_in = mover
            why = (o.id, f"{o.id} approaching (in the turn area in {t_in:.1f} s)")
        else:
            near = closing_mover(tracks, ego, p.static_speed_mps,
                                  in_lane=self._in_a_lane)
            if near is not None:
                why = (near[0], f"{near[0]} closing in (within {near[1]:.1f} m in "
                                f"{near[2]:.1f} s)")
        if self._route_wait_since is None or why is None:
            self._route_wait_since = ego.t_s if why is not None else None
        if why is not None and ego.t_s - (self._route_wait_since or ego.t_s) \
                <= p.turn_hold_timeout_s:
            if self._gap_hold != why[0]:
                self._gap_hold = why[0]
                events.append(Event(ego.t_s, "wait", where,
                                    f"route U-turn {rt.label}: {why[1]}: wait"))
            return NavOutput(stop_ahead_m=0.0, speed_cap_mps=0.0, signal=TurnSignal.LEFT,
                             behavior="wait")
        self._gap_hold = None
        self._route_wait_since = None
        opp = self.mlr.opposing_lanes(cim_ego.lane, cim_ego.s_m)
        target = next((j for j in opp.lanes if str(self.mlr[j].lane) == rt.to_lane),
                      opp.furthest)
        if target is None:
            target = next((j for j, ml in enumerate(self.mlr.lanes)
                           if str(ml.lane) == rt.to_lane), None)
        ml = self.mlr[cim_ego.lane]
        if target is None or ml.lane is None:
            return self._route_turn_failed(ego, cim_ego, done_cps, events, where,
                                           f"the lane {rt.to_lane} of the U-turn is not on the "
                                           "route's lanes here")
        lateral = abs(self.mlr[target].polyline.project(ego.x_m, ego.y_m).lateral_m)
        lane_w = ml.width_m
        width = lateral + 0.5 * lane_w + 0.5 * self.mlr[target].width_m
        path = self.paths.lane_path(ml.lane)[0]
        s_car = path.project(ego.x_m, ego.y_m).s_m
        behind = [o for o in world.in_lane(cim_ego.lane) if o.s_front_m <= 0.0]
        free_behind = min((-o.s_front_m - p.rear_m for o in behind), default=math.inf)
        kind = BehaviorKind.U_TURN if lateral >= 2.0 * p.min_turn_radius_m \
            else BehaviorKind.K_TURN
        req = TurnaroundRequest(
            kind=kind, lane=cim_ego.lane, opposing_lane=target, lateral_m=lateral,
            lanes_each_way=max(1, round(width / (2.0 * lane_w))), road_width_m=width,
            space_ahead_m=max(min(path.length_m - s_car, p.turn_area_ahead_m), 0.0),
            space_behind_m=max(min(s_car, free_behind + p.rear_m, p.max_space_behind_m)
                               - p.turn_margin_m, 0.0))
        near = p.turn_area_ahead_m + p.turn_area_behind_m \
            + getattr(self.turnaround, "max_backup_m", 0.0)
        statics = [b for b in _boxes(tracks, ego, near) if b.speed_mps < p.static_speed_mps]
        region, lane_path = self._turn_region(cim_ego)
        self._verify_region = region
        t0 = time.perf_counter()
        res = self.turnaround.plan(req, ego, statics, region=region, lane=lane_path)
        self.turnaround_times_s.append(time.perf_counter() - t0)
        if not res.success:
            return self._route_turn_failed(ego, cim_ego, done_cps, events, where,
                                           res.message.split("; tried:")[0])
        kind = BehaviorKind.K_TURN if any(r.gear is Gear.REVERSE for r in res.runs) \
            else BehaviorKind.U_TURN
        reason = (f"route U-turn {rt.label}: {rt.why} (the road is {width:.1f} m wide, "
                  f"2 R_min {2 * p.min_turn_radius_m:.1f} m): {kind.value} into lane "
                  f"{rt.to_lane}")
        self.state = CimState(mode=CimMode.TURNAROUND, turn=kind, since_s=ego.t_s,
                              home_lane=cim_ego.lane)
        self.last = Decision(kind, reason, self.state, target_lane=target,
                             signal=TurnSignal.LEFT, turnaround=req)
        self.active = _Active(key=(kind, None, CimMode.TURNAROUND), runs=len(res.runs),
                              final=False)
        self._turn_lane = target
        self._turn_runs = res.runs
        self._hold_run = None
        self._turn_failure = None
        self._route_turning = True
        events.append(Event(ego.t_s, EVENT_OF[kind], where, reason))
        events.append(Event(ego.t_s, "turnaround_plan", where,
                            f"{res.message}, {res.solve_time_s:.2f} s"))
        return NavOutput(plan=DrivePlan(res.runs, self.plan.route), final=False,
                         signal=TurnSignal.LEFT, behavior=kind.value, decision=self.last,
                         own_runs=len(res.runs))

    def _route_turn_failed(self, ego: EgoState, cim_ego: CimEgo, done_cps: int,
                           events: list[Event], where: str, why: str) -> NavOutput:
        """No turnaround for a route U-turn: its exit counts as blocked (the reroute from
        where the car stands avoids it; none: the mission is unreachable, naming why)."""
        rt = self._route_turn
        assert rt is not None
        self._route_turn = None
        self._turn_failure = f"route U-turn {rt.label}: {why}"
        first = min(done_cps, len(self.checkpoints) - 1)
        try:
            wp = (WaypointId.parse(rt.label.partition("->")[0]),)
        except ValueError:
            wp = ()
        out = reroute(self.routes, self.paths, self.checkpoints, first,
                      Pose(ego.x_m, ego.y_m, ego.yaw_rad), RerouteRequest(wp, ()),
                      self.exclusion)
        if not out.success or out.plan is None or out.mlr is None:
            return self._unreachable(ego, out, first, events, where)
        return self._adopt(out, ego, events, where,
                           f"{out.message} (no turnaround for the route U-turn {rt.label})")

    def _after_route_turn(self, ego: EgoState, cim_ego: CimEgo, done_cps: int,
                          events: list[Event], where: str) -> NavOutput | None:
        """The route U-turn's moves are done: the rest of the mission from the lane the car
        turned into, with a new MLR (None: no route from there; the CIM's reroute follows)."""
        rt = self._route_turn
        self._route_turning = False
        self._route_turn = None
        if rt is not None:
            self._turns_made[rt.label] = self._turns_made.get(rt.label, 0) + 1
        label = rt.label if rt is not None else "?"
        out = self._replan_from_pose(ego, done_cps, events, where,
                                     f"route U-turn {label} made: the mission goes on from "
                                     "here", poses=self._reroute_poses(ego, cim_ego))
        if out is not None:
            self._turn_lane = None
            self._turn_runs = ()
            self._hold_run = None
        return out
