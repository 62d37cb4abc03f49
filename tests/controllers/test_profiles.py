"""ruckig speed profiles: limits at every sample, stop-line accuracy, curvature caps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import (
    ProfileKind,
    ProfileLimits,
    ProfileStatus,
    SpeedProfile,
    SpeedProfiler,
    curvature_speed_limit,
    speed_envelope,
)

TOL = 1e-6


def assert_within_limits(prof: SpeedProfile, lim: ProfileLimits, v_max: float, dt: float = 0.01):
    """Every sample respects speed, acceleration and jerk limits, and s, v, a are consistent
    (finite differences of the samples agree with the reported derivatives)."""
    smp = prof.sample(dt)
    assert np.all(np.isfinite(smp.s_m)) and np.all(np.isfinite(smp.v_mps))
    assert np.all(smp.v_mps >= -TOL)
    assert np.all(smp.v_mps <= v_max + TOL)
    assert np.all(smp.a_mps2 <= lim.max_accel_mps2 + TOL)
    assert np.all(smp.a_mps2 >= -lim.max_decel_mps2 - TOL)
    assert np.all(np.abs(smp.j_mps3) <= lim.max_jerk_mps3 + TOL)
    assert np.all(np.diff(smp.s_m) >= -TOL)
    # independent consistency: the sampled position differentiates to the sampled speed
    t = smp.t_s
    if len(t) > 3:
        v_fd = np.diff(smp.s_m) / np.diff(t)
        v_mid = 0.5 * (smp.v_mps[1:] + smp.v_mps[:-1])
        assert np.allclose(v_fd, v_mid, atol=lim.max_accel_mps2 * dt)
        # acceleration is continuous (jerk-limited): no jumps between samples
        assert np.all(np.abs(np.diff(smp.a_mps2)) <= lim.max_jerk_mps3 * np.diff(t) + 1e-6)


# ------------------------------------------------------------------------------ set speed


def test_set_speed_from_rest_matches_the_closed_form() -> None:
    lim = ProfileLimits(max_speed_mps=20.0, max_accel_mps2=1.5, max_jerk_mps3=1.5)
    prof = SpeedProfiler(lim).set_speed(10.0, 0.0)
    # jerk-limited trapezoid (v >= a^2 / j): T = v / a + a / j, distance = v T / 2 by symmetry
    t_ref = 10.0 / 1.5 + 1.5 / 1.5
    assert prof.success and prof.kind is ProfileKind.SET_SPEED
    assert prof.duration_s == pytest.approx(t_ref, rel=1e-9)
    assert prof.final_state.s_m == pytest.approx(10.0 * t_ref / 2.0, rel=1e-9)
    assert prof.final_state.v_mps == pytest.approx(10.0)
    assert_within_limits(prof, lim, 10.0)
    # after the change it cruises on
    later = prof.at_time(t_ref + 2.0)
    assert later.v_mps == pytest.approx(10.0) and later.s_m == pytest.approx(50.0 * t_ref / 10 + 20.0)


def test_set_speed_above_the_limit_is_capped() -> None:
    lim = ProfileLimits(max_speed_mps=12.0)
    prof = SpeedProfiler(lim).set_speed(30.0, 5.0)
    assert prof.final_state.v_mps == pytest.approx(12.0)


def test_at_time_at_distance_and_samples_agree() -> None:
    prof = SpeedProfiler().set_speed(8.0, 2.0, 0.5)
    smp = prof.sample(0.1)
    for t, s, v in zip(smp.t_s[::7], smp.s_m[::7], smp.v_mps[::7], strict=True):
        st_ = prof.at_time(float(t))
        assert st_.s_m == pytest.approx(s, abs=1e-9) and st_.v_mps == pytest.approx(v, abs=1e-9)
        if s > 1e-6:
            back = prof.at_distance(float(s))
            assert back.s_m == pytest.approx(s, abs=1e-6)
            assert back.t_s == pytest.approx(t, abs=1e-5)


# ------------------------------------------------------------------------------ stop


@pytest.mark.parametrize(
    ("v0", "distance"),
    [(0.0, 8.0), (3.0, 8.0), (0.0, 150.0), (3.0, 40.0), (10.0, 40.0), (10.0, 150.0),
     (15.0, 70.0), (15.0, 150.0), (0.0, 0.05)],
)
def test_stop_at_the_line_within_10_cm(v0: float, distance: float) -> None:
    lim = ProfileLimits()
    prof = SpeedProfiler(lim).stop(distance, v0)
    assert prof.status is ProfileStatus.OK, prof.message
    assert abs(prof.final_state.s_m - distance) <= 0.1
    assert prof.final_state.v_mps == pytest.approx(0.0, abs=1e-6)
    assert prof.at_distance(distance).v_mps == pytest.approx(0.0, abs=1e-3)
    assert_within_limits(prof, lim, max(v0, lim.max_speed_mps))


def test_stop_from_above_the_cruise_speed_brakes_down_first() -> None:
    lim = ProfileLimits()
    prof = SpeedProfiler(lim).stop(200.0, 14.0, cruise_speed_mps=8.0)
    assert prof.success
    assert abs(prof.final_state.s_m - 200.0) <= 0.1
    smp = prof.sample(0.05)
    assert smp.v_mps[smp.t_s > 8.0].max() <= 8.0 + 1e-6
    assert_within_limits(prof, lim, 14.0)


def test_line_too_close_reports_overshoot_and_brakes_at_the_limits() -> None:
    lim = ProfileLimits()
    prof = SpeedProfiler(lim).stop(10.0, 14.0)
    assert prof.status is ProfileStatus.STOP_OVERSHOOT and not prof.success
    assert "too close" in prof.message
    # braking at the limits from 14 m/s: jerk ramp then -2.5 m/s^2 (closed form)
    t_ramp = lim.max_decel_mps2 / lim.max_jerk_mps3
    v_ramp = 14.0 - 0.5 * lim.max_decel_mps2 * t_ramp
    s_ramp = 14.0 * t_ramp - lim.max_jerk_mps3 * t_ramp**3 / 6.0
    s_ref = s_ramp + (v_ramp**2 - (0.5 * lim.max_decel_mps2 * t_ramp) ** 2) / (
        2 * lim.max_decel_mps2
    )
    v3 = 0.5 * lim.max_decel_mps2 * t_ramp  # speed when the final jerk-up phase starts
    s_ref += v3 * t_ramp - 0.5 * lim.max_decel_mps2 * t_ramp**2 + lim.max_jerk_mps3 * t_ramp**3 / 6
    assert prof.final_state.s_m == pytest.approx(s_ref, rel=1e-6)
    assert f"{prof.final_state.s_m - 10.0:+.3f}" in prof.message
    assert_within_limits(prof, lim, 14.0)


def test_stop_rejects_bad_input_naming_the_argument() -> None:
    sp = SpeedProfiler()
    with pytest.raises(ValueError, match="distance_m"):
        sp.stop(-1.0, 5.0)
    with pytest.raises(ValueError, match="v0_mps"):
        sp.stop(10.0, float("nan"))
    with pytest.raises(ValueError, match="max_jerk_mps3"):
        ProfileLimits(max_jerk_mps3=0.0)


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 20.0),
    a0=st.floats(-2.0, 1.0),
    distance=st.floats(0.0, 300.0),
    accel=st.floats(0.5, 3.0),
    decel=st.floats(1.0, 5.0),
    jerk=st.floats(0.5, 5.0),
    v_max=st.floats(1.0, 20.0),
)
def test_stop_property_limits_and_line(v0, a0, distance, accel, decel, jerk, v_max) -> None:
    lim = ProfileLimits(
        max_speed_mps=v_max, max_accel_mps2=accel, max_decel_mps2=decel, max_jerk_mps3=jerk
    )
    a0 = min(max(a0, -decel), accel)
    if v0 + a0 * abs(a0) / (2 * jerk) < 0.0:
        a0 = 0.0  # a start that must roll backwards is not a state the car can be in
    prof = SpeedProfiler(lim).stop(distance, v0, a0)
    assert prof.status in (ProfileStatus.OK, ProfileStatus.STOP_OVERSHOOT)
    assert prof.final_state.v_mps == pytest.approx(0.0, abs=1e-6)
    if prof.status is ProfileStatus.OK:
        assert abs(prof.final_state.s_m - distance) <= 0.1
    else:
        assert prof.final_state.s_m > distance + 0.1
    # a positive start acceleration still raises the speed while the jerk takes it away
    v_peak = v0 + max(a0, 0.0) ** 2 / (2 * jerk)
    assert_within_limits(prof, lim, max(v_peak, v_max) + 1e-6, dt=max(prof.duration_s / 400, 1e-3))


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 25.0),
    a0=st.floats(-3.0, 2.0),
    target=st.floats(0.0, 25.0),
    accel=st.floats(0.5, 3.0),
    decel=st.floats(1.0, 5.0),
    jerk=st.floats(0.5, 5.0),
)
def test_set_speed_property_limits_and_target(v0, a0, target, accel, decel, jerk) -> None:
    lim = ProfileLimits(
        max_speed_mps=25.0, max_accel_mps2=accel, max_decel_mps2=decel, max_jerk_mps3=jerk
    )
    a0 = min(max(a0, -decel), accel)
    if v0 + a0 * abs(a0) / (2 * jerk) < 0.0:
        a0 = 0.0  # a start that must roll backwards is not a state the car can be in
    prof = SpeedProfiler(lim).set_speed(target, v0, a0)
    assert prof.success
    assert prof.final_state.v_mps == pytest.approx(target, abs=1e-6)
    assert_within_limits(prof, lim, max(v0 + max(a0, 0.0) ** 2 / (2 * jerk), 25.0) + 1e-6,
                         dt=max(prof.duration_s / 400, 1e-3))


# ------------------------------------------------------------------------------ curves


def _path_with_curves() -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 300.0, 1201)
    k = np.zeros_like(s)
    k[(s > 80.0) & (s < 120.0)] = 1.0 / 20.0  # a 20 m radius bend
    k[(s > 180.0) & (s < 190.0)] = -1.0 / 10.0  # a tight, short one the other way
    k[(s > 200.0) & (s < 260.0)] = 1.0 / 60.0
    return s, k


@pytest.mark.parametrize("v0", [0.0, 8.0, 15.0])
def test_curve_speeds_respect_the_lateral_acceleration_cap(v0: float) -> None:
    lim = ProfileLimits()
    s, k = _path_with_curves()
    prof = SpeedProfiler(lim).curve(s, k, v0)
    assert prof.status is ProfileStatus.OK, prof.message
    assert prof.final_state.s_m == pytest.approx(300.0, abs=1e-6)
    smp = prof.sample(0.02)
    cap = curvature_speed_limit(np.interp(smp.s_m, s, k), lim.max_lat_accel_mps2, lim.max_speed_mps)
    assert np.all(smp.v_mps <= cap + 1e-3)
    # lateral acceleration v^2 |kappa| stays within the limit at every path node too
    v_nodes = np.array([prof.at_distance(float(x)).v_mps for x in s[::10]])
    assert np.all(v_nodes**2 * np.abs(k[::10]) <= lim.max_lat_accel_mps2 + 1e-3)
    assert_within_limits(prof, lim, lim.max_speed_mps)


def test_curve_profile_is_not_needlessly_slow() -> None:
    lim = ProfileLimits()
    s, k = _path_with_curves()
    prof = SpeedProfiler(lim).curve(s, k, 10.0)
    v_cap_bend = math.sqrt(lim.max_lat_accel_mps2 * 20.0)
    # in the middle of the long 20 m bend the speed sits at the cap
    assert prof.at_distance(100.0).v_mps == pytest.approx(v_cap_bend, rel=0.02)
    # and on the straight after the tight bend it gets back up to the speed limit
    assert prof.at_distance(199.0).v_mps > math.sqrt(lim.max_lat_accel_mps2 * 10.0) + 1.0


def test_curve_start_above_the_cap_is_reported() -> None:
    lim = ProfileLimits()
    s = np.linspace(0.0, 50.0, 201)
    k = np.full_like(s, 1.0 / 10.0)  # cap 4.47 m/s from the start
    prof = SpeedProfiler(lim).curve(s, k, 12.0)
    assert prof.status is ProfileStatus.CAP_EXCEEDED
    assert prof.max_cap_excess_mps > 1.0


def test_speed_envelope_satisfies_its_definition() -> None:
    s, k = _path_with_curves()
    cap = curvature_speed_limit(k, 2.0, 15.0)
    env = speed_envelope(s, cap, 5.0, 1.5, 2.5)
    ds = np.diff(s)
    assert np.all(env <= cap + 1e-12)
    assert env[0] == pytest.approx(5.0)
    assert np.all(env[1:] ** 2 <= env[:-1] ** 2 + 2 * 1.5 * ds + 1e-9)
    assert np.all(env[:-1] ** 2 <= env[1:] ** 2 + 2 * 2.5 * ds + 1e-9)
    # maximal: each point is bound by the cap or by one of the two passes
    tight = (
        np.isclose(env, cap)
        | np.isclose(env[1:] ** 2, env[:-1] ** 2 + 2 * 1.5 * ds).tolist() + [False]
    )
    assert np.mean(tight) > 0.5


def test_curve_rejects_bad_arrays() -> None:
    sp = SpeedProfiler()
    with pytest.raises(ValueError, match="strictly increasing"):
        sp.curve(np.array([0.0, 1.0, 1.0]), np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="equal length"):
        sp.curve(np.array([0.0, 1.0]), np.zeros(3), 1.0)


# ------------------------------------------------------------------------------ K-point turns


def test_multi_point_turn_stops_at_every_cusp() -> None:
    lim = ProfileLimits()
    lengths = [6.0, 4.5, 7.0]
    dirs = [1, -1, 1]
    prof = SpeedProfiler(lim).multi_point_turn(lengths, dirs, cruise_speed_mps=3.0)
    assert prof.success and prof.kind is ProfileKind.MULTI_POINT
    assert prof.final_state.s_m == pytest.approx(sum(lengths), abs=0.1)
    cusps = np.cumsum(lengths)[:-1]
    for s_cusp, d_next in zip(cusps, dirs[1:], strict=True):
        t_arrive = prof.time_at_distance(float(s_cusp))
        state = prof.at_time(t_arrive)
        assert state.v_mps == pytest.approx(0.0, abs=1e-6)
        assert abs(state.s_m - s_cusp) <= 0.1
        assert prof.at_time(t_arrive + 0.5).direction == d_next
    smp = prof.sample(0.01)
    assert np.all(smp.v_mps[smp.direction < 0] <= lim.reverse_max_speed_mps + TOL)
    assert_within_limits(prof, lim, 3.0)


def test_multi_point_turn_validates_its_input() -> None:
    sp = SpeedProfiler()
    with pytest.raises(ValueError, match="equally long"):
        sp.multi_point_turn([1.0, 2.0], [1])
    with pytest.raises(ValueError, match=r"directions\[1\]"):
        sp.multi_point_turn([1.0, 2.0], [1, 0])


@settings(max_examples=12, deadline=None)
@given(
    radius=st.floats(8.0, 80.0),
    start=st.floats(20.0, 120.0),
    length=st.floats(5.0, 60.0),
    v0_frac=st.floats(0.0, 1.0),
    lat=st.floats(1.0, 3.0),
)
def test_curve_property_caps_and_limits(radius, start, length, v0_frac, lat) -> None:
    lim = ProfileLimits(max_lat_accel_mps2=lat)
    s = np.linspace(0.0, 200.0, 801)
    k = np.where((s > start) & (s < start + length), 1.0 / radius, 0.0)
    v0 = v0_frac * lim.max_speed_mps
    prof = SpeedProfiler(lim).curve(s, k, v0)
    braking = v0 * v0 / (2 * lim.max_decel_mps2) + v0 * lim.max_decel_mps2 / lim.max_jerk_mps3
    if prof.status is ProfileStatus.CAP_EXCEEDED:
        # only allowed when the bend is inside the stopping distance from the start
        assert start < braking
        return
    assert prof.status is ProfileStatus.OK, prof.message
    smp = prof.sample(0.02)
    cap = curvature_speed_limit(np.interp(smp.s_m, s, k), lat, lim.max_speed_mps)
    assert np.all(smp.v_mps <= cap + 1e-3)
    assert_within_limits(prof, lim, lim.max_speed_mps)


def test_a_line_too_close_for_comfort_is_met_with_the_firm_limits() -> None:
    """2.5 m/s with 2.5 m to the line: the comfortable limits (2.5 m/s^2, 1.5 m/s^3) stop past
    it; the vehicle's firm ones (3.5, 3.0) stop on it, within those limits."""
    comfy = ProfileLimits(max_decel_mps2=2.5, max_jerk_mps3=1.5)
    over = SpeedProfiler(comfy).stop(2.5, 2.5)
    assert over.status is ProfileStatus.STOP_OVERSHOOT
    firm = ProfileLimits(max_decel_mps2=2.5, max_jerk_mps3=1.5, firm_decel_mps2=3.5,
                         firm_jerk_mps3=3.0)
    prof = SpeedProfiler(firm).stop(2.5, 2.5)
    assert prof.status is ProfileStatus.OK and "firm stop" in prof.message
    assert prof.final_state.s_m == pytest.approx(2.5, abs=0.1)
    assert_within_limits(prof, ProfileLimits(max_decel_mps2=3.5, max_jerk_mps3=3.0), 2.5,
                         dt=1e-3)
    # the firm limits are the profiler's only for that stop: the next one is comfortable again
    later = SpeedProfiler(firm)
    later.stop(2.0, 2.5)
    assert_within_limits(later.stop(60.0, 5.0), comfy, comfy.max_speed_mps)


def test_firm_limits_below_the_comfortable_ones_are_refused() -> None:
    with pytest.raises(ValueError, match="firm_decel_mps2"):
        ProfileLimits(max_decel_mps2=2.5, firm_decel_mps2=2.0)
    with pytest.raises(ValueError, match="stop_plan_fraction"):
        ProfileLimits(stop_plan_fraction=0.0)
