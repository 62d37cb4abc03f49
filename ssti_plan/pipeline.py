"""The node chain of one vehicle, shared by the simulator and the planner API's ``step``:
Advanced Navigation (the CIM through the :class:`~ssti_plan.behaviors.navigator.Navigator`,
when there are objects) -> Basic Mobility -> Vehicle Path -> Vehicle Controller.

:meth:`Pipeline.plan_tick` is the deliberative tick (the CIM, the lead vehicle on the path,
the next stop, a new speed profile and the ACC); :meth:`Pipeline.control_tick` the control
tick (steering and speed commands); :meth:`Pipeline.advance` moves Basic Mobility on after the
vehicle moved (events, the next run). The caller owns perception and the plant.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers import LeadState
from ssti_plan.drive_plan import DrivePlan, DriveRun
from ssti_plan.messages import BehaviorKind, ControlCommand, EgoState, Event, Gear, TurnSignal
from ssti_plan.nodes.basic_mobility import BasicMobility
from ssti_plan.nodes.vehicle_controller import PlanInfo, VehicleController, stopping_distance_m
from ssti_plan.nodes.vehicle_path import turn_signal


@dataclass(frozen=True)
class TickPlan:
    """What one deliberative tick decided: the events, the behaviour (for the trace), the
    lead vehicle (and its id), the controller's plan, the CIM's decision (None without the
    CIM or objects) and the CIM's planning time [s]."""

    events: tuple[Event, ...]
    behavior: str
    lead: LeadState | None
    lead_id: str | None
    info: PlanInfo
    decision: Any = None
    cim_time_s: float = 0.0


def lead_on_path(run: DriveRun | None, s_ego_m: float, front_m: float, width_m: float,
                 objects: Sequence[Any], movers_only: bool = False
                 ) -> tuple[LeadState | None, str | None]:
    """The nearest object on ``run`` ahead of the front bumper whose box reaches within half
    the car's width (plus 0.3 m) of the path; beyond the run's end (the finish, a cusp) along
    the end's tangent. The box's extents across and along the path come from its heading
    (``yaw_rad``; without one it lies along the path): a closure fitted as one 10 m box
    across the road, its centre 2.6 m beside the lane, was no lead and the car drove into it
    (campaign seed 3195). Objects need x_m, y_m, length_m, width_m, vx_mps, vy_mps, id.
    ``movers_only``: static objects are no lead (a turnaround move was planned clear of
    them: a cone 0.2 m beside a move's sweep stopped the car as a lead for good; the safety
    monitor still brakes for a real contact)."""
    if run is None or run.gear is Gear.REVERSE:
        return None, None
    best: LeadState | None = None
    best_id: str | None = None
    end_s = run.path.length_m
    xe, ye, yaw_e, _ = run.path.sample(end_s)
    ce, se = math.cos(yaw_e), math.sin(yaw_e)
    for ob in objects:
        if movers_only and not _is_mover(ob):
            continue
        pr = run.path.project(ob.x_m, ob.y_m, hint_s_m=s_ego_m + 60.0, window_m=80.0)
        s_ob, lat = pr.s_m, pr.lateral_m
        if s_ob >= end_s - 1e-6:
            dx, dy = ob.x_m - xe, ob.y_m - ye
            s_ob, lat = end_s + dx * ce + dy * se, -dx * se + dy * ce
        _, _, yaw, _ = run.path.sample(min(s_ob, end_s))
        rel = getattr(ob, "yaw_rad", None)
        rel = 0.0 if rel is None else float(rel) - yaw
        ca, sa = abs(math.cos(rel)), abs(math.sin(rel))
        half_lat = 0.5 * (ob.length_m * sa + ob.width_m * ca)
        half_lon = 0.5 * (ob.length_m * ca + ob.width_m * sa)
        if s_ob <= s_ego_m or abs(lat) > 0.5 * width_m + half_lat + 0.3:
            continue
        gap = s_ob - (s_ego_m + front_m) - half_lon
        along = ob.vx_mps * math.cos(yaw) + ob.vy_mps * math.sin(yaw)
        if best is None or gap < best.gap_m:
            best = LeadState(gap_m=max(gap, 0.0), speed_mps=max(along, 0.0))
            best_id = str(ob.id)
    return best, best_id


def _is_mover(ob: Any, static_mps: float = 0.5) -> bool:
    """A tracked object classified moving (ground-truth boxes: faster than 0.5 m/s)."""
    moving = getattr(ob, "is_moving", None)
    if moving is not None:
        return bool(moving)
    return math.hypot(ob.vx_mps, ob.vy_mps) > static_mps


class Pipeline:
    """One vehicle's nodes below route management, driving a drive plan."""

    def __init__(self, plan: DrivePlan, controller: VehicleController, front_m: float,
                 width_m: float, navigator: Any = None, at_first: bool = False) -> None:
        self.controller = controller
        self.front_m = front_m
        self.width_m = width_m
        self.navigator = navigator
        self.at_first = at_first  # the mission started on its first checkpoint
        self.mobility = BasicMobility(plan, front_m)
        self.plan = plan
        self.plans: list[DrivePlan] = [plan]  # every plan handed to the controller
        self.reached_before: list[str] = []  # checkpoints reached on plans the CIM replaced
        self.cim_cap: float | None = None
        self.cim_signal: TurnSignal | None = None
        self.worst_cim_s = 0.0
        self.cim_kappa = 0.0
        self.following = False  # the ACC is engaged on a lead (an acc.engaged was emitted)
        self.cim_following = False  # the CIM's last decision was FOLLOW
        self.started = False
        self.unreachable: Any = None  # the Navigator's Unreachable: the mission ends
        self._first_plan_tick = False  # the current deliberative tick is the first
        self._plan_ticks = 0

    def start(self, ego: EgoState) -> None:
        self.controller.start_run(self.mobility.run, ego)
        self.started = True

    @property
    def done(self) -> bool:
        return self.mobility.done

    @property
    def checkpoints_reached(self) -> list[str]:
        return self.reached_before + self.mobility.checkpoints_reached

    @property
    def n_reached(self) -> int:
        return int(self.at_first) + len(self.checkpoints_reached)

    def plan_tick(self, ego: EgoState, objects: Sequence[Any], where: str = "") -> TickPlan:
        """The deliberative tick with the tracked ``objects`` (world frame boxes)."""
        self._first_plan_tick = self._plan_ticks == 0
        self._plan_ticks += 1
        if not self.started:
            self.start(ego)
        events: list[Event] = []
        ctl = self.controller
        cim_stop: float | None = None
        cim_behavior: str | None = None
        decision = None
        cim_t = 0.0
        if self.navigator is not None:
            mob = self.mobility
            at_end = mob.is_last_run and ctl.remaining_m < 1.0 and abs(ego.v_mps) < 0.1
            t0 = time.perf_counter()
            ahead = lead_on_path(ctl.run, ctl.s_m, self.front_m, self.width_m, objects) \
                if objects else (None, None)
            out = self.navigator.tick(ego, objects, mob.run_index, at_end or mob.held,
                                      self.n_reached, lead=ahead, held=mob.held,
                                      run=ctl.run, s_run_m=ctl.s_m)
            if out.unreachable is not None:
                self.unreachable = out.unreachable
            cim_t = out.plan_time_s or (time.perf_counter() - t0)
            self.worst_cim_s = max(self.worst_cim_s, out.plan_time_s)
            events.extend(out.events)
            decision = out.decision
            if out.plan is not None:
                self.reached_before += mob.checkpoints_reached
                self.mobility = BasicMobility(out.plan, self.front_m, final=out.final)
                ctl.start_run(self.mobility.run, ego)
                if self._first_plan_tick:
                    # replaced before the car moved (cut before a route U-turn it cannot
                    # drive): the first plan was never driven, and its curve is not reported
                    # as planned (planned_curvature_ratio)
                    self.plans[0] = out.plan
                else:
                    self.plans.append(out.plan)
                for r_own in out.plan.runs[:out.own_runs]:
                    self.cim_kappa = max(self.cim_kappa,
                                         float(np.abs(r_own.path.kappa_1pm).max()))
                self.plan = out.plan
            elif not out.failed:
                cim_t += self._refine(ego, objects)
            self.cim_cap = out.speed_cap_mps
            self.cim_signal = out.signal
            if out.stop_ahead_m is not None:
                cim_stop = ctl.s_m + out.stop_ahead_m
            if out.behavior not in ("drive_lane", "drive"):
                cim_behavior = out.behavior
        turning = ctl.run is not None and bool(ctl.run.marks_of("turnaround"))
        lead, lead_id = lead_on_path(ctl.run, ctl.s_m, self.front_m, self.width_m, objects,
                                     movers_only=turning) if objects else (None, None)
        stop = self.mobility.stop_target(ctl.s_m)
        stop_s = None if stop is None else stop.s_m
        if cim_stop is not None:
            stop_s = cim_stop if stop_s is None else min(stop_s, cim_stop)
        info = ctl.plan(ego, stop_s, lead, self.cim_cap)
        threat = ctl.monitor(ego, objects)
        if threat is not None:
            events.append(Event(ego.t_s, "safety.stop", where, threat.describe()))
            run = self.mobility.run
            if (run.gear is Gear.REVERSE or run.marks_of("turnaround")) \
                    and self.mobility.cut_short(ctl.s_m + stopping_distance_m(
                        abs(ego.v_mps), ctl.safety.params.brake_mps2)):
                # a back-up or a turnaround move stopped short of something it did not plan
                # for: the move ends there (else, handed back, it crept on into it)
                events.append(Event(ego.t_s, "safety.cut", where,
                                    f"{run.gear} move ended {ctl.remaining_m:.1f} m early"))
        behavior = {"follow": "follow", "stop": "stop", "hold": "stop"}.get(info.mode, "drive")
        if self.mobility.run.gear is Gear.REVERSE:
            behavior = "reverse"
        if cim_behavior is not None:
            behavior = cim_behavior
        if ctl.emergency:
            behavior = "emergency_stop"
        events.extend(self._decision_events(ego.t_s, decision, where))
        events.extend(self._acc_events(ego.t_s, info, lead, lead_id, where))
        return TickPlan(tuple(events), behavior, lead, lead_id, info, decision, cim_t)

    def _refine(self, ego: EgoState, objects: Sequence[Any]) -> float:
        """The receding-horizon tick of a lane change in progress (the Navigator's
        ``refine``): a checked refinement of the current run goes to Basic Mobility and the
        controller. Returns the solve time [s]."""
        refine = getattr(self.navigator, "refine", None)
        if refine is None:
            return 0.0
        ctl = self.controller
        ref = refine(ego, objects, ctl.run, ctl.s_m)
        if ref is None:
            return 0.0
        if ref.run is not None:
            self.mobility.replace_run(ref.run)
            ctl.replace_run(ref.run, ego)
            self.plan = self.mobility.plan
        return ref.solve_time_s

    def _decision_events(self, t_s: float, decision: Any, where: str) -> list[Event]:
        """The CIM's ``follow`` decision event, once each time the CIM starts following (the
        Navigator reports its other decisions itself); the detail is the CIM's reason."""
        cim_follow = decision is not None and decision.kind is BehaviorKind.FOLLOW
        started = cim_follow and not self.cim_following
        self.cim_following = cim_follow
        if not started:
            return []
        lead = f" (lead {decision.lead_id})" if decision.lead_id is not None else ""
        return [Event(t_s, "follow", where, f"{decision.reason}{lead}")]

    def _acc_events(self, t_s: float, info: PlanInfo, lead: LeadState | None,
                    lead_id: str | None, where: str) -> list[Event]:
        """The controller's events: ``acc.engaged`` when the ACC starts capping the speed on a
        lead (its gap, speed and id), ``acc.released`` when it stops (and the new mode)."""
        engaged = info.mode == "follow" and lead is not None
        if engaged == self.following:
            return []
        self.following = engaged
        if engaged:
            assert lead is not None
            return [Event(t_s, "acc.engaged", where,
                          f"gap {lead.gap_m:.1f} m, lead {lead.speed_mps:.1f} m/s ({lead_id})")]
        return [Event(t_s, "acc.released", where, f"mode {info.mode}")]

    def control_tick(self, ego: EgoState, dt_s: float) -> ControlCommand:
        """The control tick: steering and speed commands for the next ``dt_s``."""
        self._first_plan_tick = self._plan_ticks == 0
        self._plan_ticks += 1
        if not self.started:
            self.start(ego)
        sig = self.cim_signal or turn_signal(self.mobility.run, self.controller.s_m)
        return self.controller.control(ego, dt_s, sig)

    def advance(self, t_s: float, ego: EgoState) -> list[Event]:
        """Basic Mobility after the vehicle moved: events, and the next run when one starts."""
        events, new_run = self.mobility.update(t_s, self.controller.s_m, ego.v_mps)
        if new_run:
            self.controller.start_run(self.mobility.run, ego)
        return events
