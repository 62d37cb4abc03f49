"""ACC (OSQP linear MPC) in closed loop with a double-integrator plant."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from controllers import (
    AccController,
    AccMode,
    AccParams,
    AccResult,
    AccSource,
    AccStatus,
    LeadState,
    braking_jerk_limit_mps3,
    required_decel_mps2,
)
from controllers._osqp import QpSolver


@dataclass
class Run:
    """Closed-loop log, one row per tick."""

    t_s: np.ndarray
    gap_m: np.ndarray
    ego_v_mps: np.ndarray
    lead_v_mps: np.ndarray
    cmd_mps2: np.ndarray
    results: list[AccResult]


def simulate(
    params: AccParams,
    *,
    ego_v0: float,
    lead_v0: float | None,
    gap0: float | None,
    lead_accel: float = 0.0,
    brake_at_s: float = 2.0,
    set_speed: float = 30.0,
    duration_s: float = 40.0,
    controller: AccController | None = None,
    lag_s: float = 0.0,
) -> Run:
    """Ego: exact double integrator driven by the command (held over dt); the lead brakes with
    ``lead_accel`` from ``brake_at_s`` until it stops. ``lead_v0 = None``: no lead.
    ``lag_s > 0``: the acceleration follows the command with that first-order lag instead
    (integrated in 10 sub-steps; the measured acceleration is the actuator's)."""
    ctrl = controller if controller is not None else AccController(params)
    dt = params.dt_s
    x, v, a = 0.0, ego_v0, 0.0
    xl = gap0 if gap0 is not None else 0.0
    vl = lead_v0 if lead_v0 is not None else 0.0
    rows = []
    results = []
    for k in range(int(round(duration_s / dt))):
        t = k * dt
        al = lead_accel if (t >= brake_at_s and vl > 0.0) else 0.0
        lead = LeadState(xl - x, vl, al) if lead_v0 is not None else None
        res = ctrl.step(v, a, set_speed, lead)
        results.append(res)
        if lag_s > 0.0:
            h = dt / 10
            for _ in range(10):
                a += (res.accel_cmd_mps2 - a) * h / lag_s
                a_move = 0.0 if (v <= 0.0 and a < 0.0) else a
                x += v * h + 0.5 * a_move * h * h
                v = max(v + a_move * h, 0.0)
        else:
            a = res.accel_cmd_mps2
            # the ego stops, it does not roll backwards
            t_move = dt if a >= 0.0 or v + a * dt >= 0.0 else v / -a
            x += v * t_move + 0.5 * a * t_move * t_move
            v = max(v + a * dt, 0.0)
        vl_next = max(vl + al * dt, 0.0)
        t_l = dt if al >= 0.0 or vl + al * dt >= 0.0 else vl / -al
        xl += vl * t_l + 0.5 * al * t_l * t_l
        rows.append((t, lead.gap_m if lead else np.inf, v, vl, res.accel_cmd_mps2))
        vl = vl_next
    arr = np.array(rows)
    return Run(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], arr[:, 4], results)


def command_jerk_ok(run: Run, params: AccParams) -> np.ndarray:
    """Per tick: is the command's change within the jerk limits (speed-dependent braking)?"""
    dt = params.dt_s
    cmd = np.concatenate(([0.0], run.cmd_mps2))
    jerk = np.diff(cmd) / dt
    v_before = np.concatenate(([run.ego_v_mps[0]], run.ego_v_mps[:-1]))
    lim_down = braking_jerk_limit_mps3(params, v_before)
    return (jerk >= -lim_down - 1e-6) & (jerk <= params.jerk_max_mps3 + 1e-6)


# ---------------------------------------------------------------------------------- params


def test_time_gap_outside_iso_range_is_rejected_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"time_gap_s = 0\.5 .*\[0\.8, 2\.2\]"):
        AccParams(time_gap_s=0.5)
    with pytest.raises(ValueError, match="time_gap_s"):
        AccParams(time_gap_s=2.5)
    assert AccParams(time_gap_s=0.8).time_gap_s == 0.8
    assert AccParams(time_gap_s=2.2).time_gap_s == 2.2


def test_other_invalid_params_name_the_field() -> None:
    with pytest.raises(ValueError, match="accel_min_mps2"):
        AccParams(accel_min_mps2=0.5)
    with pytest.raises(ValueError, match="horizon_steps"):
        AccParams(horizon_steps=1)
    with pytest.raises(ValueError, match="emergency_decel_mps2"):
        AccParams(emergency_decel_mps2=2.0)
    with pytest.raises(ValueError, match="safe_time_gap_s"):
        AccParams(safe_time_gap_s=-0.5)


def test_braking_jerk_limit_is_speed_dependent() -> None:
    p = AccParams()
    assert braking_jerk_limit_mps3(p, 0.0) == pytest.approx(5.0)
    assert braking_jerk_limit_mps3(p, 10.0) == pytest.approx(3.75)
    assert braking_jerk_limit_mps3(p, 20.0) == pytest.approx(2.5)
    assert braking_jerk_limit_mps3(p, 35.0) == pytest.approx(2.5)


def _min_gap_under_constant_decel(v: float, lead: LeadState, b: float) -> float:
    """Independent reference: smallest gap when the ego brakes at b (fine time stepping)."""
    dt = 1e-3
    gap, ve, vl = lead.gap_m, v, lead.speed_mps
    best = gap
    for _ in range(200000):
        if ve <= 0.0 and (vl <= 0.0 or lead.accel_mps2 >= 0.0):
            break
        ve_n = max(ve - b * dt, 0.0)
        vl_n = max(vl + min(lead.accel_mps2, 0.0) * dt, 0.0)
        gap += 0.5 * (vl + vl_n) * dt - 0.5 * (ve + ve_n) * dt
        ve, vl = ve_n, vl_n
        best = min(best, gap)
        if ve <= vl and lead.accel_mps2 >= 0.0:
            break
    return best


@pytest.mark.parametrize(
    ("v", "lead"),
    [
        (25.0, LeadState(30.0, 15.0, 0.0)),
        (25.0, LeadState(50.0, 25.0, -8.0)),
        (20.0, LeadState(20.0, 20.0, -3.0)),
        (15.0, LeadState(60.0, 0.0, 0.0)),
        (30.0, LeadState(40.0, 10.0, -2.0)),
    ],
)
def test_required_decel_matches_a_brute_force_reference(v: float, lead: LeadState) -> None:
    margin = 1.0
    b = required_decel_mps2(v, lead, margin)
    # with b the minimum gap is the margin; a bit less braking undercuts it
    assert _min_gap_under_constant_decel(v, lead, b) == pytest.approx(margin, abs=0.05)
    assert _min_gap_under_constant_decel(v, lead, 0.9 * b) < margin


def test_required_decel_is_zero_when_opening_and_inf_when_already_too_close() -> None:
    assert required_decel_mps2(10.0, LeadState(30.0, 20.0, 0.0), 1.0) == 0.0
    assert required_decel_mps2(10.0, LeadState(0.5, 5.0, 0.0), 1.0) == math.inf


# ---------------------------------------------------------------------------------- following


@pytest.mark.parametrize("time_gap_s", [0.8, 1.8, 2.2])
@pytest.mark.parametrize(("lead_v", "gap0"), [(20.0, 70.0), (10.0, 12.0)])
def test_constant_speed_lead_gap_converges_to_d0_plus_h_v(
    time_gap_s: float, lead_v: float, gap0: float
) -> None:
    p = AccParams(time_gap_s=time_gap_s)
    run = simulate(p, ego_v0=lead_v, lead_v0=lead_v, gap0=gap0, duration_s=60.0)
    desired = p.standstill_gap_m + time_gap_s * lead_v
    tail = run.t_s >= 40.0
    assert np.all(np.abs(run.gap_m[tail] - desired) <= 0.05 * desired)
    assert np.all(np.abs(run.ego_v_mps[tail] - lead_v) <= 0.05 * lead_v)
    assert all(r.status.success for r in run.results)
    assert np.all(run.cmd_mps2 >= p.accel_min_mps2 - 1e-9)
    assert np.all(run.cmd_mps2 <= p.accel_max_mps2 + 1e-9)
    assert np.all(command_jerk_ok(run, p))


@pytest.mark.parametrize("lead_accel", [-3.0, -6.0, -8.0])
def test_lead_braking_from_25_mps_no_collision_limits_or_emergency_reported(
    lead_accel: float,
) -> None:
    p = AccParams()
    v0 = 25.0
    run = simulate(
        p, ego_v0=v0, lead_v0=v0, gap0=p.desired_gap_m(v0), lead_accel=lead_accel, duration_s=25.0
    )
    assert run.gap_m.min() > 0.5, "collision"
    assert run.ego_v_mps[-1] < 0.05 and run.lead_v_mps[-1] == 0.0
    sources = [r.source for r in run.results]
    emergency = np.array([s is AccSource.EMERGENCY for s in sources])
    # comfort limits hold on every tick the emergency layer did not own (nor just released)
    prev_emergency = np.concatenate(([False], emergency[:-1]))
    prev_cmd = np.concatenate(([0.0], run.cmd_mps2[:-1]))
    normal = ~emergency & ~prev_emergency & (prev_cmd >= p.accel_min_mps2 - 1e-9)
    assert np.all(run.cmd_mps2[normal] >= p.accel_min_mps2 - 1e-9)
    assert np.all(run.cmd_mps2 <= p.accel_max_mps2 + 1e-9)
    assert np.all(command_jerk_ok(run, p)[~emergency & ~prev_emergency])
    assert np.all(run.cmd_mps2 >= -p.emergency_decel_mps2 - 1e-9)
    assert all(r.status.success for r in run.results)
    if lead_accel <= -6.0:
        # the comfort limit cannot absorb this: the emergency layer must act and say so
        assert emergency.any()
        hard = run.cmd_mps2 < p.accel_min_mps2 - 1e-9
        assert np.all(emergency[hard] | prev_emergency[hard])
    else:
        assert not emergency.any()


def test_cut_in_at_short_gap_brakes_within_limits_and_recovers_the_gap() -> None:
    p = AccParams()
    run = simulate(p, ego_v0=20.0, lead_v0=18.0, gap0=10.0, duration_s=60.0)
    assert run.gap_m.min() > 5.0
    assert run.cmd_mps2.min() >= p.accel_min_mps2 - 1e-9
    assert run.cmd_mps2[:10].max() < 0.0, "must brake at once"
    assert all(r.status.success for r in run.results)
    desired = p.desired_gap_m(18.0)
    assert abs(run.gap_m[-1] - desired) <= 0.05 * desired
    # the safe gap is a soft constraint: the slack reports the violation at the cut-in
    assert run.results[0].max_slack_m > 0.0
    assert run.results[-1].max_slack_m == pytest.approx(0.0, abs=1e-2)


@pytest.mark.parametrize(("v0", "v_set"), [(10.0, 25.0), (25.0, 15.0), (0.0, 12.0)])
def test_set_speed_reached_without_lead(v0: float, v_set: float) -> None:
    p = AccParams()
    run = simulate(p, ego_v0=v0, lead_v0=None, gap0=None, set_speed=v_set, duration_s=40.0)
    assert abs(run.ego_v_mps[-1] - v_set) < 0.1
    overshoot = (run.ego_v_mps - v_set).max() if v_set > v0 else (v_set - run.ego_v_mps).max()
    assert overshoot < 0.3
    assert all(r.source is AccSource.CRUISE and r.mode is AccMode.CRUISE for r in run.results)
    assert np.all(run.cmd_mps2 >= p.accel_min_mps2 - 1e-9)
    assert np.all(run.cmd_mps2 <= p.accel_max_mps2 + 1e-9)
    assert np.all(command_jerk_ok(run, p))


def test_far_lead_is_ignored_and_p_values_change_only_with_the_mode(monkeypatch) -> None:
    calls = []
    original = QpSolver.update_P_values

    def counting(self, values):
        calls.append(values.copy())
        return original(self, values)

    monkeypatch.setattr(QpSolver, "update_P_values", counting)
    p = AccParams()
    ctrl = AccController(p)
    far = ctrl.step(20.0, 0.0, 25.0, LeadState(p.far_gap_m + 50.0, 10.0))
    assert far.mode is AccMode.CRUISE and far.source is AccSource.CRUISE
    for _ in range(5):
        ctrl.step(20.0, 0.0, 25.0, None)
    assert len(calls) == 1  # follow -> cruise once
    for _ in range(5):
        r = ctrl.step(20.0, 0.0, 25.0, LeadState(40.0, 18.0))
        assert r.mode is AccMode.FOLLOW
    assert len(calls) == 2  # and back once


def test_result_carries_the_plan() -> None:
    p = AccParams()
    r = AccController(p).step(20.0, 0.0, 25.0, LeadState(40.0, 18.0))
    n1 = p.horizon_steps + 1
    assert r.success
    assert r.predicted_gap_m.shape == (n1,) and r.predicted_gap_m[0] == 40.0
    # OSQP meets the equality rows and bounds to its tolerance (eps_abs, relative to |Ax|); the
    # command is the first planned acceleration clamped to the exact jerk/acceleration bounds
    assert r.predicted_speed_mps.shape == (n1,)
    assert r.predicted_speed_mps[0] == pytest.approx(20.0, abs=0.05)
    assert r.predicted_accel_mps2[1] == pytest.approx(r.accel_cmd_mps2, abs=p.eps_abs)
    assert r.iterations > 0 and r.solve_time_s > 0.0


def test_steady_cruise_at_set_speed_commands_zero() -> None:
    r = AccController().step(20.0, 0.0, 20.0, None)
    assert r.accel_cmd_mps2 == pytest.approx(0.0, abs=1e-3)


# ---------------------------------------------------------------------------------- failures


@pytest.mark.parametrize(
    ("args", "lead"),
    [
        ((float("nan"), 0.0, 20.0), None),
        ((20.0, 0.0, 20.0), LeadState(float("nan"), 18.0)),
        ((20.0, float("inf"), 20.0), LeadState(30.0, 18.0)),
    ],
)
def test_nonfinite_input_gives_fallback_braking_and_next_tick_recovers(args, lead) -> None:
    p = AccParams()
    ctrl = AccController(p)
    ctrl.step(20.0, 0.0, 20.0, LeadState(40.0, 20.0))
    bad = ctrl.step(*args, lead)
    assert bad.status is AccStatus.INVALID_INPUT and not bad.success
    assert bad.source is AccSource.FALLBACK
    assert -p.fallback_decel_mps2 - 1e-9 <= bad.accel_cmd_mps2 < 0.0
    good = ctrl.step(20.0, bad.accel_cmd_mps2, 20.0, LeadState(40.0, 20.0))
    assert good.status is AccStatus.SOLVED and good.source is AccSource.QP


def test_iteration_cap_gives_fallback_and_next_tick_recovers() -> None:
    p = AccParams()
    ctrl = AccController(p)
    lead = LeadState(12.0, 15.0, 0.0)  # a cut-in: the QP needs many iterations
    capped = ctrl.step(20.0, 0.0, 25.0, lead, max_iter=1)
    assert capped.status is AccStatus.MAX_ITER_REACHED
    assert capped.source is AccSource.FALLBACK
    assert capped.accel_cmd_mps2 < 0.0
    assert capped.iterations == 1
    recovered = ctrl.step(20.0, capped.accel_cmd_mps2, 25.0, lead)
    assert recovered.status is AccStatus.SOLVED
    reference = AccController(p).step(20.0, capped.accel_cmd_mps2, 25.0, lead)
    assert recovered.accel_cmd_mps2 == pytest.approx(reference.accel_cmd_mps2, abs=0.05)


def test_fallback_still_applies_the_emergency_layer() -> None:
    p = AccParams()
    ctrl = AccController(p)
    lead = LeadState(40.0, 0.0, 0.0)  # a stopped car 40 m ahead at 20 m/s: needs ~5.1 m/s^2
    r = ctrl.step(20.0, 0.0, 25.0, lead, max_iter=1)
    assert r.status is AccStatus.MAX_ITER_REACHED
    assert r.source is AccSource.EMERGENCY
    b = required_decel_mps2(20.0, lead, p.emergency_margin_m)
    assert b > -p.accel_min_mps2
    assert -p.emergency_decel_mps2 <= r.accel_cmd_mps2 <= -b


def test_warm_start_uses_fewer_iterations_than_cold() -> None:
    warm_p = AccParams()
    cold_p = AccParams(warm_start=False)
    kwargs = dict(ego_v0=25.0, lead_v0=25.0, gap0=40.0, lead_accel=-3.0, duration_s=20.0)
    warm = simulate(warm_p, **kwargs)
    cold = simulate(cold_p, **kwargs)
    it_warm = np.array([r.iterations for r in warm.results])
    it_cold = np.array([r.iterations for r in cold.results])
    # same problems solved (same commands to tolerance), far fewer iterations warm
    assert np.allclose(warm.cmd_mps2, cold.cmd_mps2, atol=0.05)
    assert it_warm.sum() < 0.7 * it_cold.sum()
    assert np.median(it_warm) < np.median(it_cold)


@settings(max_examples=40, deadline=None)
@given(
    v=st.floats(0.0, 40.0),
    a=st.floats(-8.0, 3.0),
    v_set=st.floats(0.0, 40.0),
    has_lead=st.booleans(),
    gap=st.floats(0.0, 150.0),
    vl=st.floats(0.0, 40.0),
    al=st.floats(-9.0, 2.0),
)
def test_any_finite_state_gives_a_finite_bounded_reported_command(
    v, a, v_set, has_lead, gap, vl, al
) -> None:
    p = AccParams()
    lead = LeadState(gap, vl, al) if has_lead else None
    r = AccController(p).step(v, a, v_set, lead)
    assert math.isfinite(r.accel_cmd_mps2)
    assert -p.emergency_decel_mps2 - 1e-9 <= r.accel_cmd_mps2 <= max(p.accel_max_mps2, a) + 1e-9
    if r.source is AccSource.FALLBACK:
        assert not r.status.success
    elif r.source is AccSource.HOLD:
        assert r.status is AccStatus.STANDSTILL_HOLD and v <= p.standstill_speed_mps
    else:
        assert r.status is AccStatus.SOLVED


@pytest.mark.parametrize("alpha", [0.0, 2.0, -1.0])
def test_alpha_outside_the_admm_range_is_rejected_naming_the_field(alpha: float) -> None:
    with pytest.raises(ValueError, match="osqp_alpha"):
        AccParams(osqp_alpha=alpha)


def test_commands_match_a_tight_solve_along_the_benchmark_scenario() -> None:
    """The default settings (warm start, alpha, eps 2e-3) against the same controller solving
    every tick to 1e-7 on the same states: a weaving, braking, vanishing and cutting-in lead."""
    ctrl = AccController(AccParams())
    tight = AccController(AccParams(eps_abs=1e-7, eps_rel=1e-7, max_iter=50000))
    x, v, a, xl, vl = 0.0, 20.0, 0.0, 45.0, 20.0
    errors = []
    for k in range(700):
        t = k * 0.1
        if t < 30.0:
            vl, al = 20.0 + 3.0 * math.sin(0.3 * t), 0.9 * math.cos(0.3 * t)
        elif t < 34.0:
            vl, al = max(vl - 0.3, 8.0), -3.0
        elif t < 50.0:
            vl, al = min(vl + 0.1, 18.0), 1.0
        else:
            vl, al = 15.0, 0.0
        if k == 600:
            xl = x + 25.0  # a cut-in at a short gap
        lead = None if 500 <= k < 600 else LeadState(xl - x, vl, al)
        r = ctrl.step(v, a, 25.0, lead)
        rt = tight.step(v, a, 25.0, lead)
        assert r.status is AccStatus.SOLVED and rt.status is AccStatus.SOLVED
        errors.append(abs(r.accel_cmd_mps2 - rt.accel_cmd_mps2))
        a = r.accel_cmd_mps2
        x += v * 0.1 + 0.005 * a
        v = max(v + a * 0.1, 0.0)
        xl += vl * 0.1
    errors = np.array(errors)
    # measured: max 0.004-0.006, p99 0.0014 m/s^2; eps 0.1 (max 0.026) or OSQP's unshifted
    # warm start (max 0.029, p99 0.009) fail this
    assert errors.max() < 0.01
    assert np.percentile(errors, 99) < 0.004


@settings(max_examples=30, deadline=None)
@given(
    a0=st.floats(-6.0, 3.0),
    jerks=st.lists(st.floats(-5.0, 5.0), min_size=30, max_size=30),
)
def test_resimulated_warm_start_satisfies_the_dynamics_rows(a0: float, jerks: list) -> None:
    """x = _resim (a0, u): the initial-state and dynamics rows of A hold exactly (the rows
    are the reference), the jerks are copied, the slacks are 0."""
    ctrl = AccController(AccParams())
    theta = np.array([a0, *jerks])
    x = ctrl.qp.resim @ theta
    rows = slice(0, ctrl.qp.row_acc)
    residual = ctrl.qp.A[rows] @ x
    expected = np.zeros(ctrl.qp.row_acc)
    expected[2] = a0  # a_0 = a0; every other row is an equality to 0
    assert np.allclose(residual, expected, atol=1e-12)
    assert np.array_equal(x[ctrl.qp.i_u], theta[1:])
    assert np.all(x[ctrl.qp.i_e] == 0.0)
    # the shift picks u_1..u_(N-1) and holds the last
    assert np.array_equal(ctrl.qp.u_shift_idx[:-1], ctrl.qp.i_u[1:])
    assert ctrl.qp.u_shift_idx[-1] == ctrl.qp.i_u[-1]
    # and the per-tick form (shift folded into the matrix) is the same map
    last = np.zeros(ctrl.qp.nz)
    last[ctrl.qp.i_u] = theta[1:]
    shifted = np.concatenate(([a0], last[ctrl.qp.u_shift_idx]))
    folded = ctrl.qp.resim_u @ last[ctrl.qp.sl_u] + a0 * ctrl.qp.resim_a0
    assert np.allclose(folded, ctrl.qp.resim @ shifted, atol=1e-12)


def test_dual_shift_moves_every_block_one_step() -> None:
    """y[_dual_shift]: stage k takes stage k+1's multiplier in every block, the last stage
    keeps its own, the initial-state rows stay."""
    ctrl = AccController(AccParams())
    n = ctrl.qp.n
    y = np.arange(ctrl.qp.m, dtype=float)
    s = y[ctrl.qp.dual_shift]
    assert np.array_equal(s[:3], y[:3])
    d0, d1 = ctrl.qp.row_dyn, ctrl.qp.row_acc
    assert np.array_equal(s[d0 : d1 - 3], y[d0 + 3 : d1])
    assert np.array_equal(s[d1 - 3 : d1], y[d1 - 3 : d1])
    for lo in (ctrl.qp.row_acc, ctrl.qp.row_spd, ctrl.qp.row_jerk, ctrl.qp.row_gap, ctrl.qp.row_eps):
        assert np.array_equal(s[lo : lo + n - 1], y[lo + 1 : lo + n])
        assert s[lo + n - 1] == y[lo + n - 1]
    assert np.all(ctrl.qp.dual_shift[: ctrl.qp.row_gap] < ctrl.qp.row_gap)  # a prefix serves


def test_time_to_collision_triggers_and_is_reported() -> None:
    from controllers import time_to_collision_s

    assert time_to_collision_s(20.0, LeadState(30.0, 10.0)) == pytest.approx(3.0)
    assert time_to_collision_s(10.0, LeadState(30.0, 12.0)) == math.inf
    p = AccParams()
    # 4 m at 4.2 m/s closing: TTC 0.95 s, while the required deceleration (2.9 m/s^2) alone
    # would stay within the comfort limit
    lead = LeadState(4.0, 9.8, 0.0)
    assert required_decel_mps2(14.0, lead, p.emergency_margin_m) < -p.accel_min_mps2
    r = AccController(p).step(14.0, 0.0, 20.0, lead)
    assert r.time_to_collision_s == pytest.approx(4.0 / 4.2)
    assert r.source is AccSource.EMERGENCY
    calm = AccController(p).step(14.0, 0.0, 20.0, LeadState(30.0, 9.8, 0.0))
    assert calm.time_to_collision_s == pytest.approx(30.0 / 4.2)
    assert calm.source is AccSource.QP


def test_nan_reaching_the_solver_gives_fallback_and_next_tick_recovers(monkeypatch) -> None:
    """Bypass the input check: a NaN inside q makes OSQP fail; the status is reported, the
    command is the fallback, and after the solver data is clean again the QP recovers."""
    p = AccParams()
    ctrl = AccController(p)
    lead = LeadState(40.0, 20.0)
    ctrl.step(20.0, 0.0, 25.0, lead)
    original = QpSolver.update_vectors

    def poisoned(self, q, lower, upper):
        q = q.copy()
        q[5] = float("nan")
        return original(self, q, lower, upper)

    monkeypatch.setattr(QpSolver, "update_vectors", poisoned)
    bad = ctrl.step(20.0, 0.0, 25.0, lead)
    assert bad.status is not AccStatus.SOLVED and not bad.success
    assert bad.source is AccSource.FALLBACK
    assert math.isfinite(bad.accel_cmd_mps2) and bad.accel_cmd_mps2 < 0.0
    monkeypatch.setattr(QpSolver, "update_vectors", original)
    good = ctrl.step(20.0, bad.accel_cmd_mps2, 25.0, lead)
    assert good.status is AccStatus.SOLVED and good.source is AccSource.QP
    reference = AccController(p).step(20.0, bad.accel_cmd_mps2, 25.0, lead)
    assert good.accel_cmd_mps2 == pytest.approx(reference.accel_cmd_mps2, abs=0.05)


@pytest.mark.parametrize("lead_accel", [0.0, -3.0, -6.0, -8.0])
def test_actuator_lag_plant_no_collision_and_every_tick_solved(lead_accel: float) -> None:
    """A 0.3 s first-order acceleration lag: the measured acceleration trails the command and
    stays negative at standstill; the QP must keep solving (no fallback) down to the stop."""
    p = AccParams()
    run = simulate(p, ego_v0=25.0, lead_v0=25.0, gap0=p.desired_gap_m(25.0),
                   lead_accel=lead_accel, duration_s=30.0, lag_s=0.3)
    assert run.gap_m.min() > 2.0
    assert all(r.status.success for r in run.results)
    assert not any(r.source is AccSource.FALLBACK for r in run.results)
    if lead_accel == 0.0:
        assert abs(run.gap_m[-1] - p.desired_gap_m(25.0)) < 0.05 * p.desired_gap_m(25.0)
    else:
        assert run.ego_v_mps[-1] < 0.05


def test_stopped_too_close_behind_a_stopped_lead_holds_without_the_qp() -> None:
    p = AccParams()
    ctrl = AccController(p)
    # farther than d0 + margin: the QP creeps up
    creep = ctrl.step(0.0, 0.0, 13.0, LeadState(p.standstill_gap_m + 2.0, 0.0, 0.0))
    assert creep.status is AccStatus.SOLVED and creep.accel_cmd_mps2 > 0.0
    r = ctrl.step(0.0, 0.0, 13.0, LeadState(1.5, 0.0, 0.0))
    assert r.status is AccStatus.STANDSTILL_HOLD and r.success
    assert r.source is AccSource.HOLD and r.iterations == 0
    assert r.accel_cmd_mps2 == -p.standstill_hold_decel_mps2
    # the lead drives off: held while inside the safe standstill gap (+ margin), then the QP
    # takes over and the car follows
    inside = ctrl.step(0.0, 0.0, 13.0, LeadState(1.5, 2.0, 1.0))
    assert inside.status is AccStatus.STANDSTILL_HOLD
    go = ctrl.step(0.0, 0.0, 13.0, LeadState(3.0, 2.0, 1.0))
    assert go.status is AccStatus.SOLVED and go.source is AccSource.QP


@pytest.mark.parametrize("lead_speed", [0.063, 0.3, 1.0])
def test_stopped_inside_the_safe_gap_behind_a_creeping_lead_holds(lead_speed: float) -> None:
    """Found by the random closed-loop test: stopped 1.79 m behind a lead creeping off at
    6 cm/s (above standstill_speed_mps, so not 'stopped'), the QP was degenerate (the speed
    bound and the slack active on every step) and hit its iteration cap; inside the safe
    standstill gap a stopped car now holds the brake until the lead has opened the gap."""
    p = AccParams()
    r = AccController(p).step(0.0, 0.0, 10.0, LeadState(1.794, lead_speed, 0.0))
    assert r.status is AccStatus.STANDSTILL_HOLD and r.source is AccSource.HOLD
    assert r.accel_cmd_mps2 == -p.standstill_hold_decel_mps2
    # just beyond the hold zone the QP solves and does not push towards the lead
    beyond = AccController(p).step(
        0.0, 0.0, 10.0, LeadState(p.safe_standstill_gap_m + p.standstill_creep_margin_m + 0.1,
                                  lead_speed, 0.0)
    )
    assert beyond.status is AccStatus.SOLVED and beyond.accel_cmd_mps2 < 0.2


@settings(max_examples=15, deadline=None)
@given(
    v0=st.floats(5.0, 30.0),
    vl0=st.floats(0.0, 30.0),
    gap0=st.floats(8.0, 80.0),
    v_set=st.floats(10.0, 30.0),
    segments=st.lists(
        st.tuples(st.floats(1.0, 8.0), st.floats(-7.0, 2.0)), min_size=3, max_size=6
    ),
)
@example(v0=22.5, vl0=6.0, gap0=62.0, v_set=10.0,
         segments=[(1.0, 0.0), (1.0, -6.0), (2.0, 0.03125), (4.0, 0.0)])  # creeping lead
def test_random_lead_closed_loop_never_falls_back_and_avoids_avoidable_collisions(
    v0, vl0, gap0, v_set, segments
) -> None:
    """A lead that weaves, brakes hard and stops at random: every tick is a regular command
    (no fallback), and a collision only happens where the required deceleration exceeded what
    the emergency layer may use (physically unavoidable)."""
    p = AccParams()
    ctrl = AccController(p)
    dt = p.dt_s
    x, v, a, xl, vl = 0.0, v0, 0.0, gap0, vl0
    unavoidable = False
    for duration, lead_accel in segments:
        for _ in range(int(duration / dt)):
            al = lead_accel if (vl > 0.0 or lead_accel > 0.0) else 0.0
            res = ctrl.step(v, a, v_set, LeadState(xl - x, vl, al))
            assert res.source is not AccSource.FALLBACK, res.status
            unavoidable |= res.required_decel_mps2 > p.emergency_decel_mps2
            a = res.accel_cmd_mps2
            t_move = dt if a >= 0.0 or v + a * dt >= 0.0 else v / -a
            x += v * t_move + 0.5 * a * t_move * t_move
            v = max(v + a * dt, 0.0)
            vl_next = min(max(vl + al * dt, 0.0), 35.0)
            xl += 0.5 * (vl + vl_next) * dt
            vl = vl_next
            if xl - x <= 0.0:
                assert unavoidable, "collision the emergency layer could have prevented"
                return
