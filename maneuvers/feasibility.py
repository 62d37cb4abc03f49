"""Independent verification of a trajectory: geometry, kinematics, limits, footprint.

Used by the tests and by the rest of the system to reject a trajectory before it is
executed. Nothing here trusts the optimiser: curvature is recomputed from the poses, the
stored steering angle is checked against its own limit, and the footprint is tested with
shapely against the drivable region at poses interpolated densely between samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from maneuvers.trajectory import Trajectory
from maneuvers.vehicle import VehicleParams, footprint_corners


class ViolationKind(StrEnum):
    """What a ``Violation`` is about."""

    NON_FINITE = "non_finite"
    STEER = "steer"
    CURVATURE = "curvature"
    POSE_JUMP = "pose_jump"
    NONHOLONOMIC = "nonholonomic"
    SPEED_JUMP = "speed_jump"
    SPEED = "speed"
    ACCEL = "accel"
    JERK = "jerk"
    STEER_RATE = "steer_rate"
    LAT_ACCEL = "lat_accel"
    DIRECTION_CHANGE = "direction_change"
    FOOTPRINT = "footprint"


@dataclass(frozen=True)
class Violation:
    """One failed check at sample ``index`` (the first sample of a segment for segment checks).

    value and limit are in the SI unit of the check (rad, 1/m, m, m/s, m/s^2, m/s^3, rad/s).
    """

    kind: ViolationKind
    index: int
    t_s: float
    value: float
    limit: float
    message: str


@dataclass(frozen=True)
class FeasibilityTolerances:
    """Tolerances of ``check_feasibility`` (numerical slack, not physical margins).

    rel: relative slack on every limit (a solver tolerance of ~1e-6 and RK4 chords).
    steer_rad, speed_mps, accel_mps2: absolute slack on those limits.
    footprint_m: the region is grown by this much before the containment test [m].
    stop_speed_mps: |v| below this counts as standing still (direction changes allowed).
    nonholonomic_ratio: allowed sideways/forward displacement ratio over a segment.
    """

    rel: float = 0.02
    steer_rad: float = 1e-4
    speed_mps: float = 1e-3
    accel_mps2: float = 1e-3
    footprint_m: float = 1e-3
    stop_speed_mps: float = 0.05
    nonholonomic_ratio: float = 0.05


Region = BaseGeometry | tuple[float, float, float, float]


def _as_region(region: Region) -> BaseGeometry:
    if isinstance(region, BaseGeometry):
        return region
    try:
        x_min, y_min, x_max, y_max = (float(v) for v in region)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            "region must be a shapely geometry or a rectangle (x_min, y_min, x_max, y_max)"
        ) from exc
    if not (x_min < x_max and y_min < y_max):
        raise ValueError(f"region rectangle {region!r} is empty")
    return shapely.box(x_min, y_min, x_max, y_max)


def _interpolated_poses(traj: Trajectory, per_step: int) -> tuple[np.ndarray, ...]:
    """Poses at ``per_step`` points per segment (linear in x, y, unwrapped yaw)."""
    n = traj.n
    if n == 1:
        return traj.x_m.copy(), traj.y_m.copy(), traj.yaw_rad.copy(), np.zeros(1, dtype=int)
    frac = np.arange(per_step) / per_step
    i0 = np.repeat(np.arange(n - 1), per_step)
    f = np.tile(frac, n - 1)
    yaw = np.unwrap(traj.yaw_rad)

    def lerp(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a[i0] + f * (a[i0 + 1] - a[i0]), a[-1:]])

    idx = np.concatenate([i0, [n - 1]])
    return lerp(traj.x_m), lerp(traj.y_m), lerp(yaw), idx


def check_feasibility(
    trajectory: Trajectory,
    vehicle: VehicleParams,
    region: Region | None,
    *,
    samples_per_step: int = 8,
    tolerances: FeasibilityTolerances | None = None,
) -> list[Violation]:
    """All constraint violations of ``trajectory`` for ``vehicle`` in ``region``.

    region: the drivable region as a shapely geometry (may have holes for obstacles), or a
        rectangle ``(x_min, y_min, x_max, y_max)`` [m]; None skips the footprint check.
    samples_per_step: footprint poses tested per segment, interpolated between samples.

    Checks: finite values; |steer| <= atan(L / R_min) (the stored angle); path curvature
    |dyaw / ds| <= 1 / R_min from consecutive poses; pose continuity (displacement bounded by
    the speeds, heading change bounded by the curvature limit, motion along the heading);
    speed continuity; speed, acceleration, jerk, steer-rate and lateral-acceleration limits;
    direction changes only at zero speed and gear consistent with the sign of v; every
    footprint corner inside the region. Returns the violations (empty when feasible).
    """
    tol = tolerances or FeasibilityTolerances()
    out: list[Violation] = []
    tr = trajectory
    t = tr.t_s

    def add(kind: ViolationKind, idx: np.ndarray, value: np.ndarray, limit: float, what: str) -> None:
        for i, val in zip(np.atleast_1d(idx), np.atleast_1d(value), strict=True):
            out.append(
                Violation(kind, int(i), float(t[int(i)]), float(val), float(limit),
                          f"{what} at t={t[int(i)]:.3f} s (sample {int(i)}): "
                          f"{float(val):.6g} vs limit {float(limit):.6g}")
            )

    arrays = {
        "t_s": tr.t_s, "x_m": tr.x_m, "y_m": tr.y_m, "yaw_rad": tr.yaw_rad,
        "v_mps": tr.v_mps, "steer_rad": tr.steer_rad, "accel_mps2": tr.accel_mps2,
    }
    bad = np.zeros(tr.n, dtype=bool)
    for arr in arrays.values():
        bad |= ~np.isfinite(arr)
    if np.any(bad):
        idx = np.flatnonzero(bad)
        add(ViolationKind.NON_FINITE, idx, np.full(idx.size, np.nan), 0.0, "non-finite state")
        return out

    r = 1.0 + tol.rel
    # stored steering angle (realises the turn radius limit) and lateral acceleration
    lim = vehicle.max_steer_rad * r + tol.steer_rad
    idx = np.flatnonzero(np.abs(tr.steer_rad) > lim)
    add(ViolationKind.STEER, idx, tr.steer_rad[idx], vehicle.max_steer_rad, "|steer|")
    lat = np.abs(tr.lateral_accel_mps2(vehicle.wheelbase_m))
    lim = vehicle.max_lat_accel_mps2 * r + tol.accel_mps2
    idx = np.flatnonzero(lat > lim)
    add(ViolationKind.LAT_ACCEL, idx, lat[idx], vehicle.max_lat_accel_mps2, "lateral accel")
    # speed and acceleration limits
    idx = np.flatnonzero(tr.v_mps > vehicle.max_speed_mps * r + tol.speed_mps)
    add(ViolationKind.SPEED, idx, tr.v_mps[idx], vehicle.max_speed_mps, "forward speed")
    idx = np.flatnonzero(-tr.v_mps > vehicle.max_reverse_speed_mps * r + tol.speed_mps)
    add(ViolationKind.SPEED, idx, tr.v_mps[idx], -vehicle.max_reverse_speed_mps, "reverse speed")
    idx = np.flatnonzero(tr.accel_mps2 > vehicle.max_accel_mps2 * r + tol.accel_mps2)
    add(ViolationKind.ACCEL, idx, tr.accel_mps2[idx], vehicle.max_accel_mps2, "acceleration")
    idx = np.flatnonzero(-tr.accel_mps2 > vehicle.max_decel_mps2 * r + tol.accel_mps2)
    add(ViolationKind.ACCEL, idx, tr.accel_mps2[idx], -vehicle.max_decel_mps2, "deceleration")
    # gear consistent with the sign of the speed
    idx = np.flatnonzero(tr.v_mps * tr.gear < -tol.stop_speed_mps)
    add(ViolationKind.DIRECTION_CHANGE, idx, tr.v_mps[idx], 0.0, "speed against the gear")

    if tr.n >= 2:
        dt = np.diff(t)
        dx = np.diff(tr.x_m)
        dy = np.diff(tr.y_m)
        ds = np.hypot(dx, dy)
        yaw = np.unwrap(tr.yaw_rad)
        dyaw = np.diff(yaw)
        v0, v1 = tr.v_mps[:-1], tr.v_mps[1:]
        seg = np.arange(tr.n - 1)
        # rates
        rate = np.abs(np.diff(tr.steer_rad)) / dt
        lim = vehicle.max_steer_rate_radps * r + tol.steer_rad
        m = rate > lim
        add(ViolationKind.STEER_RATE, seg[m], rate[m], vehicle.max_steer_rate_radps, "steer rate")
        jerk = np.abs(np.diff(tr.accel_mps2)) / dt
        lim = vehicle.max_jerk_mps3 * r + tol.accel_mps2
        m = jerk > lim
        add(ViolationKind.JERK, seg[m], jerk[m], vehicle.max_jerk_mps3, "jerk")
        # speed continuity: |dv| <= a_max dt
        dv = np.abs(v1 - v0)
        a_lim = max(vehicle.max_accel_mps2, vehicle.max_decel_mps2)
        m = dv > a_lim * dt * r + tol.speed_mps
        add(ViolationKind.SPEED_JUMP, seg[m], dv[m] / dt[m], a_lim, "speed change rate")
        # position continuity: |dp| <= max|v| dt + a dt^2 / 2
        vmax = np.maximum(np.abs(v0), np.abs(v1))
        bound = (vmax * dt + 0.5 * a_lim * dt**2) * r + 1e-3
        m = ds > bound
        add(ViolationKind.POSE_JUMP, seg[m], ds[m], float("nan"), "position jump [m]")
        # heading continuity and curvature: |dyaw| <= ds / R_min
        kmax = vehicle.max_curvature_1pm
        moving = ds > 1e-3
        m = (~moving) & (np.abs(dyaw) > 1e-3)
        add(ViolationKind.POSE_JUMP, seg[m], dyaw[m], 0.0, "heading change while standing [rad]")
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(moving, np.abs(dyaw) / np.maximum(ds, 1e-12), 0.0)
        m = moving & (kappa > kmax * r + 1e-4)
        add(ViolationKind.CURVATURE, seg[m], kappa[m], kmax, "path curvature [1/m]")
        # motion along the heading (no sideways slip): the chord of an arc points along the
        # mean heading, so its sideways component must vanish
        ymid = yaw[:-1] + 0.5 * dyaw
        side = np.abs(-np.sin(ymid) * dx + np.cos(ymid) * dy)
        m = moving & (side > tol.nonholonomic_ratio * ds + 1e-3)
        add(ViolationKind.NONHOLONOMIC, seg[m], side[m], 0.0, "sideways displacement [m]")
        # direction of motion vs sign of speed
        along = np.cos(ymid) * dx + np.sin(ymid) * dy
        vmean = 0.5 * (v0 + v1)
        m = moving & (along * vmean < 0) & (np.abs(vmean) > tol.stop_speed_mps)
        add(ViolationKind.DIRECTION_CHANGE, seg[m], vmean[m], 0.0, "moving against the speed sign")
        # direction changes only at zero speed
        flip = (np.sign(v0) * np.sign(v1) < 0) & (np.minimum(np.abs(v0), np.abs(v1)) > tol.stop_speed_mps)
        add(ViolationKind.DIRECTION_CHANGE, seg[flip], v1[flip], 0.0, "speed sign change without stop")
        gear_change = np.diff(tr.gear) != 0
        at = seg + 1  # the cusp sample
        m = gear_change & (np.abs(tr.v_mps[at]) > tol.stop_speed_mps) & (np.abs(v0) > tol.stop_speed_mps)
        add(ViolationKind.DIRECTION_CHANGE, at[m], tr.v_mps[at][m], 0.0, "gear change while moving")

    if region is not None:
        geom = _as_region(region)
        grown = geom.buffer(tol.footprint_m) if tol.footprint_m > 0 else geom
        xs, ys, yaws, idx = _interpolated_poses(tr, max(1, samples_per_step))
        corners = footprint_corners(xs, ys, yaws, vehicle)
        ring = np.concatenate([corners, corners[:, :1, :]], axis=1)
        polys = shapely.polygons(ring)
        shapely.prepare(grown)
        inside = shapely.covers(grown, polys)
        if not np.all(inside):
            outside = np.flatnonzero(~inside)
            dist = shapely.area(shapely.difference(polys[outside], grown))
            seen: set[int] = set()
            for j, a in zip(outside, dist, strict=True):
                k = int(idx[j])
                if k in seen:
                    continue
                seen.add(k)
                out.append(Violation(
                    ViolationKind.FOOTPRINT, k, float(t[k]), float(a), 0.0,
                    f"footprint leaves the region near t={t[k]:.3f} s (sample {k}): "
                    f"{float(a):.4g} m^2 outside",
                ))
    return out
