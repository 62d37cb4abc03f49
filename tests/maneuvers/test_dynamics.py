"""RK4 discretisation against closed-form kinematics (documented error in docs/maneuvers.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuvers import VehicleParams, simulate_cartesian

VEH = VehicleParams()


def test_straight_line_at_constant_speed_is_exact() -> None:
    # 20 m/s for 2 s is 40 m
    x = simulate_cartesian([0, 0, 0, 20.0, 0, 0], np.zeros((20, 2)), 0.1, VEH.wheelbase_m)
    assert x[-1, 0] == pytest.approx(40.0, abs=1e-12)
    assert np.allclose(x[:, 1], 0.0) and np.allclose(x[:, 3], 20.0)


def _arc_error(dt: float, v: float, duration: float) -> float:
    steer = VEH.max_steer_rad
    n = int(round(duration / dt))
    x = simulate_cartesian([0, 0, 0, v, steer, 0], np.zeros((n, 2)), dt, VEH.wheelbase_m)
    r = VEH.min_turn_radius_m
    t = np.arange(n + 1) * dt
    yaw = v * t / r
    exact = np.column_stack([r * np.sin(yaw), r * (1 - np.cos(yaw))])
    return float(np.max(np.hypot(*(x[:, :2] - exact).T)))


def test_arc_at_min_radius_matches_closed_form() -> None:
    # a full circle at R_min = 6 m and 3 m/s (12.6 s), dt = 0.1 s (the lane-change step)
    err = _arc_error(0.1, 3.0, 2 * math.pi * 6.0 / 3.0)
    assert err < 1e-7  # measured 2.6e-8 m
    # and at the coarsest turnaround interval (0.6 s)
    assert _arc_error(0.6, 3.0, 12.0) < 1e-4  # measured 3.4e-5 m


def test_rk4_is_fourth_order() -> None:
    e1 = _arc_error(0.4, 3.0, 8.0)
    e2 = _arc_error(0.2, 3.0, 8.0)
    assert 12.0 < e1 / e2 < 20.0  # 2^4 = 16 for a fourth-order method


@settings(max_examples=25, deadline=None)
@given(v=st.floats(0.5, 20.0), steer=st.floats(-0.4, 0.4))
def test_heading_rate_is_exact_for_constant_steer(v: float, steer: float) -> None:
    x = simulate_cartesian([0, 0, 0, v, steer, 0], np.zeros((10, 2)), 0.1, VEH.wheelbase_m)
    assert x[-1, 2] == pytest.approx(v * math.tan(steer) / VEH.wheelbase_m * 1.0, rel=1e-9, abs=1e-12)
    assert np.all(np.isfinite(x))
