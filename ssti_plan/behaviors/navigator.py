"""Advanced Navigation in the loop: runs the CIM at the deliberative rate and turns its
decisions into drive plans for Basic Mobility and the Vehicle Controller.

Per tick: locate the ego on the MLR, place the tracked objects on its lanes, ``decide``, and
act on a *new* decision (one whose behaviour, target lane or CIM mode differs from the last):

* CHANGE_LANE / PASS out of the lane: the NMPC lane-change run; into a passing lane (an
  avoidance or a pass, the CIM orders the way back) it continues along that lane; back into
  the home lane (or toward the exit lane) it is spliced to a route planned from the pose
  where the change ends, so the mission carries on;
* BACK_UP: a reverse run, then the route from where it ends (the CIM re-checks when the
  reverse run is done);
* U_TURN / K_TURN: the turnaround runs (one per move, gears per move), planned on the road
  the car drives (the ego lane's and the opposing lanes' filleted paths) and, when no turn
  fits where the car stands, elsewhere along the ego lane (the first run drives there);
  when the last one ends the CIM asks for the reroute, which gives a new route, MLR and plan;
  when no turn fits anywhere the reroute from where the car stands follows, and an
  unreachable names why;
* STOP / WAIT: a stop target before the blockage / where the car stands; ABORT_PASS: a speed
  cap below the mover's speed; FOLLOW: ACC on the lead (the controller already does it).

Tracks younger than ``min_track_age_s`` are not acted on (the tracker's static/moving class
needs a few scans). A behaviour that cannot be planned (solver failure, infeasible, collision, no route) is a
safe stop (``failed=True``, event ``safe_stop``), retried after ``retry_s``.

The Navigator's parts, by concept: its types and shared state (``navigator_types.py``), the
obstacle lane changes (``navigator_lane_change.py``), the turnarounds
(``navigator_turnaround.py``), the new plans of the rest of the mission
(``navigator_replan.py``) and the route U-turns made as turnarounds
(``navigator_route_turn.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from controllers import wrap_angle_rad
from maneuvers import LaneChangeConfig, TurnaroundConfig, VehicleParams
from ssti_plan.behaviors.backup import backup_run
from ssti_plan.behaviors.lane_change import LaneChangeBehavior
from ssti_plan.behaviors.navigator_lane_change import LaneChanges
from ssti_plan.behaviors.navigator_route_turn import RouteTurns
from ssti_plan.behaviors.navigator_turnaround import _moves_time_s
from ssti_plan.behaviors.navigator_types import EVENT_OF, NavOutput, Unreachable, _Active, _boxes
from ssti_plan.behaviors.reroute import reroute
from ssti_plan.behaviors.route_change import GateHold, GateReplan, RouteChangeGate
from ssti_plan.behaviors.route_turn import RouteTurn
from ssti_plan.behaviors.turnaround import TurnaroundBehavior
from ssti_plan.cim import CimEgo, CimMode, CimParams, CimState, Decision, decide, observe
from ssti_plan.cim.lanes import checkpoint_room_behind_m
from ssti_plan.cim.locate import locate_ego
from ssti_plan.collision import VehicleDims
from ssti_plan.drive_plan import DrivePlan, DrivePlanner, DriveRun
from ssti_plan.messages import BehaviorKind, EgoState, Event, TurnSignal
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import NO_EXCLUSION, Exclusion, RoutePlanner
from ssti_plan.verify import PlanVerifier

#: a lane no change could be planned into counts as blocked until the car is this far away [m]
UNPLANNABLE_M = 5.0
#: how many MLR groups ahead of the car's the lane of a stalled lead is looked for
STALL_GROUPS_AHEAD = 5


class Navigator(LaneChanges, RouteTurns):
    """The CIM in the loop (see the module docstring)."""

    def __init__(self, mlr: MultiLaneRoute, routes: RoutePlanner, paths: DrivePlanner,
                 plan: DrivePlan, checkpoints: Sequence[int], vehicle: VehicleParams,
                 params: CimParams | None = None, retry_s: float = 1.0,
                 min_track_age_s: float = 1.0,
                 lane_change: LaneChangeBehavior | None = None,
                 turnaround: TurnaroundBehavior | None = None,
                 lane_change_config: LaneChangeConfig | None = None,
                 turnaround_config: TurnaroundConfig | None = None,
                 max_reroute_failures: int = 3, max_lane_change_failures: int = 3,
                 receding_config: LaneChangeConfig | None | bool = True) -> None:
        self.mlr = mlr
        self.routes = routes
        self.paths = paths
        self.plan = plan
        self.checkpoints = tuple(checkpoints)
        self._checkpoint_xy = {int(c.checkpoint_id): (w.x_m, w.y_m) for c in paths.net.checkpoints()
                               for w in (paths.net.waypoint(c.waypoint_id),)}  # (raw: no PlanError)
        self.vehicle = vehicle
        self._checker: Any = None  # the python-fcl checker of new plans, built when needed
        self._verify_region: Any = None  # the road polygon the last turnaround was planned in
        self.verifier: PlanVerifier | None = PlanVerifier(
            VehicleDims(vehicle.length_m, vehicle.width_m, vehicle.rear_overhang_m),
            vehicle.min_turn_radius_m, vehicle.max_speed_mps, vehicle.max_reverse_speed_mps)
        self.params = params or CimParams(
            front_m=vehicle.length_m - vehicle.rear_overhang_m, rear_m=vehicle.rear_overhang_m,
            width_m=vehicle.width_m, min_turn_radius_m=vehicle.min_turn_radius_m)
        self.retry_s = retry_s
        self.min_track_age_s = min_track_age_s
        self._lane_change = lane_change
        self._turnaround = turnaround
        self._lane_change_config = lane_change_config
        self._receding_config = receding_config
        self._turnaround_config = turnaround_config
        self.state = CimState()
        self.exclusion: Exclusion = NO_EXCLUSION
        self.group = 0
        self.active = _Active()
        self._held_since: float | None = None  # standing at the end of a non-final plan
        self.last: Decision | None = None
        self.turnaround_times_s: list[float] = []
        self.max_reroute_failures = max_reroute_failures
        self.reroute_failures = 0
        self.max_lane_change_failures = max_lane_change_failures
        self.lane_change_failures = 0           # in a row, of the same change
        self._failed_change: tuple[Any, ...] = ()
        # lanes no change could be planned into, standing where: they count as blocked there
        self._unplannable: dict[Any, tuple[float, float]] = {}
        self.unreachable: Unreachable | None = None
        self._stall_since: float | None = None  # at rest behind a stationary lead since
        self._stall_group: int | None = None    # the group of the lead declared a blockage
        self._turn_lane: int | None = None      # the MLR lane the turnaround turns into
        self._turn_runs: tuple[Any, ...] = ()   # the turnaround's moves
        self._hold_run: int | None = None       # holding at the start of this move
        self._turn_failure: str | None = None   # why the last turnaround found no turn
        self._run_index = 0
        self._gap_hold: str | None = None       # what a route U-turn waits for
        self.route_gate = RouteChangeGate(min_track_age_s)  # the route's own lane changes
        # a route U-turn too tight to drive: the plan ends before it, the car turns around
        self._route_turn: RouteTurn | None = None
        self._route_turning = False             # the route U-turn's moves are being driven
        self._turns_made: dict[str, int] = {}   # route U-turns made as turnarounds, by exit
        self._route_wait_since: float | None = None  # waiting to start a route U-turn since
        self._first_tick = True
        self._t0_s = 0.0                        # the first tick's time

    # ------------------------------------------------------------------------------------
    def tick(self, ego: EgoState, tracks: Sequence[Any], run_index: int, at_run_end: bool,
             checkpoints_done: int, lead: tuple[Any, str | None] | None = None,
             held: bool = False, run: DriveRun | None = None,
             s_run_m: float | None = None) -> NavOutput:
        """One deliberative tick (see :meth:`_tick`); a behaviour's own runs are verified
        (:class:`~ssti_plan.verify.PlanVerifier`) before they are released: a rejected plan
        is a behaviour that could not be planned (safe stop, retried)."""
        out = self._tick(ego, tracks, run_index, at_run_end, checkpoints_done, lead, held,
                         run, s_run_m)
        if out.plan is None or out.own_runs <= 0 or self.verifier is None:
            return out
        own = out.plan.runs[:out.own_runs]
        turning = any(r.marks_of("turnaround") for r in own)
        verdict = self.verifier.check(own, tracks,
                                      region=self._verify_region if turning else None,
                                      v0_mps=ego.v_mps, t0_s=ego.t_s)
        if verdict.ok:
            return out
        events = list(out.events)
        where = events[-1].where if events else ""
        events.append(Event(ego.t_s, "plan_rejected", where, "; ".join(verdict.reasons)))
        why = "verify: " + verdict.reasons[0]
        d = out.decision if out.decision is not None else self.last
        if d is not None and d.kind in (BehaviorKind.CHANGE_LANE, BehaviorKind.PASS):
            # as a change that could not be planned: retried, then its lane counts as
            # blocked (a rejection is never a wait: seed 9016 stood 560 s retrying it)
            failed = self._lane_change_failed(d, ego, why, events, where, checkpoints_done,
                                              d.state.mode is CimMode.RETURN)
        else:
            if d is not None and d.kind in (BehaviorKind.U_TURN, BehaviorKind.K_TURN):
                self._turn_failure = why  # as a turnaround that found no turn: reroute
            failed = self._fail(ego, why, events, where)
        return replace(failed, events=tuple(events), plan_time_s=out.plan_time_s,
                       decision=out.decision, behavior="stop")

    def _tick(self, ego: EgoState, tracks: Sequence[Any], run_index: int, at_run_end: bool,
              checkpoints_done: int, lead: tuple[Any, str | None] | None = None,
              held: bool = False, run: DriveRun | None = None,
              s_run_m: float | None = None) -> NavOutput:
        """One deliberative tick. ``run_index``: Basic Mobility's current run; ``at_run_end``:
        the car stands at the end of the plan's last run; ``checkpoints_done``: mission
        checkpoints reached so far (the next route starts at the next one); ``lead``: the
        nearest object on the path ahead (a ``LeadState`` with ``gap_m`` and ``speed_mps``,
        and its id), for the stopped-lead timeout; ``run`` / ``s_run_m``: the run being
        driven and the car's station on it, for the gap check before the route's own lane
        changes."""
        t0 = time.perf_counter()
        if self.unreachable is not None:
            return NavOutput(stop_ahead_m=0.0, behavior="stop", unreachable=self.unreachable)
        if self._first_tick:
            self._first_tick = False
            self._t0_s = ego.t_s
            cut = self._cut_route_turn(self.plan)
            if cut is not None:  # the mission's plan ends before a U-turn it cannot drive
                return NavOutput(plan=cut, final=False, behavior="drive",
                                 plan_time_s=time.perf_counter() - t0)
        stalled = self._stalled(ego, lead, tracks, run, s_run_m)
        loc = self._locate(ego)
        if self._route_turn is not None and not self._route_turning and at_run_end \
                and abs(ego.v_mps) <= self.params.stopped_mps \
                and self.state.mode in (CimMode.ROUTE, CimMode.FOLLOW):
            # at the end of a plan cut before a route U-turn: turn around there
            here = loc if loc is not None else self._on_turn_lane(ego)
            if here is not None:
                events = []
                ml = self.mlr[here.lane]
                where = str(ml.lane) if ml.lane is not None \
                    else f"({ego.x_m:.1f}, {ego.y_m:.1f})"
                aged = [tr for tr in tracks
                        if getattr(tr, "age_s", math.inf) >= self.min_track_age_s]
                reach = self.params.turn_area_ahead_m + self.params.view_range_m
                young = [tr for tr in tracks if tr not in aged
                         and math.hypot(tr.x_m - ego.x_m, tr.y_m - ego.y_m) < reach]
                if young or ego.t_s - self._t0_s < self.min_track_age_s + 0.5:
                    # what is near is not classified yet (a mover or not): hold a moment
                    return NavOutput(stop_ahead_m=0.0, speed_cap_mps=0.0, behavior="wait",
                                     signal=TurnSignal.LEFT,
                                     plan_time_s=time.perf_counter() - t0)
                world = observe(self.mlr, here, aged, self.params, 0.0)
                out = self._start_route_turn(ego, here, world, aged, checkpoints_done,
                                             events, where)
                return replace(self._with_route_turn(out), events=tuple(events) + out.events,
                               plan_time_s=time.perf_counter() - t0)
        if loc is None:  # in no lane of the route near the car (an intersection, a plan's end)
            where = f"({ego.x_m:.1f}, {ego.y_m:.1f})"
            events: list[Event] = []
            resumed = self._resume(ego, held, checkpoints_done, events, where)
            if resumed is not None:
                return replace(self._with_route_turn(resumed), events=tuple(events))
            if self.last is not None and self.last.kind in (BehaviorKind.STOP,
                                                            BehaviorKind.WAIT) \
                    and self.last.reroute is None and self.last.state.blocked_lane is not None:
                # lost the car's place for a tick while stopping for a blockage: keep
                # stopping (releasing the stop let the car speed up into the barrier)
                return NavOutput(stop_ahead_m=0.0, behavior="stop")
            return NavOutput(behavior="drive")
        cim_ego = loc
        ml = self.mlr[cim_ego.lane]
        desired = (self.paths.speed_limit(ml.lane.segment) if ml.lane is not None
                   else self.paths.params.zone_speed_mps)
        done = self._maneuver_done(run_index, at_run_end)
        young = [tr for tr in tracks if getattr(tr, "age_s", math.inf) < self.min_track_age_s]
        tracks = [tr for tr in tracks if getattr(tr, "age_s", math.inf) >= self.min_track_age_s]
        world = observe(self.mlr, cim_ego, tracks, self.params, desired, done)
        if young:
            pending = observe(self.mlr, cim_ego, young, self.params, desired).objects
            world = replace(world, unconfirmed=pending)
        if stalled is not None:
            world = replace(world, stalled_id=stalled, stalled_gap_m=lead[0].gap_m if lead else None)
        if self._changing():
            world = replace(world, changing=True)
        self._run_index = run_index
        if self.state.mode is CimMode.TURNAROUND and self._turn_runs:
            world = replace(world, turn_remaining_s=_moves_time_s(self._turn_runs[run_index:]))
        self._unplannable = {k: xy for k, xy in self._unplannable.items()
                             if math.hypot(ego.x_m - xy[0], ego.y_m - xy[1]) < UNPLANNABLE_M}
        if self._unplannable:
            world = replace(world, unplannable=tuple(self._unplannable))
        cp_xy = self._checkpoint_xy.get(int(self.checkpoints[checkpoints_done])) \
            if checkpoints_done < len(self.checkpoints) else None
        if cp_xy is not None:  # (not backed up or turned past the next checkpoint behind)
            world = replace(world, room_behind_m=checkpoint_room_behind_m(
                self.mlr, cim_ego, cp_xy, self.params.rear_m))
        d = decide(self.mlr, cim_ego, world, self.state, self.params)
        prev = self.last
        self.state = d.state
        self.last = d
        key = (d.kind, None if d.target_lane is None else self.mlr[d.target_lane].lane,
               d.state.mode)
        new = key != self.active.key
        events = []
        where = str(ml.lane) if ml.lane is not None else f"({ego.x_m:.1f}, {ego.y_m:.1f})"
        if new and (prev is None or prev.kind is not d.kind) and d.kind in EVENT_OF \
                and not (d.kind is BehaviorKind.WAIT and d.state.mode is CimMode.TURNAROUND):
            events.append(Event(ego.t_s, EVENT_OF[d.kind], where, d.reason))
        if new and d.kind is BehaviorKind.STOP and "blocked" in d.reason:
            events.append(Event(ego.t_s, "blocked", where, d.reason))
        out = self._act(d, ego, cim_ego, tracks, new, checkpoints_done, events, where)
        if out.plan is None and stalled is not None and prev is not None \
                and prev.state.mode is CimMode.RETURN and d.state.mode is not CimMode.RETURN:
            # the change back stood behind a stationary object and was given up: the mission
            # goes on from the pose (the object is then an obstacle of the lane it is in)
            fwd = self._route_from((ego.x_m, ego.y_m, ego.yaw_rad), checkpoints_done)
            if fwd is not None:
                self.plan = fwd
                self.active = _Active(key=("replanned",), runs=len(fwd.runs), final=True)
                events.append(Event(ego.t_s, "resume", where,
                                    f"the change back stood behind {stalled}: the mission "
                                    "goes on from here"))
                out = NavOutput(plan=fwd, final=True)
        if out.plan is None and d.kind in (BehaviorKind.DRIVE_LANE, BehaviorKind.FOLLOW):
            out = self._resume(ego, held, checkpoints_done, events, where) or out
        else:
            self._held_since = None
        if out.plan is None and d.kind in (BehaviorKind.DRIVE_LANE, BehaviorKind.FOLLOW) \
                and d.state.mode in (CimMode.ROUTE, CimMode.FOLLOW) and run is not None \
                and s_run_m is not None:
            out = self._route_change_gap(out, run, s_run_m, cim_ego, world, ego, events, where,
                                         checkpoints_done)
        else:
            self.route_gate.reset()
        out = self._with_route_turn(out)
        dt = time.perf_counter() - t0
        own = 0 if out.plan is None or self.active.key in (("rerouted",), ("replanned",)) \
            else self.active.runs
        return NavOutput(out.plan, out.final, out.stop_ahead_m, out.speed_cap_mps, out.signal,
                         tuple(events) + out.events, d.kind.value, d, out.failed, dt, own,
                         out.unreachable)

    def _route_change_gap(self, out: NavOutput, run: DriveRun, s_run_m: float,
                          cim_ego: CimEgo, world: Any, ego: EgoState, events: list[Event],
                          where: str, done_cps: int) -> NavOutput:
        """The gate before the route's next lane change (:class:`RouteChangeGate`): a replan
        from the car's pose (a change given up: ``lane_change_abort``; one too near to hold),
        or a stop at the change's start, the signal on (``gap_wait`` when the hold begins)."""
        verdict = self.route_gate.step(run, s_run_m, self.mlr, cim_ego, world, self.params,
                                       ego.t_s, ego.x_m, ego.y_m, self.exclusion)
        if isinstance(verdict, GateReplan):
            fresh = self._replan_from_pose(ego, done_cps, events, where, verdict.why,
                                           change_after_m=verdict.change_after_m)
            if fresh is not None:
                if verdict.abort is not None:
                    events.insert(len(events) - 1,
                                  Event(ego.t_s, "lane_change_abort", where, verdict.why))
                return fresh
            verdict = None if verdict.abort is not None else self.route_gate.step(
                run, s_run_m, self.mlr, cim_ego, world, self.params, ego.t_s, ego.x_m,
                ego.y_m, self.exclusion)
        if not isinstance(verdict, GateHold):
            return out
        hold = verdict.hold
        if verdict.new:
            events.append(Event(ego.t_s, "gap_wait", where,
                                f"lane change {hold.mark.label}: {hold.reason}"))
        stop = hold.stop_ahead_m if out.stop_ahead_m is None \
            else min(out.stop_ahead_m, hold.stop_ahead_m)
        signal = TurnSignal.LEFT if hold.mark.side == "left" else TurnSignal.RIGHT
        return replace(out, stop_ahead_m=stop, signal=signal)

    # ------------------------------------------------------------------------------------
    def _stalled(self, ego: EgoState, lead: tuple[Any, str | None] | None,
                 tracks: Sequence[Any], run: DriveRun | None = None,
                 s_run_m: float | None = None) -> str | None:
        """The id of the stationary lead the car has stood behind for longer than
        ``stopped_lead_timeout_s`` (None: not stalled). When the CIM did not see it as a
        blockage (just after an exit, from inside an intersection), the CIM is moved to the
        MLR group of the lane it stands in, so that decision 6 applies there."""
        p = self.params
        obj, lead_id = lead if lead is not None else (None, None)
        calm = self.state.mode in (CimMode.ROUTE, CimMode.FOLLOW, CimMode.RETURN)
        if (obj is None or lead_id is None or abs(ego.v_mps) > p.stopped_mps or not calm
                or obj.speed_mps >= p.static_speed_mps
                or obj.gap_m > p.min_lane_change_m + p.obstacle_margin_m):
            self._stall_since = None
            return None
        if self._stall_since is None:
            self._stall_since = ego.t_s
        if ego.t_s - self._stall_since < p.stopped_lead_timeout_s:
            return None
        tr = next((t for t in tracks if str(t.id) == lead_id), None)
        if tr is not None and self._stall_group is None and run is not None \
                and s_run_m is not None:
            # the group of the lane the car's path enters where the lead stands (a closure
            # fitted as one box across the road has its centre between the lanes, inside the
            # opposing one: the CIM looked at the road beyond the dead end's U-turn, saw it
            # clear and stood for ever, campaign seed 3195)
            front = self.params.front_m
            lane = run.lane_at(min(s_run_m + front + obj.gap_m + 1.0, run.path.length_m))
            groups = sorted({ml.group for ml in self.mlr.lanes})
            for g in groups:
                if g < self.group or g > self.group + STALL_GROUPS_AHEAD:
                    continue
                hit = next((ml for ml in self.mlr.lanes if ml.group == g
                            and ml.role == "route" and ml.lane == lane), None)
                if hit is not None and lane is not None:
                    self._stall_group = g
                    self.group = g
                    break
        if tr is not None and self._stall_group is None:
            # the lead's lane is ahead on the path, past the short groups of an intersection
            # (Victorville 1.2 -> 38.1 -> 1.3: two connector groups, one of zero length,
            # put the barrier on 1.3 three groups ahead; the car stood for 480 s)
            groups = {ml.group for ml in self.mlr.lanes}
            for g in range(self.group, self.group + STALL_GROUPS_AHEAD + 1):
                if g not in groups:
                    continue
                loc = self.mlr.locate(tr.x_m, tr.y_m, group=g)
                if loc.inside and self.mlr[loc.index].role != "opposing":
                    self._stall_group = g
                    self.group = g
                    break
        return lead_id

    def _locate(self, ego: EgoState) -> CimEgo | None:
        """The ego on the MLR near the last group (:func:`ssti_plan.cim.locate.locate_ego`:
        None in no lane of the groups around it); the group of a blockage found by the
        stopped-lead timeout while it is handled."""
        if self._stall_group is not None and self.state.blocked_since_s is None \
                and self.state.mode is CimMode.ROUTE and self._stall_since is None:
            self._stall_group = None
        found = locate_ego(self.mlr, ego.x_m, ego.y_m, ego.yaw_rad, ego.v_mps, ego.t_s,
                           self.group, self.state, self._stall_group,
                           self.params.max_space_behind_m)
        if found is None:
            return None
        self.group = found.group
        return found.ego

    def _maneuver_done(self, run_index: int, at_run_end: bool) -> bool:
        if self.state.mode is CimMode.BACK_UP:
            # the reverse run is done when the next run starts, or when it was the last one
            # (no route on from where it ends); a back-up that could not be planned is
            # skipped (the CIM goes on to the next step instead of retrying it for ever)
            return run_index >= 1 or at_run_end or self.active.failed_at_s is not None
        if self.state.mode is CimMode.TURNAROUND:
            return at_run_end or run_index >= self.active.runs
        return False

    def _act(self, d: Decision, ego: EgoState, cim_ego: CimEgo, tracks: Sequence[Any],
             new: bool, done_cps: int, events: list[Event], where: str) -> NavOutput:
        p = self.params
        if d.state.mode is CimMode.TURNAROUND and self._turn_runs:
            if d.kind is BehaviorKind.WAIT:
                return self._turn_hold(d, ego, tracks, events, where)
            if self._hold_run is not None:
                self._hold_run = None
                events.append(Event(ego.t_s, "turn_resume", where,
                                    "turn area clear: the remaining moves go on"))
        if not new and self.active.failed_at_s is not None:
            if ego.t_s - self.active.failed_at_s < self.retry_s:
                if self.active.soft:  # drive on with the current plan
                    return NavOutput(failed=True, signal=d.signal if d.signal
                                     is not TurnSignal.OFF else None)
                return NavOutput(stop_ahead_m=0.0, failed=True)
            new = True  # retry the behaviour that failed
        if d.kind is BehaviorKind.STOP and d.reroute is not None:
            if not new:
                return NavOutput(stop_ahead_m=0.0)
            if self._route_turning:
                done = self._after_route_turn(ego, cim_ego, done_cps, events, where)
                if done is not None:
                    return done
            first = min(done_cps, len(self.checkpoints) - 1)
            out = None
            shape = self._blockage_shape(d.state, tracks)
            for pose in self._reroute_poses(ego, cim_ego):
                out = reroute(self.routes, self.paths, self.checkpoints, first, pose,
                              d.reroute, self.exclusion, blockage=shape)
                if out.success:
                    break
            assert out is not None
            if not out.success or out.plan is None or out.mlr is None:
                self.reroute_failures += 1
                if out.unreachable or self.reroute_failures >= self.max_reroute_failures:
                    return self._unreachable(ego, out, first, events, where)
                return self._fail(ego, out.message, events, where)
            return self._adopt(out, ego, events, where, out.message)
        if d.kind in (BehaviorKind.STOP, BehaviorKind.WAIT):
            self.active.key = (d.kind, None, d.state.mode)
            ahead = d.stop_ahead_m if d.kind is BehaviorKind.STOP else None
            if ahead is None and d.lead_id is not None and d.kind is BehaviorKind.STOP:
                obj = next((o for o in observe(self.mlr, cim_ego, tracks, p, 0.0).objects
                            if o.id == d.lead_id and o.lane == cim_ego.lane), None)
                if obj is not None:
                    ahead = max(obj.s_back_m - p.front_m - 3.0, 0.0)
            return NavOutput(stop_ahead_m=0.0 if ahead is None else ahead, speed_cap_mps=0.0
                             if d.kind is BehaviorKind.WAIT else None, signal=d.signal
                             if d.signal is not TurnSignal.OFF else None)
        if d.kind is BehaviorKind.ABORT_PASS:
            self.active.key = (d.kind, None, d.state.mode)
            return NavOutput(speed_cap_mps=d.speed_cap_mps)
        if d.kind in (BehaviorKind.CHANGE_LANE, BehaviorKind.PASS) and d.lane_change is not None:
            if not new:
                return NavOutput(signal=d.signal, speed_cap_mps=d.speed_cap_mps)
            return self._lane_change_plan(d, ego, cim_ego, tracks, done_cps, events, where)
        if d.kind is BehaviorKind.BACK_UP and d.backup is not None:
            if not new:
                return NavOutput()
            rnd = self.mlr[cim_ego.lane].lane
            lane_path = self.paths.lane_path(rnd)[0] if rnd is not None else None
            res = backup_run(ego, self.vehicle, d.backup.distance_m, d.backup.space_behind_m,
                             lane=lane_path)
            if not res.success:
                return self._fail(ego, res.message, events, where)
            rev = res.runs[0]
            # the car's heading where the reverse run ends (it runs in the direction of travel)
            end = (float(rev.path.x_m[-1]), float(rev.path.y_m[-1]),
                   wrap_angle_rad(float(rev.path.yaw_rad[-1]) + math.pi))
            fwd = self._route_from(end, done_cps)
            plan = DrivePlan((rev,) + (fwd.runs if fwd is not None else ()), self.plan.route)
            self.active = _Active(key=(d.kind, None, d.state.mode), runs=1,
                                  final=fwd is not None)
            return NavOutput(plan=plan, final=fwd is not None)
        if d.kind in (BehaviorKind.U_TURN, BehaviorKind.K_TURN) and d.turnaround is not None:
            if not new:
                return NavOutput(signal=TurnSignal.LEFT)
            gone = self._precheck(d, ego, done_cps, events, where, tracks)
            if gone is not None:
                return gone
            t0 = time.perf_counter()
            # the static objects in and near the turn area are the planner's obstacles (it
            # turns around them: more moves, turning earlier); movers are the CIM's
            # (also along the lane behind the car: it may back up further to turn)
            near = p.turn_area_ahead_m + p.turn_area_behind_m \
                + getattr(self.turnaround, "max_backup_m", 0.0)
            statics = [b for b in _boxes(tracks, ego, near)
                       if b.speed_mps < p.static_speed_mps]
            region, lane = self._turn_region(cim_ego)
            self._verify_region = region
            res = self.turnaround.plan(d.turnaround, ego, statics, region=region, lane=lane)
            self.turnaround_times_s.append(time.perf_counter() - t0)
            if not res.success:
                # the CIM takes the turnaround as done: the reroute from where the car
                # stands follows, and names this when it finds no route
                self._turn_failure = res.message.split("; tried:")[0]
                return self._fail(ego, res.message, events, where)
            self._turn_failure = None
            self.active = _Active(key=(d.kind, None, d.state.mode), runs=len(res.runs),
                                  final=False)
            self._turn_lane = d.turnaround.opposing_lane
            self._turn_runs = res.runs
            self._hold_run = None
            events.append(Event(ego.t_s, "turnaround_plan", where,
                                f"{res.message}, {res.solve_time_s:.2f} s"))
            return NavOutput(plan=DrivePlan(res.runs, self.plan.route), final=False,
                             signal=TurnSignal.LEFT)
        if d.kind in (BehaviorKind.U_TURN, BehaviorKind.K_TURN):
            return NavOutput(signal=TurnSignal.LEFT)
        self.active.key = (d.kind, None, d.state.mode)
        # e.g. waiting for a gap: the signal toward the target lane, and where to stop
        return NavOutput(signal=None if d.signal is TurnSignal.OFF else d.signal,
                         stop_ahead_m=d.stop_ahead_m, speed_cap_mps=d.speed_cap_mps)
