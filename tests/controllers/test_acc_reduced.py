"""The ACC's reduced QP (no safe-gap rows, no slacks) on ticks where those rows cannot bind.

The reachability bound behind the switch is checked against an independent reference (an LP
solved by scipy's HiGHS over the reduced QP's own constraint set), and the reduced QP's answer
against the full QP's.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from controllers import (
    AccController,
    AccMode,
    AccParams,
    AccResult,
    AccSource,
    AccStatus,
    LeadState,
)
from controllers.acc.qp import _REDUCED_GAP_MARGIN_M
from controllers.acc.result import _new_result

TIGHT = dict(eps_abs=1e-7, eps_rel=1e-7, max_iter=20000)
# the clearance the tests require of every dropped row: a literal, not the module's constant
# (a test against the constant itself would pass whatever value it had)
CLEARANCE_M = 1.0


def test_the_reduction_margin_covers_the_solver_tolerance() -> None:
    assert _REDUCED_GAP_MARGIN_M >= CLEARANCE_M


def _lp_max_reach_m(ctrl: AccController) -> np.ndarray:
    """max over the reduced QP's feasible set of s~_k + h_s v~_k, k = 1..N: one LP per step
    (scipy's HiGHS), on the bounds the controller has just filled in."""
    p = ctrl.params
    n = p.horizon_steps
    nz, m = ctrl.qp.nz_reduced, ctrl.qp.row_gap
    A = ctrl.qp.A[:m, :nz].toarray()
    lo, up = ctrl.qp.lower[:m].copy(), ctrl.qp.upper[:m].copy()
    eq = lo == up
    A_ub = np.vstack([A[~eq], -A[~eq]])
    b_ub = np.concatenate([up[~eq], -lo[~eq]])
    out = np.empty(n)
    for k in range(1, n + 1):
        c = np.zeros(nz)
        c[k] = -1.0  # s~_k
        c[n + 1 + k] = -p.safe_time_gap_s  # v~_k
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A[eq], b_eq=lo[eq],
                      bounds=[(None, None)] * nz, method="highs")
        assert res.status == 0, res.message
        out[k - 1] = -res.fun
    return out


@settings(max_examples=25, deadline=None)
@given(
    v0=st.floats(0.0, 35.0),
    a0=st.floats(-6.0, 3.0),
    v_set=st.floats(0.0, 35.0),
    gaps=st.lists(st.floats(2.0, 80.0), min_size=6, max_size=6),
    vl=st.floats(0.0, 35.0),
    al=st.floats(-8.0, 2.0),
)
def test_rows_are_dropped_only_when_no_feasible_plan_reaches_them(
    v0: float, a0: float, v_set: float, gaps: list[float], vl: float, al: float
) -> None:
    """Whenever the controller's reachability test says the safe-gap rows cannot bind, the LP
    maximum of s~_k + h_s v~_k over the reduced QP's feasible set stays below every row's
    bound by the margin, at every step k (the LP is the reference; the test is the claim)."""
    p = AccParams()
    ctrl = AccController(p)
    if v0 <= p.standstill_speed_mps and a0 < 0.0:
        a0 = 0.0  # what step() does at standstill
    ctrl.qp.lower[2] = ctrl.qp.upper[2] = a0
    v_cap = ctrl.qp.set_state_bounds(v0, a0, v_set)
    reach = _lp_max_reach_m(ctrl)
    decided = []
    for gap in gaps:
        rel, _ = ctrl.qp.lead_path(LeadState(gap, vl, al), v0)
        g = rel - (p.safe_standstill_gap_m + v0 * p.safe_time_gap_s)
        inactive = ctrl.qp.gap_rows_inactive(g, v0, a0, v_cap)
        decided.append(inactive)
        if inactive:
            assert np.all(reach <= g - CLEARANCE_M + 1e-6), (gap, reach - g)
    event(f"rows dropped for {sum(decided)} of {len(decided)} leads")


def test_reachability_test_drops_the_rows_in_most_following_states() -> None:
    """Not vacuous: over a grid of following states the rows are dropped in a good share
    of them, and kept wherever the LP says some plan comes within the margin."""
    p = AccParams()
    dropped = kept = 0
    for v0 in (5.0, 15.0, 25.0):
        for a0 in (-1.0, 0.0, 1.0):
            ctrl = AccController(p)
            ctrl.qp.lower[2] = ctrl.qp.upper[2] = a0
            v_cap = ctrl.qp.set_state_bounds(v0, a0, v0 + 3.0)
            reach = _lp_max_reach_m(ctrl)
            for gap in np.linspace(5.0, 60.0, 12):
                for lead_accel in (0.0, -2.0):  # constant speed (g linear), braking (concave)
                    lead = LeadState(float(gap), v0, lead_accel)
                    rel, _ = ctrl.qp.lead_path(lead, v0)
                    g = rel - (p.safe_standstill_gap_m + v0 * p.safe_time_gap_s)
                    if ctrl.qp.gap_rows_inactive(g, v0, a0, v_cap):
                        dropped += 1
                        assert np.all(reach <= g - CLEARANCE_M + 1e-6)
                    else:
                        kept += 1
                        # kept for a reason: the LP comes within a few metres of some row
                        assert np.any(reach >= g - CLEARANCE_M - 8.0)
    assert dropped >= 0.35 * (dropped + kept)
    assert kept > 0


def test_the_bound_is_not_vacuous_in_steady_following() -> None:
    """Following at the desired gap with a set speed above the lead's, the rows are dropped
    (the bound is tight enough to be useful), and closing in on a slower lead they are not."""
    p = AccParams()
    ctrl = AccController(p)
    follow = ctrl.step(20.0, 0.0, 25.0, LeadState(p.desired_gap_m(20.0), 20.0))
    assert follow.plan_x.size == ctrl.qp.nz_reduced
    closing = AccController(p).step(20.0, 0.0, 25.0, LeadState(20.0, 12.0))
    assert closing.plan_x.size == ctrl.qp.nz


@settings(max_examples=40, deadline=None)
@given(
    v0=st.floats(0.0, 30.0),
    a0=st.floats(-3.5, 2.0),
    gap=st.floats(5.0, 120.0),
    vl=st.floats(0.0, 30.0),
    al=st.floats(-4.0, 1.0),
)
def test_reduced_qp_gives_the_full_qps_plan(
    v0: float, a0: float, gap: float, vl: float, al: float
) -> None:
    """Wherever the controller drops the rows, the full QP (rows and slacks kept) has zero
    slack and the same plan: both solved tightly from cold."""
    lead = LeadState(gap, vl, al)
    reduced = AccController(AccParams(**TIGHT)).step(v0, a0, 25.0, lead)
    assume(reduced.status is AccStatus.SOLVED and reduced.plan_x.size == 4 * 30 + 3)
    full = AccController(AccParams(reduce_inactive_gap_rows=False, **TIGHT)).step(
        v0, a0, 25.0, lead
    )
    assert full.status is AccStatus.SOLVED
    assert full.max_slack_m == pytest.approx(0.0, abs=1e-5)
    assert reduced.max_slack_m == 0.0
    assert reduced.accel_cmd_mps2 == pytest.approx(full.accel_cmd_mps2, abs=1e-4)
    assert np.allclose(reduced.predicted_speed_mps, full.predicted_speed_mps, atol=1e-3)
    assert np.allclose(reduced.predicted_gap_m, full.predicted_gap_m, atol=1e-3)
    # the full plan keeps the safe gap with the margin the switch promised
    safe = AccParams().safe_gap_m(full.predicted_speed_mps[1:])
    assert np.all(full.predicted_gap_m[1:] - safe >= CLEARANCE_M - 1e-3)


@pytest.mark.parametrize("lead_accel", [-1.0, -3.0, -6.0])
def test_closed_loop_with_and_without_the_reduced_qp_agree(lead_accel: float) -> None:
    """A lead that brakes and stops: the controller switches between the two problems (warm
    starts carried across); the commands match the always-full controller's to solver
    tolerance, and every tick is solved."""
    p_red, p_full = AccParams(), AccParams(reduce_inactive_gap_rows=False)
    runs = []
    for p in (p_red, p_full):
        ctrl = AccController(p)
        x, v, a, xl, vl = 0.0, 25.0, 0.0, p.desired_gap_m(25.0), 25.0
        cmds, sizes = [], set()
        for k in range(250):
            al = lead_accel if (k >= 20 and vl > 0.0) else 0.0
            r = ctrl.step(v, a, 30.0, LeadState(xl - x, vl, al))
            assert r.success, (k, r.status)
            cmds.append(r.accel_cmd_mps2)
            if r.plan_x.size:  # (no plan on standstill-hold ticks)
                sizes.add(r.plan_x.size)
            a = r.accel_cmd_mps2
            x += v * p.dt_s + 0.5 * a * p.dt_s**2
            v = max(v + a * p.dt_s, 0.0)
            xl += vl * p.dt_s + 0.5 * al * p.dt_s**2
            vl = max(vl + al * p.dt_s, 0.0)
        runs.append((np.array(cmds), sizes))
    (c_red, s_red), (c_full, s_full) = runs
    assert s_full == {5 * 30 + 3}
    if lead_accel < 0.0:
        assert s_red == {4 * 30 + 3, 5 * 30 + 3}  # both problems were used
    assert np.abs(c_red - c_full).max() < 0.01  # measured <= 0.005


def test_fast_result_constructor_equals_the_dataclass_one() -> None:
    values = dict(
        accel_cmd_mps2=-0.5,
        status=AccStatus.SOLVED,
        source=AccSource.QP,
        mode=AccMode.FOLLOW,
        iterations=10,
        solve_time_s=1e-4,
        required_decel_mps2=0.3,
        time_to_collision_s=math.inf,
        plan_x=np.arange(5.0),
        plan_v0_mps=20.0,
        plan_gap0_m=40.0,
        plan_lead_rel_m=np.arange(3.0),
        plan_n_steps=1,
    )
    assert [f.name for f in fields(AccResult)] == list(values)
    fast = _new_result(*values.values())
    slow = AccResult(**values)
    for name in values:
        a, b = getattr(fast, name), getattr(slow, name)
        assert (np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b), name
    with pytest.raises(ValueError):
        _new_result(*list(values.values())[:-1])  # a missing field is an error, not a default


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 35.0),
    gap=st.floats(0.5, 150.0),
    vl=st.floats(0.0, 35.0),
    al=st.floats(-8.0, 2.0),
)
def test_affine_lead_terms_equal_the_explicit_prediction(
    v0: float, gap: float, vl: float, al: float
) -> None:
    """q of s~/v~ and the gap rows' bounds from the precomputed affine map (a lead that does
    not stop within the horizon) or the explicit path (one that stops) against the formulas
    written out from the lead's predicted path (``_lead_path``)."""
    ctrl = AccController(AccParams())
    p = ctrl.params
    lead = LeadState(gap, vl, al)
    rel = ctrl.qp.fill_lead_terms(lead, v0)
    ref_rel, dv_rel = ctrl.qp.lead_path(lead, v0)
    c = ref_rel - (p.standstill_gap_m + v0 * p.time_gap_s)
    assert np.allclose(rel, ref_rel, rtol=1e-12, atol=1e-9)
    assert np.allclose(ctrl.qp.q[ctrl.qp.sl_s], ctrl.qp.q_gap_s * c, rtol=1e-12, atol=1e-9)
    assert np.allclose(ctrl.qp.q[ctrl.qp.sl_v], ctrl.qp.q_gap_v * c + dv_rel, rtol=1e-12, atol=1e-9)
    assert ctrl.qp.q[p.horizon_steps + 1] == 0.0  # v~_0 has no linear cost
    ref_up = ref_rel - (p.safe_standstill_gap_m + v0 * p.safe_time_gap_s)
    assert np.allclose(ctrl.qp.upper[ctrl.qp.r_gap], ref_up, rtol=1e-12, atol=1e-9)
