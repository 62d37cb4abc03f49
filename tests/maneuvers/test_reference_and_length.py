"""Reference spline (curvature against a circle) and the lane-change length rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuvers import (
    LaneChangeComfort,
    ReferencePath,
    VehicleParams,
    lane_change_length,
    quintic_offset,
)
from maneuvers.lane_change_length import QUINTIC_PEAK_ACCEL, QUINTIC_PEAK_JERK

VEH = VehicleParams()


def test_spline_through_circle_waypoints_has_circle_curvature() -> None:
    r = 50.0
    a = np.linspace(0, math.pi / 2, 12)
    ref = ReferencePath.from_waypoints(np.column_stack([r * np.sin(a), r * (1 - np.cos(a))]))
    mid = (ref.s_m > 0.2 * ref.length_m) & (ref.s_m < 0.8 * ref.length_m)
    assert np.allclose(ref.kappa_1pm[mid], 1 / r, rtol=0.01)
    assert ref.length_m == pytest.approx(r * math.pi / 2, rel=1e-3)


def test_straight_reference() -> None:
    ref = ReferencePath.straight(100.0)
    assert ref.length_m == pytest.approx(100.0)
    assert np.all(ref.kappa_1pm == 0.0)
    x, y, yaw = ref.to_cartesian(np.array([10.0]), np.array([2.0]))
    assert (x[0], y[0]) == pytest.approx((10.0, 2.0))


def test_bad_waypoints_name_the_problem() -> None:
    with pytest.raises(ValueError, match="waypoint 1"):
        ReferencePath.from_waypoints(np.array([[0.0, 0.0], [np.nan, 1.0], [2.0, 2.0]]))
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        ReferencePath.from_waypoints(np.zeros((3, 3)))


@settings(max_examples=30, deadline=None)
@given(s=st.floats(5.0, 55.0), d=st.floats(-5.0, 5.0))
def test_project_inverts_to_cartesian(s: float, d: float) -> None:
    a = np.linspace(0, math.pi / 3, 8)
    ref = ReferencePath.from_waypoints(np.column_stack([60 * np.sin(a), 60 * (1 - np.cos(a))]),
                                       spacing_m=0.25)
    x, y, _ = ref.to_cartesian(np.array([s]), np.array([d]))
    s2, d2 = ref.project(float(x[0]), float(y[0]))
    assert s2 == pytest.approx(s, abs=0.05) and d2 == pytest.approx(d, abs=0.02)


def test_quintic_peaks_match_the_closed_form() -> None:
    # independent check by finite differences of the profile in time
    h, T, n = 3.5, 5.0, 20001
    t = np.linspace(0, T, n)
    d = quintic_offset(t, 0.0, T, 0.0, h)
    dt = t[1] - t[0]
    acc = np.gradient(np.gradient(d, dt), dt)
    jerk = np.gradient(acc, dt)
    assert np.max(np.abs(acc)) == pytest.approx(QUINTIC_PEAK_ACCEL * h / T**2, rel=1e-3)
    assert np.max(np.abs(jerk[5:-5])) == pytest.approx(QUINTIC_PEAK_JERK * h / T**3, rel=1e-2)


@settings(max_examples=40, deadline=None)
@given(v=st.floats(1.0, 35.0), dv=st.floats(0.5, 10.0), h=st.floats(2.5, 5.0))
def test_length_grows_with_speed_and_minimal_below_comfortable(v: float, dv: float, h: float) -> None:
    a = lane_change_length(v, h, VEH)
    b = lane_change_length(v + dv, h, VEH)
    # non-decreasing (to rounding: at the low-speed floor v * T and the floor itself differ
    # in the last bit, CI found v = 1.0 vs 1.5 m/s 1 ulp apart); strictly growing above it
    geometric = math.sqrt(QUINTIC_PEAK_ACCEL * h * VEH.min_turn_radius_m)
    assert b.comfortable_m >= a.comfortable_m * (1.0 - 1e-12)
    if a.comfortable_m > geometric + 1e-9:
        assert b.comfortable_m > a.comfortable_m
    assert b.minimal_m >= a.minimal_m * (1.0 - 1e-12)
    assert a.minimal_m <= a.comfortable_m
    # the comfortable duration respects the comfort limits of the quintic
    c = LaneChangeComfort()
    T = a.comfortable_duration_s
    assert QUINTIC_PEAK_ACCEL * h / T**2 <= c.lat_accel_mps2 + 1e-9
    assert QUINTIC_PEAK_JERK * h / T**3 <= c.lat_jerk_mps3 + 1e-9


def test_minimal_length_at_low_speed_is_the_geometric_bound() -> None:
    h = 3.5
    got = lane_change_length(0.5, h, VEH).minimal_m
    assert got == pytest.approx(math.sqrt(QUINTIC_PEAK_ACCEL * h * VEH.min_turn_radius_m))


def test_length_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="speed_mps"):
        lane_change_length(-1.0, 3.5, VEH)
    with pytest.raises(ValueError, match="lateral_offset_m"):
        lane_change_length(10.0, 0.0, VEH)
