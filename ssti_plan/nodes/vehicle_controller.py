"""Vehicle Controller: steering and speed commands for one drive run, with ACC.

Two rates, as in the paper's hierarchy:

* :meth:`VehicleController.plan` (the deliberative rate, default 10 Hz) builds a jerk-limited
  ruckig speed profile from the current speed and acceleration: towards a stop
  (position interface, exact to 0.1 m) when a stop target is within braking range, else
  towards the speed the braking envelope of the caps ahead allows (the run's per-sample caps:
  speed limits and curves); and runs one ACC (OSQP) tick when there is a lead vehicle.
* :meth:`VehicleController.control` (the control rate, default 50 Hz) tracks the run with the
  LQR steering controller and the profile's speed and acceleration with the feed-forward + PI
  speed controller; with a lead, the command is the smaller of the two accelerations.

A stop target is a rear-axle station; the caller turns "front bumper 0.5 m before the line"
into it. Nothing here decides *when* to stop or go: that is Basic Mobility's job.

Under both sits the :class:`~ssti_plan.nodes.safety_monitor.SafetyMonitor` (when given):
:meth:`VehicleController.monitor` runs it at the deliberative rate with the current
perception, and while it is engaged :meth:`VehicleController.control` brakes at its
emergency deceleration whatever the profile and the ACC say (source ``"emergency"``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers import (
    AccController,
    AccParams,
    LeadState,
    ProfileLimits,
    SpeedController,
    SpeedControllerParams,
    SpeedProfiler,
    SteeringController,
    SteeringParams,
    speed_envelope,
)
from ssti_plan.drive_plan import DriveRun
from ssti_plan.messages import ControlCommand, EgoState, Gear, TurnSignal
from ssti_plan.nodes.safety_monitor import SafetyMonitor, Threat
from ssti_plan.nodes.vehicle_path import track_path


@dataclass(frozen=True)
class ControllerParams:
    """lookahead_s: the set speed is the envelope this far ahead [s];
    horizon_min_m: the shortest stretch of caps looked at [m];
    stop_range_factor: a stop is planned once it is within this factor of the comfortable
    braking distance (plus ``stop_range_margin_m``);
    standstill_mps: below this the car counts as stopped [m/s];
    resync_speed_error_mps: a new profile starts from the old profile's state while the car
    tracks it within this [m/s], else from the measured state;
    hold_decel_mps2: brake command while holding at a stop [m/s^2];
    accel_preview_s: the acceleration feed-forward is the profile's this far ahead, so that
    the powertrain's lag (a first-order lag of about this time constant) realises the
    profile's acceleration on time instead of late; 0 disables it [s];
    pre_steer_max_s: a start from rest waits at most this long with the brake held for the
    wheels to reach the path's steering angle (``SteeringCommand.steer_settled`` and the
    measured angle within ``SteeringParams.steer_settle_tol_rad``); 0 disables it [s]. A
    turnaround move that set off with the previous move's lock tracked its full-lock arc
    0.4 m outside (the rate-limited wheels took 1.2 s, 1 m of travel, to come round)."""

    lookahead_s: float = 1.0
    horizon_min_m: float = 40.0
    stop_range_factor: float = 1.6
    stop_range_margin_m: float = 8.0
    standstill_mps: float = 0.05
    hold_decel_mps2: float = 2.0
    resync_speed_error_mps: float = 1.0
    accel_preview_s: float = 0.25
    pre_steer_max_s: float = 3.0


@dataclass(frozen=True)
class PlanInfo:
    """What one planning tick decided (for the log): the profile kind, the target speed or
    stop distance, and the ACC outcome."""

    mode: str  # "cruise", "stop", "hold", "follow"
    target_mps: float
    stop_distance_m: float | None
    acc_source: str | None = None
    acc_status: str | None = None
    acc_solve_time_s: float = 0.0


class VehicleController:
    """Drives one :class:`DriveRun` at a time."""

    def __init__(self, limits: ProfileLimits, steering: SteeringParams,
                 speed: SpeedControllerParams | None = None, acc: AccParams | None = None,
                 params: ControllerParams | None = None,
                 safety: SafetyMonitor | None = None) -> None:
        self.limits = limits
        self.safety = safety
        self.params = params or ControllerParams()
        self.profiler = SpeedProfiler(limits)  # one ruckig instance for every profile
        self.acc = AccController(acc or AccParams())  # OSQP set up once
        self.speed = SpeedController(speed or SpeedControllerParams())
        self.steering_params = steering
        self.run: DriveRun | None = None
        self.steer: SteeringController | None = None
        self.s_m = 0.0
        self._profile = None
        self._t_profile = 0.0
        self._acc_cmd: float | None = None
        self.lateral_error_m = 0.0
        self.last_plan: PlanInfo | None = None
        self._pre_steer_since: float | None = None

    def start_run(self, run: DriveRun, ego: EgoState) -> None:
        self.run = run
        self.steer = SteeringController(track_path(run), self.steering_params)
        self.steer.reset(steer_rad=ego.steer_rad)
        self.speed.reset()
        self.acc.reset()
        self.s_m = run.path.project(ego.x_m, ego.y_m).s_m
        self._profile = None
        self._acc_cmd = None
        self._pre_steer_since = None

    def replace_run(self, run: DriveRun, ego: EgoState) -> None:
        """The current run's geometry refined (the receding lane change): the new path is
        tracked from the car on, the speed profile, its PI and the ACC carry on (the caps
        change with the next plan tick; resetting them every tick would restart the profile
        from the measured state ten times a second)."""
        if self.run is None or run.gear is not self.run.gear:
            raise ValueError("replace_run: no run, or a run in another gear (use start_run)")
        self.run = run
        self.s_m = run.path.project(ego.x_m, ego.y_m, hint_s_m=self.s_m, window_m=40.0).s_m
        self.steer = SteeringController(track_path(run), self.steering_params)
        self.steer.reset(steer_rad=ego.steer_rad, s_hint_m=self.s_m)

    @property
    def gear(self) -> Gear:
        return Gear.DRIVE if self.run is None else self.run.gear

    def plan(self, ego: EgoState, stop_at_s_m: float | None, lead: LeadState | None,
             speed_cap_mps: float | None = None) -> PlanInfo:
        """One deliberative tick: a new speed profile (and an ACC solve with a lead)."""
        run = self.run
        if run is None:
            raise RuntimeError("VehicleController.plan before start_run")
        p = self.params
        v_meas = v0 = abs(ego.v_mps)
        a_meas = a0 = float(np.clip(ego.accel_mps2, -self.limits.max_decel_mps2 * 2,
                           self.limits.max_accel_mps2 * 2))
        if v0 <= p.standstill_mps:
            a0 = max(a0, 0.0)  # a standing car's brake pressure is not a deceleration
        if self._profile is not None:
            # replan from the reference, not the measurement (ruckig's online use): the
            # measured acceleration lags the command, and restarting from it each tick makes
            # the jerk limit carry the car past its target; the PI absorbs the difference
            ref = self._profile.at_time(max(ego.t_s - self._t_profile, 0.0))
            if abs(ref.v_mps - v0) <= p.resync_speed_error_mps:
                v0, a0 = max(ref.v_mps, 0.0), ref.a_mps2
        s = self.s_m
        brake_m = v0 * v0 / (2.0 * self.limits.max_decel_mps2)
        horizon = max(p.horizon_min_m, 3.0 * brake_m + v0 * p.lookahead_s * 2)
        i0 = run.path.index_at(s)
        i1 = max(run.path.index_at(s + horizon), i0 + 1)
        ss = run.path.s_m[i0:i1 + 1]
        caps = run.v_cap_mps[i0:i1 + 1].copy()
        if speed_cap_mps is not None:
            caps = np.minimum(caps, speed_cap_mps)
        d_stop = None
        if stop_at_s_m is not None:
            d_stop = max(stop_at_s_m - s, 0.0)
            caps[ss >= stop_at_s_m] = 0.0
        if len(ss) >= 2 and ss[-1] > ss[0]:
            env = speed_envelope(ss, caps, None, self.limits.max_accel_mps2,
                                 self.limits.max_decel_mps2)
        else:
            env = caps
        ahead = float(np.interp(s + max(v0, 1.0) * p.lookahead_s, ss, env)) if len(ss) > 1 \
            else float(env[0])
        target = float(min(env[0], ahead))
        direction = 1 if run.gear is not Gear.REVERSE else -1
        if d_stop is not None and d_stop <= p.stop_range_factor * brake_m + p.stop_range_margin_m:
            if d_stop <= self.limits.stop_tolerance_m and v0 <= p.standstill_mps:
                mode = "hold"
                self._profile = None
            else:
                mode = "stop"
                cruise = float(max(np.max(env[ss <= stop_at_s_m]) if np.any(ss <= stop_at_s_m)
                                   else 0.5, 0.5))
                self._profile = self.profiler.stop(d_stop, v0, a0, cruise_speed_mps=cruise,
                                                   direction=direction)
        else:
            mode = "cruise"
            self._profile = self.profiler.set_speed(target, v0, a0)
        self._t_profile = ego.t_s
        info_src = info_status = None
        solve_t = 0.0
        self._acc_cmd = None
        if lead is not None and direction > 0:
            res = self.acc.step(v_meas, a_meas, max(target, 0.0), lead)
            self._acc_cmd = res.accel_cmd_mps2
            info_src, info_status = res.source.value, res.status.value
            solve_t = res.solve_time_s
            mode = "follow" if mode == "cruise" else mode
        self.last_plan = PlanInfo(mode, target, d_stop, info_src, info_status, solve_t)
        return self.last_plan

    def monitor(self, ego: EgoState, objects: Sequence[Any]) -> Threat | None:
        """The safety monitor's deliberative tick on the current run with ``objects`` (the
        current perception); the threat on the tick it engages, else None."""
        if self.safety is None:
            return None
        return self.safety.update(self.run, self.s_m, ego, objects)

    @property
    def emergency(self) -> bool:
        """The safety monitor holds the car."""
        return self.safety is not None and self.safety.engaged

    def control(self, ego: EgoState, dt_s: float, signal: TurnSignal = TurnSignal.OFF
                ) -> ControlCommand:
        """One control tick."""
        if self.run is None or self.steer is None:
            raise RuntimeError("VehicleController.control before start_run")
        if self.emergency:
            assert self.safety is not None
            sc = self.steer.step(ego.x_m, ego.y_m, ego.yaw_rad, ego.v_mps, dt_s)
            self.s_m = sc.s_m
            self.lateral_error_m = sc.lateral_error_m
            self._profile = None  # the next plan starts from the measured state
            self.speed.reset()
            return ControlCommand(sc.steer_rad, -self.safety.params.brake_mps2, ego.gear,
                                  signal, "emergency")
        if ego.gear is not self.run.gear and abs(ego.v_mps) > self.params.standstill_mps:
            # a new run in the other gear (a back-up handed over while the car still creeps):
            # brake to a standstill in the current gear first; never shift while moving
            return ControlCommand(ego.steer_rad, -self.params.hold_decel_mps2, ego.gear,
                                  signal, "shift_wait")
        direction = 1 if self.run.gear is not Gear.REVERSE else -1
        sc = self.steer.step(ego.x_m, ego.y_m, ego.yaw_rad, ego.v_mps, dt_s)
        self.s_m = sc.s_m
        self.lateral_error_m = sc.lateral_error_m
        v = abs(ego.v_mps)
        p = self.params
        if v <= p.standstill_mps and self._profile is not None and p.pre_steer_max_s > 0.0:
            tol = self.steering_params.steer_settle_tol_rad
            settled = sc.steer_settled and abs(ego.steer_rad - sc.steer_rad) <= tol
            if self._pre_steer_since is None:
                self._pre_steer_since = ego.t_s
            if not settled and ego.t_s - self._pre_steer_since < p.pre_steer_max_s:
                # turn the wheels at standstill first: the profile waits at its start
                self._t_profile = ego.t_s
                self.speed.reset()
                return ControlCommand(sc.steer_rad, -p.hold_decel_mps2, self.run.gear,
                                      signal, "pre_steer")
        elif v > p.standstill_mps:
            self._pre_steer_since = None
        if self._profile is None:
            accel = -self.params.hold_decel_mps2
            source = "hold"
        else:
            tau = max(ego.t_s - self._t_profile, 0.0)
            ref = self._profile.at_time(tau)
            a_ff = ref.a_mps2 if self.params.accel_preview_s <= 0.0 else \
                self._profile.at_time(tau + self.params.accel_preview_s).a_mps2
            cmd = self.speed.step(ref.v_mps, a_ff, v, dt_s)
            accel = cmd.accel_cmd_mps2
            stopping = self.last_plan is not None and self.last_plan.mode == "stop"
            if stopping and tau >= self._profile.duration_s and v <= self.params.standstill_mps:
                accel = -self.params.hold_decel_mps2  # arrived: hold the brake
            source = "track"
        if self._acc_cmd is not None and self._acc_cmd < accel:
            accel = self._acc_cmd
            source = "acc"
        del direction
        return ControlCommand(sc.steer_rad, float(accel), self.run.gear, signal, source)

    @property
    def remaining_m(self) -> float:
        return 0.0 if self.run is None else self.run.path.length_m - self.s_m


def front_offset_m(length_m: float, rear_overhang_m: float) -> float:
    """Rear axle to front bumper [m]."""
    return length_m - rear_overhang_m


def stopping_distance_m(v_mps: float, decel_mps2: float) -> float:
    return v_mps * v_mps / (2.0 * decel_mps2) if decel_mps2 > 0 else math.inf
