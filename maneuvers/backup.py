"""Back-up maneuver: straight reverse by a distance, or until a clearance is reached.

The speed profile is closed-form and jerk-limited: a raised-cosine ramp from rest to the
peak reverse speed, a cruise, and the mirrored ramp to rest. The ramp of duration tau has
peak acceleration v pi / (2 tau) and peak jerk v pi^2 / (2 tau^2); tau is the smallest
value meeting the vehicle's limits, and the peak speed is lowered for short distances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maneuvers.result import ManeuverResult, ManeuverStatus
from maneuvers.trajectory import REVERSE, Trajectory
from maneuvers.vehicle import VehicleParams


@dataclass(frozen=True)
class BackupConfig:
    """dt_s: sample period of the returned trajectory [s]; max_speed_mps: cap on the
    reverse speed (min with the vehicle's) [m/s]."""

    dt_s: float = 0.1
    max_speed_mps: float = 1.5


def _ramp_time(v: float, vehicle: VehicleParams) -> float:
    a = min(vehicle.max_accel_mps2, vehicle.max_decel_mps2)
    return max(v * math.pi / (2.0 * a), math.sqrt(v * math.pi**2 / (2.0 * vehicle.max_jerk_mps3)))


def plan_backup(
    start_xy_yaw: tuple[float, float, float],
    vehicle: VehicleParams | None = None,
    *,
    distance_m: float | None = None,
    gap_ahead_m: float | None = None,
    clearance_m: float | None = None,
    space_behind_m: float | None = None,
    config: BackupConfig | None = None,
) -> ManeuverResult:
    """Reverse straight from rest to rest.

    start_xy_yaw: rear-axle pose (x [m], y [m], yaw [rad]).
    distance_m: how far to reverse [m]; or give ``gap_ahead_m`` (current free distance ahead
        of the front bumper) and ``clearance_m`` (wanted free distance): the vehicle reverses
        by ``clearance_m - gap_ahead_m``.
    space_behind_m: free distance behind the rear bumper [m]; reversing further is infeasible.
    Returns a typed failure (never raises) for bad or infeasible requests.
    """
    vehicle = vehicle or VehicleParams()
    cfg = config or BackupConfig()

    def fail(status: ManeuverStatus, msg: str) -> ManeuverResult:
        return ManeuverResult(status, False, float("nan"), 0, 0.0, None, msg)

    if distance_m is None:
        if gap_ahead_m is None or clearance_m is None:
            return fail(ManeuverStatus.INVALID_INPUT,
                        "give distance_m, or gap_ahead_m and clearance_m")
        distance_m = clearance_m - gap_ahead_m
    values = [*start_xy_yaw, distance_m] + ([space_behind_m] if space_behind_m is not None else [])
    if not all(math.isfinite(float(v)) for v in values):
        return fail(ManeuverStatus.INVALID_INPUT, "non-finite value in the back-up request")
    d = float(distance_m)
    if d <= 0:
        return fail(ManeuverStatus.INVALID_INPUT, f"back-up distance must be > 0, got {d:.3f} m")
    if space_behind_m is not None and d > space_behind_m:
        return fail(ManeuverStatus.INFEASIBLE,
                    f"back-up of {d:.2f} m exceeds the free space behind ({space_behind_m:.2f} m)")
    v_p = min(cfg.max_speed_mps, vehicle.max_reverse_speed_mps)
    # short distances: lower the peak speed until the two ramps fit (ramp distance v tau / 2)
    for _ in range(60):
        if v_p * _ramp_time(v_p, vehicle) <= d:
            break
        v_p *= 0.9
    tau = _ramp_time(v_p, vehicle)
    t_cruise = max(0.0, (d - v_p * tau) / v_p)
    total = 2 * tau + t_cruise
    n = max(2, int(math.ceil(total / cfg.dt_s)) + 1)
    t = np.linspace(0.0, total, n)
    speed = np.where(
        t < tau, 0.5 * v_p * (1 - np.cos(math.pi * t / tau)),
        np.where(t <= tau + t_cruise, v_p,
                 0.5 * v_p * (1 - np.cos(math.pi * (total - t) / tau))))
    accel = np.where(
        t < tau, 0.5 * v_p * math.pi / tau * np.sin(math.pi * t / tau),
        np.where(t <= tau + t_cruise, 0.0,
                 -0.5 * v_p * math.pi / tau * np.sin(math.pi * (total - t) / tau)))
    # exact distance: ramps integrate to v tau / 2 each
    dist = np.where(
        t < tau, 0.5 * v_p * (t - tau / math.pi * np.sin(math.pi * t / tau)),
        np.where(t <= tau + t_cruise, 0.5 * v_p * tau + v_p * (t - tau),
                 d - 0.5 * v_p * ((total - t) - tau / math.pi * np.sin(math.pi * (total - t) / tau))))
    x0, y0, yaw0 = (float(v) for v in start_xy_yaw)
    traj = Trajectory(t, x0 - dist * math.cos(yaw0), y0 - dist * math.sin(yaw0),
                      np.full(n, yaw0), -speed, np.zeros(n), -accel,
                      np.full(n, REVERSE, dtype=int))
    return ManeuverResult(ManeuverStatus.SOLVED, True, float(total), 0, 0.0, traj,
                          f"straight reverse {d:.2f} m at up to {v_p:.2f} m/s")
