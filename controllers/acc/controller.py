"""Adaptive cruise control as a linear MPC solved with OSQP: ``AccController``, the per-tick
state (warm start, the active problem, the emergency latch) and the layers around the QP.

The QP itself (variables, dynamics, costs, bounds, the lead terms) is ``AccQp`` in
``controllers.acc.qp``; the two OSQP problems built from it are in ``controllers.acc.solver``.
Each tick updates q, l, u in place and warm-starts from the last plan: its jerks (and slacks)
shifted one step with the states re-simulated from the measured state, and its multipliers
shifted one step (docs/controllers.md has the measurements that chose this warm start).

Below the QP sits an emergency layer: if the constant deceleration needed to stop behind the
(possibly braking) lead exceeds the comfort limit, the command is the emergency deceleration,
reported as ``source="emergency"``. Any solver status other than solved gives the fallback
(braking at ``fallback_decel_mps2``, jerk-limited), reported as ``source="fallback"``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from controllers._osqp import OSQP_INFTY, QpSolver
from controllers.acc.kinematics import (
    braking_jerk_limit_mps3,
    required_decel_mps2,
    time_to_collision_s,
)
from controllers.acc.params import AccParams, LeadState
from controllers.acc.qp import AccQp
from controllers.acc.result import AccMode, AccResult, AccSource, AccStatus, _new_result
from controllers.acc.solver import OSQP_STATUS, QpProblem, osqp_settings


class AccController:
    """Linear-MPC ACC. Builds the OSQP problem once; each :meth:`step` updates q, l, u only."""

    def __init__(self, params: AccParams | None = None) -> None:
        self.params = params if params is not None else AccParams()
        p = self.params
        self.qp = AccQp(p)
        """The formulation and this tick's data (q, l, u); read-only for callers."""
        settings = osqp_settings(p)
        # the full QP (safe-gap rows and their slacks) and the reduced one without them: the
        # slacks are the last variables and the gap/slack rows the last rows, so the reduced
        # problem's data are prefixes (views) of the full vectors and of P's values
        self._full = QpProblem(self.qp, self.qp.nz, self.qp.m, settings)
        self._reduced = QpProblem(self.qp, self.qp.nz_reduced, self.qp.row_gap, settings)
        self._slot = self._full
        self._warm = p.warm_start
        self._reduce = p.reduce_inactive_gap_rows
        self._have_good = False
        self._last_x = np.zeros(self.qp.nz)
        self._last_y = np.zeros(self.qp.m)
        self._in_emergency = False
        self._last_cmd = 0.0

    @property
    def _solver(self) -> QpSolver:
        """The OSQP handle of the full problem (kept for introspection and tests)."""
        return self._full.solver

    def reset(self) -> None:
        """Forget the warm start and the emergency latch (e.g. after a disengagement)."""
        for slot in (self._full, self._reduced):
            slot.solver.warm_start(x=self.qp.zeros_x[: slot.nz], y=self.qp.zeros_y[: slot.m])
        self._have_good = False
        self._in_emergency = False
        self._last_cmd = 0.0

    def step(
        self,
        ego_speed_mps: float,
        ego_accel_mps2: float,
        set_speed_mps: float,
        lead: LeadState | None,
        *,
        max_iter: int | None = None,
    ) -> AccResult:
        """One control tick: the acceleration command for the next ``dt_s``.

        ego_speed_mps [m/s], ego_accel_mps2 [m/s^2] (measured), set_speed_mps [m/s],
        lead: the vehicle ahead or None. ``max_iter`` overrides the OSQP iteration budget for
        this tick only (a real-time cap).
        """
        p = self.params
        qp = self.qp
        t0 = time.perf_counter()
        finite = math.isfinite(ego_speed_mps + ego_accel_mps2 + set_speed_mps)
        if lead is not None:
            finite = finite and math.isfinite(lead.gap_m + lead.speed_mps + lead.accel_mps2)
        if not finite:
            return self._fallback(
                ego_speed_mps, ego_accel_mps2, lead, AccStatus.INVALID_INPUT, 0, t0, None
            )
        v0 = max(float(ego_speed_mps), 0.0)
        a0 = float(ego_accel_mps2)
        if v0 <= p.standstill_speed_mps and a0 < 0.0:
            a0 = 0.0  # at standstill a negative reading is the brake holding the car, not motion
        v_set = max(float(set_speed_mps), 0.0)
        if lead is not None and lead.gap_m > p.far_gap_m:
            lead = None
        mode = AccMode.CRUISE if lead is None else AccMode.FOLLOW
        if (
            lead is not None
            and v0 <= p.standstill_speed_mps
            and (
                lead.gap_m <= p.safe_standstill_gap_m + p.standstill_creep_margin_m
                or (
                    lead.speed_mps <= p.standstill_speed_mps
                    and lead.gap_m <= p.standstill_gap_m + p.standstill_creep_margin_m
                )
            )
        ):
            # stopped behind a stopped lead at (or inside) the standstill gap, or stopped
            # inside the safe standstill gap behind any lead: the QP could only ask to stay (the
            # v >= 0 bound, and inside the safe gap also the slack, active on every step: a
            # degenerate problem OSQP needs hundreds of iterations for, up to its cap behind a
            # lead creeping off at a few cm/s); hold the brake instead until the lead has
            # opened the gap. Farther away the QP creeps up.
            self._last_cmd = -p.standstill_hold_decel_mps2
            self._in_emergency = False
            return AccResult(
                accel_cmd_mps2=-p.standstill_hold_decel_mps2,
                status=AccStatus.STANDSTILL_HOLD,
                source=AccSource.HOLD,
                mode=mode,
                iterations=0,
                solve_time_s=time.perf_counter() - t0,
                time_to_collision_s=time_to_collision_s(v0, lead),
            )

        q = qp.q
        lo = qp.lower
        up = qp.upper
        lo[2] = up[2] = a0
        v_cap = qp.set_state_bounds(v0, a0, v_set)
        rel = None
        slot = self._reduced if self._reduce else self._full
        if lead is not None:
            rel = qp.fill_lead_terms(lead, v0)
            up_gap = qp.up_gap
            if self._reduce and not qp.gap_rows_inactive(up_gap, v0, a0, v_cap):
                slot = self._full
        else:
            q[qp.sl_s] = 0.0
            q[qp.sl_v] = qp.q_set_v * (v_set - v0)
            if not self._reduce:
                up[qp.r_gap] = OSQP_INFTY
        solver = slot.solver
        switched = slot is not self._slot
        if switched:
            self._switch_to(slot)
        if mode is not slot.mode:
            # same sparsity, new values: OSQP refactors once; rare (lead appears/disappears)
            solver.update_P_values(slot.P_follow if mode is AccMode.FOLLOW else slot.P_cruise)
            slot.mode = mode
        if max_iter is None:
            max_iter = p.max_iter
        if max_iter != slot.max_iter:
            solver.update_settings(max_iter=int(max_iter))
            slot.max_iter = int(max_iter)
        if not self._warm:
            solver.warm_start(x=qp.zeros_x[: slot.nz], y=qp.zeros_y[: slot.m])
        elif self._have_good and not switched:
            # the last plan's jerks one step on, the states re-simulated from the measured
            # state, the multipliers one step on
            x_ws = np.dot(qp.resim_u[: slot.nz], self._last_x[qp.sl_u])
            x_ws += a0 * qp.resim_a0[: slot.nz]
            if slot.nz > qp.nz_reduced:
                # the slacks one step on (zeros in the resimulation would restart an
                # active slack from nothing: 25-55 iterations after a cut-in)
                np.take(self._last_x, qp.e_shift_idx, out=x_ws[qp.nz_reduced :])
            solver.warm_start(x_ws, self._last_y[slot.dual_shift])
        solver.update_vectors(slot.q, slot.l, slot.u)
        status_val, iterations, objective, x = solver.solve_raw()
        status = OSQP_STATUS.get(status_val, AccStatus.SOLVER_ERROR)
        accel = x[qp.sl_a.start]  # a_1: the acceleration the first step ends with
        if status is AccStatus.SOLVED and not math.isfinite(objective + accel):
            status = AccStatus.NONFINITE_SOLUTION
        if status is not AccStatus.SOLVED:
            # the iterate of a failed solve is no warm start: restart cold next tick
            self._have_good = False
            solver.warm_start(x=qp.zeros_x[: slot.nz], y=qp.zeros_y[: slot.m])
            return self._fallback(v0, a0, lead, status, iterations, t0, mode)
        self._last_x = x
        self._have_good = True
        self._last_y = solver.dual()
        # the first planned acceleration, clamped to this tick's hard bounds: OSQP meets them
        # only to its tolerance, and the command itself must respect the limits exactly
        dt = p.dt_s
        a_min_k = max(qp.acc_lo1, a0 - qp.jb_now * dt)
        a_max_k = min(qp.acc_hi1, a0 + p.jerk_max_mps3 * dt)
        accel = min(max(float(accel), a_min_k), max(a_max_k, a_min_k))
        source = AccSource.QP if mode is AccMode.FOLLOW else AccSource.CRUISE
        b_req = 0.0
        ttc = math.inf
        if lead is not None:
            b_req = required_decel_mps2(v0, lead, p.emergency_margin_m)
            ttc = time_to_collision_s(v0, lead)
            accel, source = self._emergency_layer(accel, b_req, ttc, source)
        else:
            self._in_emergency = False
        if v0 <= 0.0 and accel < 0.0 and a0 >= 0.0:
            accel = 0.0  # at standstill: hold, never plan to roll backwards
        self._last_cmd = accel
        return _new_result(
            accel,
            status,
            source,
            mode,
            iterations,
            time.perf_counter() - t0,
            b_req,
            ttc,
            x,
            v0,
            lead.gap_m if lead is not None else None,
            rel,
            qp.n,
        )

    def _switch_to(self, slot: QpProblem) -> None:
        """Make ``slot`` the active problem; it is warm-started from the other problem's last
        solution (the slack variables and the gap/slack duals are 0 when they come from the
        reduced problem, and dropped when going to it)."""
        prev = self._slot
        self._slot = slot
        if not (self._warm and self._have_good):
            slot.solver.warm_start(x=self.qp.zeros_x[: slot.nz], y=self.qp.zeros_y[: slot.m])
            return
        x = np.zeros(self.qp.nz)
        x[: prev.nz] = self._last_x[: prev.nz]
        y = self.qp.y_inactive_gap.copy()
        y[: prev.m] = prev.solver.dual()[: prev.m]
        y = y[self.qp.dual_shift]  # one step on, as on every other tick
        slot.solver.warm_start(x=x[: slot.nz], y=y[: slot.m])

    def _emergency_layer(
        self, accel: float, b_req: float, ttc: float, source: AccSource
    ) -> tuple[float, AccSource]:
        """Hard braking when the comfort limits cannot keep the car behind the lead (required
        deceleration above the comfort limit, or time to collision below emergency_ttc_s);
        latched until the required deceleration falls below half the comfort limit."""
        p = self.params
        comfort = -p.accel_min_mps2
        trigger = b_req > comfort or ttc < p.emergency_ttc_s
        if trigger or (self._in_emergency and b_req > 0.5 * comfort):
            self._in_emergency = True
            decel = min(p.emergency_decel_mps2, max(1.2 * b_req, comfort))
            return min(accel, -decel), AccSource.EMERGENCY
        self._in_emergency = False
        return accel, source

    def _fallback(
        self,
        v0: float,
        a0: float,
        lead: LeadState | None,
        status: AccStatus,
        iterations: int,
        t0: float,
        mode: AccMode | None,
    ) -> AccResult:
        """Brake at the fallback rate (jerk-limited from the last command); emergency on top."""
        p = self.params
        base = self._last_cmd if math.isfinite(self._last_cmd) else 0.0
        if math.isfinite(a0):
            base = min(base, a0)
        v = v0 if math.isfinite(v0) else 0.0
        jb = float(braking_jerk_limit_mps3(p, max(v, 0.0)))
        accel = max(base - jb * p.dt_s, -p.fallback_decel_mps2)
        accel = min(accel, 0.0)
        source = AccSource.FALLBACK
        b_req = 0.0
        ttc = math.inf
        if lead is not None and all(
            math.isfinite(x) for x in (v, lead.gap_m, lead.speed_mps, lead.accel_mps2)
        ):
            b_req = required_decel_mps2(v, lead, p.emergency_margin_m)
            ttc = time_to_collision_s(v, lead)
            accel, src = self._emergency_layer(accel, b_req, ttc, source)
            source = src
        if v <= 0.0:
            accel = min(accel, 0.0)
        self._last_cmd = accel
        return AccResult(
            accel_cmd_mps2=accel,
            status=status,
            source=source,
            mode=mode if mode is not None else self._slot.mode,
            iterations=iterations,
            solve_time_s=time.perf_counter() - t0,
            required_decel_mps2=b_req,
            time_to_collision_s=ttc,
        )
