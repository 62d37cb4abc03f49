"""check_feasibility: a known-feasible arc passes; each kind of defect is caught."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from maneuvers import (
    FORWARD,
    REVERSE,
    Trajectory,
    VehicleParams,
    ViolationKind,
    check_feasibility,
    simulate_cartesian,
)

VEH = VehicleParams()
BIG = (-100.0, -100.0, 100.0, 100.0)


def arc(v: float = 2.0, steer: float | None = None, n: int = 40, dt: float = 0.1) -> Trajectory:
    steer = VEH.max_steer_rad if steer is None else steer
    z = simulate_cartesian([0, 0, 0, v, steer, 0], np.zeros((n, 2)), dt, VEH.wheelbase_m)
    t = np.arange(n + 1) * dt
    return Trajectory(t, z[:, 0], z[:, 1], z[:, 2], z[:, 3], z[:, 4], z[:, 5],
                      np.full(n + 1, FORWARD))


def kinds(vs) -> set[ViolationKind]:
    return {v.kind for v in vs}


def test_arc_at_min_radius_is_feasible() -> None:
    assert check_feasibility(arc(), VEH, BIG) == []


def test_stored_steer_beyond_limit_is_caught_even_if_geometry_is_fine() -> None:
    tr = arc()
    steer = tr.steer_rad.copy()
    steer[5] = VEH.max_steer_rad * 1.1
    bad = Trajectory(tr.t_s, tr.x_m, tr.y_m, tr.yaw_rad, tr.v_mps, steer, tr.accel_mps2, tr.gear)
    assert ViolationKind.STEER in kinds(check_feasibility(bad, VEH, BIG))


def test_path_tighter_than_min_radius_is_caught() -> None:
    # geometry of a 5 m circle while the car claims to steer legally
    tight = VehicleParams(min_turn_radius_m=5.0)
    z = simulate_cartesian([0, 0, 0, 2.0, tight.max_steer_rad, 0], np.zeros((30, 2)), 0.1,
                           tight.wheelbase_m)
    t = np.arange(31) * 0.1
    tr = Trajectory(t, z[:, 0], z[:, 1], z[:, 2], z[:, 3], np.full(31, VEH.max_steer_rad),
                    z[:, 5], np.full(31, FORWARD))
    vs = check_feasibility(tr, VEH, BIG)
    assert ViolationKind.CURVATURE in kinds(vs)
    assert all(v.limit == pytest.approx(1 / 6.0) for v in vs if v.kind is ViolationKind.CURVATURE)


def test_footprint_outside_region_is_caught_between_samples() -> None:
    # straight drive along y = 1: the car's right side is at y = 0.05; a notch in the region
    # lies between two samples (samples every 2 m, notch 0.5 m long)
    n = 10
    t = np.arange(n + 1) * 1.0
    x = 2.0 * np.arange(n + 1)
    tr = Trajectory(t, x, np.full(n + 1, 1.0), np.zeros(n + 1), np.full(n + 1, 2.0),
                    np.zeros(n + 1), np.zeros(n + 1), np.full(n + 1, FORWARD))
    region = shapely.box(-5, 0, 40, 5).difference(shapely.box(10.8, -1, 11.3, 0.2))
    vs = check_feasibility(tr, VEH, region, samples_per_step=8)
    assert ViolationKind.FOOTPRINT in kinds(vs)
    assert check_feasibility(tr, VEH, shapely.box(-5, 0, 40, 5)) == []


def test_direction_change_without_stop_is_caught() -> None:
    t = np.arange(4) * 0.5
    v = np.array([0.5, 0.4, -0.4, -0.5])
    x = np.array([0.0, 0.2, 0.2 - 0.0, -0.2])
    gear = np.array([FORWARD, FORWARD, REVERSE, REVERSE])
    z = np.zeros(4)
    tr = Trajectory(t, x, z, z, v, z, np.array([0.0, -0.2, -0.2, 0.0]), gear)
    assert ViolationKind.DIRECTION_CHANGE in kinds(check_feasibility(tr, VEH, BIG))


def test_limits_and_jumps_are_caught() -> None:
    tr = arc(v=2.0)
    v = tr.v_mps.copy()
    v[10] = 30.0  # speed limit and a speed jump
    yaw = tr.yaw_rad.copy()
    yaw[20] += 0.5  # heading jump
    bad = Trajectory(tr.t_s, tr.x_m, tr.y_m, yaw, v, tr.steer_rad, tr.accel_mps2, tr.gear)
    k = kinds(check_feasibility(bad, VEH, BIG))
    assert {ViolationKind.SPEED, ViolationKind.SPEED_JUMP, ViolationKind.CURVATURE} <= k
    assert ViolationKind.LAT_ACCEL in k  # 30^2 tan(steer_max) / L is far above 2.5


def test_nan_is_reported_not_raised() -> None:
    tr = arc()
    x = tr.x_m.copy()
    x[3] = math.nan
    bad = Trajectory(tr.t_s, x, tr.y_m, tr.yaw_rad, tr.v_mps, tr.steer_rad, tr.accel_mps2, tr.gear)
    vs = check_feasibility(bad, VEH, BIG)
    assert [v.kind for v in vs] == [ViolationKind.NON_FINITE] and vs[0].index == 3


def test_sideways_slip_is_caught() -> None:
    n = 5
    t = np.arange(n + 1) * 1.0
    y = np.array([0.0, 0.0, 0.5, 0.5, 0.5, 0.5])  # a sideways step with yaw 0
    tr = Trajectory(t, np.arange(n + 1) * 1.0, y, np.zeros(n + 1), np.ones(n + 1),
                    np.zeros(n + 1), np.zeros(n + 1), np.full(n + 1, FORWARD))
    assert ViolationKind.NONHOLONOMIC in kinds(check_feasibility(tr, VEH, BIG))


def test_reverse_gear_with_positive_speed_is_caught() -> None:
    tr = arc()
    bad = Trajectory(tr.t_s, tr.x_m, tr.y_m, tr.yaw_rad, tr.v_mps, tr.steer_rad,
                     tr.accel_mps2, np.full(tr.n, REVERSE))
    assert ViolationKind.DIRECTION_CHANGE in kinds(check_feasibility(bad, VEH, BIG))
