"""The Vehicle Controller's safety monitor: an emergency stop whatever the planner says.

At every deliberative tick the monitor predicts the car along its current run at its current
speed (the run's end is where the car stops) and every perceived object at constant velocity,
over ``horizon_s``, and checks the two with python-fcl (:class:`~ssti_plan.collision.
CollisionChecker`, no inflation). For the first predicted contact it computes the
deceleration that stopping short of it needs: the closing speed ``v_rel`` (the car's speed
minus the object's speed along the car's path, for an object moving the same way) over the
gap the two close before the contact, less the safety margin,
``a_req = v_rel^2 / (2 max(v_rel t_contact - margin - v_rel lag_s, 0.01))`` (the brakes
take ``lag_s`` to build up). When ``a_req`` exceeds
``trigger_decel_mps2`` -- more than the planner's braking can give, so the planner has not
reacted in time -- the monitor takes over: the controller commands ``brake_mps2`` in the
current gear until the car stands, holds it ``hold_s``, and hands back.

A planner that brakes for what it sees never triggers it: stopping at deceleration ``a`` to
a standstill ``m`` short of an obstacle keeps ``a_req < a``. Oncoming objects count only when
they are already on the car's path (head-on, where braking still lowers the impact); a car
passing in the opposing lane on a curve would otherwise be predicted across the path by its
constant velocity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssti_plan.collision import CollisionChecker, PredictedObstacle, Trajectory, VehicleDims
from ssti_plan.drive_plan import DriveRun
from ssti_plan.messages import EgoState, Gear


@dataclass(frozen=True)
class SafetyParams:
    """enabled: the monitor runs; horizon_s: how far ahead it predicts [s]; dt_s: the
    prediction's time step [s]; margin_m: the gap kept at the stop (``collision.
    safety_margin_m``) [m]; trigger_decel_mps2: it intervenes when stopping before the first
    predicted contact needs more than this [m/s^2]; brake_mps2: the emergency brake
    [m/s^2]; hold_s: it holds the car this long at a standstill before handing back [s];
    standstill_mps: below this the car stands [m/s]; oncoming_mps: an object whose speed
    along the car's path is below minus this is oncoming [m/s]; range_extra_m: objects
    further than the car travels over the horizon plus this are ignored [m]; lag_s: how long
    the brakes take to build up (the actuator's lag and one tick): the car covers its
    closing speed times this before braking takes hold [s]."""

    enabled: bool = True
    horizon_s: float = 3.0
    dt_s: float = 0.1
    margin_m: float = 0.3
    trigger_decel_mps2: float = 5.0
    brake_mps2: float = 8.0
    hold_s: float = 0.5
    standstill_mps: float = 0.05
    oncoming_mps: float = 0.5
    range_extra_m: float = 15.0
    lag_s: float = 0.3

    def __post_init__(self) -> None:
        for name in ("horizon_s", "dt_s", "trigger_decel_mps2", "brake_mps2"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"SafetyParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("margin_m", "hold_s", "standstill_mps", "oncoming_mps", "range_extra_m",
                     "lag_s"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"SafetyParams.{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class Threat:
    """The first predicted contact: with which object, after how long [s] (the time to
    collision), how far along the run the car gets until then [m], the closing speed [m/s],
    and the deceleration that stopping short of it needs [m/s^2]."""

    object_id: str
    ttc_s: float
    distance_m: float
    closing_mps: float
    required_decel_mps2: float

    def describe(self) -> str:
        return (f"{self.object_id}: contact in {self.ttc_s:.2f} s, {self.distance_m:.1f} m, "
                f"closing {self.closing_mps:.1f} m/s, needs {self.required_decel_mps2:.1f} "
                "m/s2")


class SafetyMonitor:
    """The emergency-stop layer under the planner (one per controller)."""

    def __init__(self, dims: VehicleDims, params: SafetyParams | None = None) -> None:
        self.dims = dims
        self.params = params or SafetyParams()
        self._checker = CollisionChecker(dims, safety_margin_m=0.0)
        n = int(math.ceil(self.params.horizon_s / self.params.dt_s)) + 1
        self._times = np.arange(n) * self.params.dt_s
        self.engaged = False
        self.interventions = 0
        self.last_threat: Threat | None = None
        self._stood_since: float | None = None

    def threat(self, run: DriveRun | None, s_m: float, ego: EgoState,
               objects: Sequence[Any]) -> Threat | None:
        """The first contact predicted on ``run`` from station ``s_m`` at the ego's speed."""
        p = self.params
        v = abs(ego.v_mps)
        if run is None or not objects or v <= p.standstill_mps or run.gear is Gear.PARK:
            return None
        path = run.path
        reach = v * p.horizon_s
        s_end = min(s_m + reach, path.length_m)
        if s_end <= s_m + 1e-3:
            return None
        t = self._times
        s = np.minimum(s_m + v * t, s_end)
        moving = s < s_end - 1e-9
        k_end = int(np.argmin(moving)) if not moving.all() else len(t) - 1
        t = t[:k_end + 1]
        s = s[:k_end + 1]
        xs = np.interp(s, path.s_m, path.x_m)
        ys = np.interp(s, path.s_m, path.y_m)
        yaws = np.interp(s, path.s_m, path.yaw_rad)
        heading = yaws if run.gear is not Gear.REVERSE else yaws + math.pi
        ego_traj = Trajectory(t + ego.t_s, xs, ys, heading)
        near_r = reach + p.range_extra_m + self.dims.max_corner_radius_m
        preds: list[PredictedObstacle] = []
        along: dict[str, float] = {}
        for ob in objects:
            if math.hypot(ob.x_m - ego.x_m, ob.y_m - ego.y_m) > near_r:
                continue
            pr = path.project(ob.x_m, ob.y_m, hint_s_m=s_m, window_m=reach + 30.0)
            yaw_p = pr.heading_error_rad  # the path's heading there
            vx, vy = float(ob.vx_mps), float(ob.vy_mps)
            if getattr(ob, "is_moving", True) is False:
                vx = vy = 0.0  # a track not (yet) classified moving: its velocity is noise
            v_along = vx * math.cos(yaw_p) + vy * math.sin(yaw_p)
            if v_along < -p.oncoming_mps:
                half = 0.5 * (self.dims.width_m + max(ob.width_m, ob.length_m))
                if pr.s_m < s_m or abs(pr.lateral_m) > half:
                    continue  # oncoming, not on the path now
                v_along = 0.0  # head-on: only the car's own braking helps
            box_yaw = float(getattr(ob, "yaw_rad", 0.0) or 0.0)
            oid = str(ob.id)
            along[oid] = max(v_along, 0.0)
            preds.append(PredictedObstacle(
                oid, float(ob.length_m), float(ob.width_m),
                ob.x_m + vx * t, ob.y_m + vy * t,
                np.full(t.shape, box_yaw)))
        fc = self._first_contact(ego_traj, preds)
        if fc is None:
            return None
        contact_t, oid = fc
        tc = max(contact_t - ego.t_s, 0.0)
        closing = max(v - along.get(oid, 0.0), 0.0)
        if closing <= 0.0:
            return None
        gap = closing * tc - p.margin_m - closing * p.lag_s
        a_req = closing * closing / (2.0 * max(gap, 0.01))
        dist = float(np.interp(tc, t, s)) - s_m
        return Threat(oid, tc, dist, closing, a_req)

    def _first_contact(self, traj: Trajectory, preds: list[PredictedObstacle]
                       ) -> tuple[float, str] | None:
        """The first real contact (time, object id) of ``traj`` with ``preds``. An object the
        car already touches is left out (braking cannot undo it, and backing away from it
        must not be braked); a contact only the checker's conservative swept box of a mover
        makes is looked for again from the next sample on."""
        k0 = 0
        n = traj.n
        for _ in range(2 * n + len(preds)):
            if not preds or n - k0 < 2:
                return None
            sl = slice(k0, n)
            sub = Trajectory(traj.t_s[sl], traj.x_m[sl], traj.y_m[sl], traj.yaw_rad[sl])
            cut = [PredictedObstacle(pr.id, pr.length_m, pr.width_m, pr.x_m[sl], pr.y_m[sl],
                                     pr.yaw_rad[sl]) for pr in preds]
            self._checker.set_obstacles((), cut, sub.t_s)
            fc = self._checker.check(sub).first_contact
            if fc is None:
                return None
            t_k = float(sub.t_s[fc.interval_index])
            if fc.time_s <= t_k and fc.between_samples:
                k0 += fc.interval_index + 1  # only the sweep touches: look further on
                continue
            if k0 == 0 and fc.interval_index == 0 and fc.time_s <= t_k \
                    and not fc.between_samples:
                preds = [pr for pr in preds if pr.id != fc.obstacle_id]  # touching now
                continue
            return fc.time_s, fc.obstacle_id
        return None

    def update(self, run: DriveRun | None, s_m: float, ego: EgoState,
               objects: Sequence[Any]) -> Threat | None:
        """One deliberative tick: engage on a threat the planner's braking cannot meet;
        release after ``hold_s`` at a standstill. Returns the threat that engaged it (on the
        tick it engages), else None."""
        p = self.params
        if not p.enabled:
            return None
        if self.engaged:
            if abs(ego.v_mps) <= p.standstill_mps:
                if self._stood_since is None:
                    self._stood_since = ego.t_s
                if ego.t_s - self._stood_since >= p.hold_s:
                    self.engaged = False
                    self._stood_since = None
            else:
                self._stood_since = None
            return None
        th = self.threat(run, s_m, ego, objects)
        if th is not None and th.required_decel_mps2 > p.trigger_decel_mps2:
            self.engaged = True
            self.interventions += 1
            self.last_threat = th
            self._stood_since = None
            return th
        return None

    def reset(self) -> None:
        self.engaged = False
        self._stood_since = None
