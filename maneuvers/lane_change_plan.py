"""One-shot lane change on a straight (or given) road: the CLI's and the tests' entry point.

Builds the scenario (reference centreline, two-lane corridor, optional parked obstacle in
the current lane), solves it once with a cached ``LaneChangePlanner`` whose horizon covers
the whole maneuver, and reports the figures the CIM and the CLI need.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace

import numpy as np
import shapely

from maneuvers.lane_change import LaneChangePlanner
from maneuvers.lane_change_length import LaneChangeLength, lane_change_length
from maneuvers.lane_change_problem import (
    FrenetState,
    LaneChangeConfig,
    LaneChangeRequest,
    Obstacle,
)
from maneuvers.reference import ReferencePath
from maneuvers.result import ManeuverResult, ManeuverStatus
from maneuvers.vehicle import VehicleParams

ONE_SHOT_CONFIG = LaneChangeConfig(horizon_steps=50, dt_s=0.2)
"""Horizon 10 s: covers a comfortable lane change of up to ~8 m offset at any speed."""
OBSTACLE_LENGTH_M = 4.8
OBSTACLE_WIDTH_M = 1.9
SETTLED_M = 0.1
"""The lane change counts as done once |d - target| stays below this [m]."""

_PLANNERS: dict[tuple[VehicleParams, LaneChangeConfig, int | None], LaneChangePlanner] = {}
_PLANNERS_LOCK = threading.Lock()


def planner_for(vehicle: VehicleParams, config: LaneChangeConfig,
                per_thread: bool = False) -> LaneChangePlanner:
    """A cached planner per (vehicle, config): build once, solve many. ``per_thread``: one
    per calling thread as well, for a planner that keeps a drive's warm start (the receding
    NMPC: two service simulations, each in its own thread, must not share one)."""
    key = (vehicle, config, threading.get_ident() if per_thread else None)
    pl = _PLANNERS.get(key)
    if pl is None:
        # one build per key, one build at a time: two threads building CasADi solvers at once
        # (a service's warm-up and a simulation's first lane change) is not safe
        with _PLANNERS_LOCK:
            pl = _PLANNERS.get(key)
            if pl is None:
                pl = LaneChangePlanner(vehicle, config)
                _PLANNERS[key] = pl
    return pl


@dataclass(frozen=True, eq=False)
class LaneChangePlan:
    """A solved (or failed) one-shot lane change.

    result: the solver's ``ManeuverResult`` (trajectory at the rear axle, world frame).
    reference: the reference centreline of the current lane (d = 0).
    corridor: the drivable corridor (current + target lane) as a shapely polygon.
    target_offset_m: lateral offset of the target lane centre (+ left) [m].
    lengths: the comfortable and minimal lengths at this speed.
    length_m / duration_s: distance and time until |d - target| < SETTLED_M for good (nan
        when not solved or not settled).
    max_lat_accel_mps2 / max_lat_jerk_mps3: peaks along the trajectory.
    obstacles: the obstacles the plan avoided (Frenet ellipses).
    """

    result: ManeuverResult
    reference: ReferencePath
    corridor: shapely.Polygon
    target_offset_m: float
    lengths: LaneChangeLength | None
    length_m: float
    duration_s: float
    max_lat_accel_mps2: float
    max_lat_jerk_mps3: float
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def feasible(self) -> bool:
        return self.result.success


def plan_lane_change(
    speed_mps: float,
    lane_width_m: float,
    direction: str,
    *,
    obstacle_s_m: float | None = None,
    vehicle: VehicleParams | None = None,
    config: LaneChangeConfig = ONE_SHOT_CONFIG,
    waypoints: np.ndarray | None = None,
    solver: str | None = None,
) -> LaneChangePlan:
    """Plan a lane change at constant target speed from the centre of the current lane.

    speed_mps: initial and target speed [m/s]. lane_width_m: width of both lanes [m].
    direction: "left" or "right". obstacle_s_m: a parked car (4.8 x 1.9 m) centred in the
    current lane at this arc length ahead of the rear axle [m]; the lateral reference then
    completes before it when possible. waypoints: the current lane's centreline (n x 2, m;
    default: straight along +x). Bad input comes back as INVALID_INPUT, never raised.
    """
    vehicle = vehicle or VehicleParams()
    h = lane_width_m if direction == "left" else -lane_width_m
    horizon_len = speed_mps * config.horizon_steps * config.dt_s + 100.0
    reference = (ReferencePath.straight(max(horizon_len, 50.0)) if waypoints is None
                 else ReferencePath.from_waypoints(waypoints))
    d_lo, d_hi = (-0.5 * lane_width_m, 1.5 * lane_width_m) if h > 0 else (-1.5 * lane_width_m,
                                                                           0.5 * lane_width_m)
    corridor = reference.corridor_polygon(d_lo, d_hi, -vehicle.length_m, reference.length_m)
    nan = float("nan")

    def failed(status: ManeuverStatus, msg: str, lengths=None) -> LaneChangePlan:
        res = ManeuverResult(status, False, nan, 0, 0.0, None, msg)
        return LaneChangePlan(res, reference, corridor, h, lengths, nan, nan, nan, nan)

    if direction not in ("left", "right"):
        return failed(ManeuverStatus.INVALID_INPUT, f"direction must be left or right, got {direction!r}")
    vals = [speed_mps, lane_width_m] + ([obstacle_s_m] if obstacle_s_m is not None else [])
    if not all(math.isfinite(v) for v in vals) or speed_mps <= 0 or lane_width_m <= 0:
        return failed(ManeuverStatus.INVALID_INPUT, "speed and lane width must be finite and > 0")
    if speed_mps > vehicle.max_speed_mps:
        return failed(ManeuverStatus.INVALID_INPUT,
                      f"speed {speed_mps} m/s exceeds the vehicle's max_speed_mps {vehicle.max_speed_mps}")
    lengths = lane_change_length(speed_mps, h, vehicle, config.comfort)
    length = lengths.comfortable_m
    obstacles: tuple[Obstacle, ...] = ()
    if obstacle_s_m is not None:
        obs = Obstacle.from_box(obstacle_s_m, 0.0, OBSTACLE_LENGTH_M, OBSTACLE_WIDTH_M)
        obstacles = (obs,)
        # finish the lateral move before the obstacle's ellipse (front of the car included)
        room = obstacle_s_m - obs.semi_s_m - vehicle.front_length_m - config.obstacle_margin_m
        length = float(np.clip(room, lengths.minimal_m, length))
    # one cold solve of a known obstacle count: only that formulation and its cold solver
    # are built (a planner with every slot count and warm solvers took 2.5-4 s to build for
    # a 10-30 ms solve; this one ~0.4 s)
    one_shot = replace(config, max_obstacles=len(obstacles), count_variants=False,
                       obstacle_free_variant=False, prebuild_warm=False)
    planner = planner_for(vehicle, one_shot)
    planner.reset()
    request = LaneChangeRequest(
        state=FrenetState(0.0, 0.0, 0.0, speed_mps),
        target_offset_m=h, target_speed_mps=speed_mps,
        corridor_min_m=d_lo, corridor_max_m=d_hi, obstacles=obstacles,
        start_s_m=0.0, start_offset_m=0.0, length_m=length,
    )
    res = planner.solve(reference, request, solver=solver, warm_start=False)
    if not res.success or res.frenet_states is None or res.trajectory is None:
        return LaneChangePlan(res, reference, corridor, h, lengths, nan, nan, nan, nan, obstacles)
    z = res.frenet_states
    err = np.abs(z[:, 1] - h)
    unsettled = np.flatnonzero(err >= SETTLED_M)
    k = 0 if unsettled.size == 0 else int(unsettled[-1]) + 1
    if k >= z.shape[0]:
        length_m = duration_s = nan
    else:
        length_m = float(z[k, 0] - z[0, 0])
        duration_s = float(k * config.dt_s)
    tr = res.trajectory
    lat = tr.lateral_accel_mps2(vehicle.wheelbase_m)
    jerk = np.abs(np.diff(lat)) / np.diff(tr.t_s)
    return LaneChangePlan(res, reference, corridor, h, lengths, length_m, duration_s,
                          float(np.max(np.abs(lat))), float(np.max(jerk)) if jerk.size else 0.0,
                          obstacles)
