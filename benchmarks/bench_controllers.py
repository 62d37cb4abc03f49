"""Benchmarks of the controllers package: the ACC QP tick and speed-profile computation.

``acc_qp``: warm OSQP ticks (N = 30, dt = 0.1 s) of the ACC in closed loop with a double
integrator, one sample per tick, the whole ``AccController.step`` timed (Python glue, bound
updates, solve, result). The lead weaves (20 +- 3 m/s), brakes to 8 m/s at -3 m/s^2, speeds
up again, cuts out (no lead: cruise mode) and a new one cuts in at a short gap, so no tick
is a trivial re-solve. Baseline ``acc_qp_cold``: the same scenario with every solve cold.
The record's extra fields also give the per-tick thread CPU time (median and p99), which
excludes preemption: on a shared machine the wall-clock p99 measures the neighbours.
``speed_profile``: one stop-line profile (ruckig position interface + glue), a different
start speed and distance per sample. Baseline ``speed_profile_trapezoid``: the closed-form,
not jerk-limited trapezoid stop in pure Python (what the glue alone costs).
``speed_profile_set_speed``: one set-speed change (velocity interface).
``speed_profile_curve``: one curvature-limited profile along a 300 m path with three bends.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from benchmarks.harness import Case
from controllers import (
    AccController,
    AccParams,
    AccSource,
    AccStatus,
    LeadState,
    ProfileLimits,
    ProfileStatus,
    SpeedProfiler,
    curvature_speed_limit,
)

_stats: dict[str, dict[str, Any]] = {}


def _lead_speed(t: float) -> tuple[float, float] | None:
    """Lead speed and acceleration at time t, None while there is no lead."""
    if t < 30.0:
        return 20.0 + 3.0 * math.sin(0.3 * t), 0.9 * math.cos(0.3 * t)
    if t < 34.0:
        return max(20.0 + 3.0 * math.sin(9.0) - 3.0 * (t - 30.0), 8.0), -3.0
    if t < 50.0:
        return 8.0 + min(1.0 * (t - 34.0), 10.0), 1.0 if t < 44.0 else 0.0
    if t < 60.0:
        return None
    return 15.0, 0.0


def _acc_loop(n: int, warm: bool, name: str) -> list[float]:
    params = AccParams(warm_start=warm)
    ctrl = AccController(params)
    dt = params.dt_s
    x, v, a = 0.0, 20.0, 0.0
    xl, vl = 45.0, 20.0
    had_lead = True
    times: list[float] = []
    cpu: list[float] = []  # thread CPU time: excludes preemption by other processes
    iters: list[int] = []
    sources: dict[str, int] = {}
    not_solved = 0
    min_gap = math.inf
    for k in range(n):
        t = (k * dt) % 80.0
        lead_now = _lead_speed(t)
        if lead_now is not None and not had_lead:
            xl, vl = x + 25.0, lead_now[0]  # a cut-in at a short gap
        had_lead = lead_now is not None
        lead = None
        if lead_now is not None:
            vl, al = lead_now
            lead = LeadState(xl - x, vl, al)
            min_gap = min(min_gap, xl - x)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        res = ctrl.step(v, a, 25.0, lead)
        times.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        iters.append(res.iterations)
        sources[res.source.value] = sources.get(res.source.value, 0) + 1
        not_solved += res.status is not AccStatus.SOLVED
        a = res.accel_cmd_mps2
        x += v * dt + 0.5 * a * dt * dt
        v = max(v + a * dt, 0.0)
        xl += vl * dt
    _stats[name] = {
        "horizon_steps": params.horizon_steps,
        "mean_iterations": float(np.mean(iters)),
        "median_iterations": float(np.median(iters)),
        "max_iterations": int(max(iters)),
        "p99_iterations": float(np.percentile(iters, 99)),
        "thread_cpu_median_s": float(np.median(cpu)),
        "thread_cpu_p99_s": float(np.percentile(cpu, 99)),
        "not_solved": not_solved,
        "sources": sources,
        "min_gap_m": min_gap,
        "warm": warm,
    }
    return times


def _check_acc() -> None:
    """Before timing: the gap converges behind a constant-speed lead, and a -8 m/s^2 stop of
    the lead from 25 m/s ends without collision (with the emergency layer reported)."""
    p = AccParams()
    for lead_accel in (0.0, -8.0):
        ctrl = AccController(p)
        x, v, a = 0.0, 25.0, 0.0
        xl, vl = p.desired_gap_m(25.0) + 20.0, 25.0
        emergency = False
        min_gap = math.inf
        for k in range(500):
            al = lead_accel if (k * p.dt_s > 2.0 and vl > 0.0) else 0.0
            res = ctrl.step(v, a, 30.0, LeadState(xl - x, vl, al))
            emergency |= res.source is AccSource.EMERGENCY
            a = res.accel_cmd_mps2
            x += v * p.dt_s + 0.5 * a * p.dt_s**2
            v = max(v + a * p.dt_s, 0.0)
            vl_n = max(vl + al * p.dt_s, 0.0)
            xl += 0.5 * (vl + vl_n) * p.dt_s
            vl = vl_n
            min_gap = min(min_gap, xl - x)
        assert min_gap > 0.5, f"ACC collision in check (lead accel {lead_accel})"
        if lead_accel == 0.0:
            desired = p.desired_gap_m(25.0)
            assert abs((xl - x) - desired) < 0.05 * desired, "ACC gap did not converge"
        else:
            assert emergency, "emergency layer not reported for a -8 m/s^2 lead stop"


# ------------------------------------------------------------------ speed profiles

_LIMITS = ProfileLimits(max_speed_mps=15.0)
_profiler = SpeedProfiler(_LIMITS)
_rng = np.random.default_rng(7)
_STOPS = [
    (float(v0), float(v0 * v0 / 2.0 + 10.0 + d))
    for v0, d in zip(_rng.uniform(0.0, 15.0, 4096), _rng.uniform(0.0, 150.0, 4096), strict=True)
]


def _stop_loop(n: int) -> list[float]:
    times = []
    for i in range(n):
        v0, d = _STOPS[i % len(_STOPS)]
        t0 = time.perf_counter()
        _profiler.stop(d, v0)
        times.append(time.perf_counter() - t0)
    return times


def _set_speed_loop(n: int) -> list[float]:
    times = []
    for i in range(n):
        v0, d = _STOPS[i % len(_STOPS)]
        t0 = time.perf_counter()
        _profiler.set_speed(d % 15.0, v0)
        times.append(time.perf_counter() - t0)
    return times


def _trapezoid_stop(distance: float, v0: float, v_max: float, acc: float, dec: float) -> float:
    """Closed-form, infinite-jerk stop: accelerate to the peak, cruise, brake. Returns the
    duration [s] (the reference the jerk-limited profile is compared with)."""
    d_acc_full = (v_max * v_max - v0 * v0) / (2.0 * acc)
    d_dec_full = v_max * v_max / (2.0 * dec)
    if d_acc_full + d_dec_full <= distance:
        cruise = (distance - d_acc_full - d_dec_full) / v_max
        return (v_max - v0) / acc + cruise + v_max / dec
    v_peak = math.sqrt((2.0 * acc * dec * distance + dec * v0 * v0) / (acc + dec))
    return (v_peak - v0) / acc + v_peak / dec


def _trapezoid_loop(n: int) -> list[float]:
    lim = _LIMITS
    times = []
    for i in range(n):
        v0, d = _STOPS[i % len(_STOPS)]
        t0 = time.perf_counter()
        _trapezoid_stop(d, v0, lim.max_speed_mps, lim.max_accel_mps2, lim.max_decel_mps2)
        times.append(time.perf_counter() - t0)
    return times


def _check_set_speed() -> None:
    """Before timing: every benchmarked set-speed change ends at its target speed."""
    for v0, d in _STOPS[:500]:
        prof = _profiler.set_speed(d % 15.0, v0)
        assert prof.success
        assert abs(prof.final_state.v_mps - d % 15.0) < 1e-6


def _check_stops() -> None:
    """Before timing: every benchmarked stop ends within 0.1 m of its line, at rest, and is
    never faster than the infinite-jerk trapezoid (a lower bound on the duration)."""
    lim = _LIMITS
    for v0, d in _STOPS[:500]:
        prof = _profiler.stop(d, v0)
        assert prof.status is ProfileStatus.OK, prof.message
        assert abs(prof.final_state.s_m - d) <= 0.1
        assert abs(prof.final_state.v_mps) < 1e-6
        t_ref = _trapezoid_stop(d, v0, lim.max_speed_mps, lim.max_accel_mps2, lim.max_decel_mps2)
        assert prof.duration_s >= t_ref - 1e-6


_CURVE_S = np.linspace(0.0, 300.0, 1201)
_CURVE_K = np.zeros_like(_CURVE_S)
_CURVE_K[(_CURVE_S > 80.0) & (_CURVE_S < 120.0)] = 1.0 / 20.0
_CURVE_K[(_CURVE_S > 180.0) & (_CURVE_S < 190.0)] = -1.0 / 10.0
_CURVE_K[(_CURVE_S > 200.0) & (_CURVE_S < 260.0)] = 1.0 / 60.0


def _curve() -> None:
    _profiler.curve(_CURVE_S, _CURVE_K, 10.0)


def _check_curve() -> None:
    prof = _profiler.curve(_CURVE_S, _CURVE_K, 10.0)
    assert prof.status is ProfileStatus.OK, prof.message
    smp = prof.sample(0.02)
    cap = curvature_speed_limit(
        np.interp(smp.s_m, _CURVE_S, _CURVE_K), _LIMITS.max_lat_accel_mps2, _LIMITS.max_speed_mps
    )
    assert np.all(smp.v_mps <= cap + 1e-3)


def cases(quick: bool) -> list[Case]:
    return [
        Case(
            name="acc_qp_cold",
            measure=lambda n: _acc_loop(n, warm=False, name="acc_qp_cold"),
            repeats=800,
            quick_repeats=50,
            extra=lambda: _stats.get("acc_qp_cold", {}),
            goal_s=100e-6,
            description="ACC tick, every OSQP solve cold (baseline of acc_qp)",
        ),
        Case(
            name="acc_qp",
            measure=lambda n: _acc_loop(n, warm=True, name="acc_qp"),
            baseline="acc_qp_cold",
            repeats=800,
            quick_repeats=50,
            check=_check_acc,
            extra=lambda: _stats.get("acc_qp", {}),
            goal_s=100e-6,
            description="ACC tick incl. glue, warm OSQP (N=30); goal median 100 us, p99 500 us",
        ),
        Case(
            name="speed_profile_trapezoid",
            measure=_trapezoid_loop,
            repeats=2000,
            quick_repeats=50,
            description="closed-form infinite-jerk stop (baseline of speed_profile)",
        ),
        Case(
            name="speed_profile",
            measure=_stop_loop,
            baseline="speed_profile_trapezoid",
            repeats=2000,
            quick_repeats=50,
            check=_check_stops,
            goal_s=20e-6,
            description="one jerk-limited stop-line profile (ruckig + glue); goal 20 us",
        ),
        Case(
            name="speed_profile_set_speed",
            measure=_set_speed_loop,
            baseline="speed_profile_trapezoid",
            check=_check_set_speed,
            repeats=2000,
            quick_repeats=50,
            goal_s=20e-6,
            description="one set-speed change profile (ruckig velocity interface + glue)",
        ),
        Case(
            name="speed_profile_curve",
            fn=_curve,
            repeats=10,
            quick_repeats=1,
            check=_check_curve,
            description="curvature-capped profile along a 300 m path (governor, ~300 ruckig steps)",
        ),
    ]
