"""The ACC's QP: the formulation, built once from ``AccParams``, and the per-tick data (q, l, u)
written in place (see docs/controllers.md for the derivation).

* States per step k = 0..N, as deviations from cruising at the current speed v0 (so the
  solver's tolerances act on small numbers near equilibrium): ego displacement
  ``s~_k = s_k - v0 t_k`` [m], speed ``v~_k = v_k - v0`` [m/s], acceleration ``a_k`` [m/s^2];
  input: jerk ``u_k`` [m/s^3], k = 0..N-1; one slack ``eps_k >= 0`` [m] per step on the
  safe-gap constraint. The dynamics are the same in deviation form; only bounds and q move.
* Exact triple-integrator discretisation with step ``dt_s``.
* The lead's path ``sL_k`` [m] (gap now plus its predicted displacement) is known data: it enters
  only the bounds and the linear cost term, so the QP matrices never change per tick.
* Following cost: ``w_gap (sL_k - s_k - d0 - h v_k)^2 + w_rel (v_k - vL_k)^2``; cruise cost:
  ``w_speed (v_k - v_set)^2``; both add ``w_accel a_k^2 + w_jerk u_k^2`` and the slack penalty.
  The two modes share one sparsity pattern; a mode change updates P's values only.
* Hard limits: acceleration ``[accel_min, accel_max]`` (relaxed only as far as needed when the
  measured acceleration starts outside), jerk ``[-j_brake(v), jerk_max]`` with the
  speed-dependent braking jerk, speed ``<= max(v_set, lowest reachable speed)``.
* Soft limit: ``sL_k - s_k >= safe_gap(v_k) - eps_k``.

The slacks are the last variables and the safe-gap and slack rows the last rows, so the reduced
QP (without them, for ticks where no feasible plan can come near the safe gap:
``gap_rows_inactive``) is a prefix of the full one.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from controllers._osqp import OSQP_INFTY
from controllers.acc.params import AccParams, LeadState

# clearance [m] the reduced QP (no safe-gap rows) needs between the farthest any feasible plan
# can reach and the safe gap; covers OSQP's tolerance on the bounds (a few cm at most)
_REDUCED_GAP_MARGIN_M = 1.0


class AccQp:
    """The ACC's QP data. Built once: the index of every variable and row, A, P's pattern and
    its values in both modes (``P_follow``, ``P_cruise``), the constant parts of q, l, u and the
    warm start's shift and re-simulation matrices. Per tick the controller writes this tick's
    data into ``q``, ``lower``, ``upper`` through ``set_state_bounds`` and
    ``fill_lead_terms``; the OSQP problems hold views of them."""

    def __init__(self, params: AccParams) -> None:
        self.params = params
        self.n = params.horizon_steps
        self._build_index()
        self._build_matrices()
        self.P_follow, self.P_cruise = self._cost_values()
        self._precompute()

    # ----------------------------------------------------------------- formulation
    def _build_index(self) -> None:
        n = self.n
        self.i_s = np.arange(0, n + 1)
        self.i_v = np.arange(n + 1, 2 * (n + 1))
        self.i_a = np.arange(2 * (n + 1), 3 * (n + 1))
        self.i_u = np.arange(3 * (n + 1), 3 * (n + 1) + n)
        self.i_e = np.arange(3 * (n + 1) + n, 3 * (n + 1) + 2 * n)
        self.nz = 3 * (n + 1) + 2 * n
        self.nz_reduced = 3 * (n + 1) + n  # without the slacks (the last n variables)

    def _build_matrices(self) -> None:
        p = self.params
        n = self.n
        dt = p.dt_s
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []

        def put(r: int, c: int, v: float) -> None:
            rows.append(r)
            cols.append(c)
            vals.append(v)

        r = 0
        # initial state rows 0..2
        put(r, self.i_s[0], 1.0)
        put(r + 1, self.i_v[0], 1.0)
        put(r + 2, self.i_a[0], 1.0)
        r += 3
        self.row_dyn = r
        for k in range(n):
            s0, s1 = self.i_s[k], self.i_s[k + 1]
            v0, v1 = self.i_v[k], self.i_v[k + 1]
            a0, a1 = self.i_a[k], self.i_a[k + 1]
            u = self.i_u[k]
            put(r, s1, 1.0)
            put(r, s0, -1.0)
            put(r, v0, -dt)
            put(r, a0, -dt * dt / 2.0)
            put(r, u, -dt**3 / 6.0)
            put(r + 1, v1, 1.0)
            put(r + 1, v0, -1.0)
            put(r + 1, a0, -dt)
            put(r + 1, u, -dt * dt / 2.0)
            put(r + 2, a1, 1.0)
            put(r + 2, a0, -1.0)
            put(r + 2, u, -dt)
            r += 3

        def bound_rows(variables: np.ndarray) -> int:
            """One row per variable (its box bounds); returns the first row."""
            nonlocal r
            first = r
            for i in variables:
                put(r, int(i), 1.0)
                r += 1
            return first

        self.row_acc = bound_rows(self.i_a[1:])
        self.row_spd = bound_rows(self.i_v[1:])
        self.row_jerk = bound_rows(self.i_u)
        self.row_gap = r
        for k in range(1, n + 1):
            # s_k + h_s v_k - eps_k <= sL_k - d_s
            put(r, self.i_s[k], 1.0)
            put(r, self.i_v[k], p.safe_time_gap_s)
            put(r, self.i_e[k - 1], -1.0)
            r += 1
        self.row_eps = bound_rows(self.i_e)
        self.m = r
        self.A = sp.csc_matrix((vals, (rows, cols)), shape=(self.m, self.nz))
        self.A.sort_indices()
        self.lower = np.zeros(self.m)
        self.upper = np.zeros(self.m)
        self.lower[self.row_eps :] = 0.0
        self.upper[self.row_eps :] = OSQP_INFTY
        self.lower[self.row_gap : self.row_eps] = -OSQP_INFTY
        self.upper[self.row_gap : self.row_eps] = OSQP_INFTY

    def _stage_weights(self) -> np.ndarray:
        """Tracking weight per step k = 1..N (terminal step heavier)."""
        w = np.ones(self.n)
        w[-1] = self.params.terminal_weight
        return w

    def _cost_values(self) -> tuple[np.ndarray, np.ndarray]:
        """Builds the fixed upper-triangular sparsity of P and its values in both modes."""
        p = self.params
        n = self.n
        wk = self._stage_weights()
        h = p.time_gap_s
        entries_f: dict[tuple[int, int], float] = {}
        entries_c: dict[tuple[int, int], float] = {}

        def add(d: dict[tuple[int, int], float], i: int, j: int, v: float) -> None:
            key = (min(i, j), max(i, j))
            d[key] = d.get(key, 0.0) + v

        for k in range(1, n + 1):
            s, v, a = self.i_s[k], self.i_v[k], self.i_a[k]
            w = wk[k - 1]
            # follow: w_gap (sL - s - d0 - h v)^2 + w_rel (v - vL)^2 ; times 2 for OSQP's 1/2
            add(entries_f, s, s, 2 * w * p.w_gap)
            add(entries_f, s, v, 2 * w * p.w_gap * h)
            add(entries_f, v, v, 2 * w * (p.w_gap * h * h + p.w_rel_speed))
            add(entries_c, s, s, 0.0)
            add(entries_c, s, v, 0.0)
            add(entries_c, v, v, 2 * w * p.w_speed)
            for d in (entries_f, entries_c):
                add(d, a, a, 2 * p.w_accel)
        for k in range(n):
            for d in (entries_f, entries_c):
                add(d, self.i_u[k], self.i_u[k], 2 * p.w_jerk)
                add(d, self.i_e[k], self.i_e[k], 2 * p.slack_weight)
        # s_0, v_0, a_0 are fixed by equality rows: explicit zeros keep P's pattern complete
        for i in (self.i_s[0], self.i_v[0], self.i_a[0]):
            for d in (entries_f, entries_c):
                add(d, i, i, 0.0)
        keys = sorted(entries_f, key=lambda ij: (ij[1], ij[0]))  # CSC order: column, then row
        rows = np.array([ij[0] for ij in keys])
        cols = np.array([ij[1] for ij in keys])
        vf = np.array([entries_f[ij] for ij in keys])
        vc = np.array([entries_c[ij] for ij in keys])
        indptr = np.searchsorted(cols, np.arange(self.nz + 1))
        self.P = sp.csc_matrix((vf.copy(), rows, indptr), shape=(self.nz, self.nz))
        return vf, vc

    # ----------------------------------------------------------------- per tick
    def _precompute(self) -> None:
        """Constant per-tick data: time grid, slices, the fixed parts of q, l, u."""
        p = self.params
        n = self.n
        self.t_k = p.dt_s * np.arange(1, n + 1)
        self.sl_s = slice(1, n + 1)
        self.sl_v = slice(n + 2, 2 * n + 2)
        self.sl_a = slice(2 * n + 3, 3 * n + 3)
        self.sl_e = slice(4 * n + 3, 5 * n + 3)
        ra, rs, rj, rg = self.row_acc, self.row_spd, self.row_jerk, self.row_gap
        self.r_acc = slice(ra, ra + n)
        self.r_spd = slice(rs, rs + n)
        self.r_jerk = slice(rj, rj + n)
        self.r_gap = slice(rg, rg + n)
        self.q = np.zeros(self.nz)
        self.q[self.sl_e] = p.slack_weight_linear
        self.upper[self.r_jerk] = p.jerk_max_mps3
        wk = self._stage_weights()
        self.q_gap_s = -2.0 * wk * p.w_gap
        self.q_gap_v = -2.0 * wk * p.w_gap * p.time_gap_s
        self.q_rel_v = -2.0 * wk * p.w_rel_speed
        self.q_set_v = -2.0 * wk * p.w_speed
        self.up_gap = self.upper[self.r_gap]  # a view: the safe-gap rows' upper bounds
        # a lead that does not stop within the horizon: [q(s~_1..N), q(v~_0), q(v~_1..N),
        # up_gap, rel] = M (gap, vL - v0, v0, 1, aL) with rel_k = gap + t_k (vL - v0) +
        # aL t_k^2 / 2 and vL_k - v0 = (vL - v0) + aL t_k (see fill_lead_terms)
        t = self.t_k
        ones = np.ones(n)
        zeros = np.zeros(n)
        rel_rows = np.column_stack((ones, t, zeros, zeros, 0.5 * t * t))
        c_rows = rel_rows - np.array((0.0, 0.0, p.time_gap_s, p.standstill_gap_m, 0.0))
        qs_rows = self.q_gap_s[:, None] * c_rows
        qv_rows = self.q_gap_v[:, None] * c_rows
        qv_rows[:, 1] += self.q_rel_v
        qv_rows[:, 4] += self.q_rel_v * t
        gap_rows = rel_rows - np.array(
            (0.0, 0.0, p.safe_time_gap_s, p.safe_standstill_gap_m, 0.0)
        )
        self.lead_affine = np.ascontiguousarray(
            np.vstack((qs_rows, np.zeros((1, 5)), qv_rows, gap_rows, rel_rows))
        )
        self.horizon_end_s = float(t[-1])
        self.zeros_x = np.zeros(self.nz)
        self.zeros_y = np.zeros(self.m)
        # the multipliers of the gap and slack rows while the gap rows are inactive: 0 on the
        # gap rows, and on the rows eps_k >= 0 (at their bound) the value that cancels the
        # linear slack cost: the warm start when the full problem takes over from the reduced
        self.y_inactive_gap = np.zeros(self.m)
        self.y_inactive_gap[self.row_eps :] = -p.slack_weight_linear
        # y[_dual_shift] moves every row's multiplier one step along the horizon (the last
        # step's repeated; the initial-state rows stay); a prefix serves the reduced problem
        shift = np.arange(self.m)
        d0, d1 = self.row_dyn, self.row_acc
        shift[d0 : d1 - 3] += 3
        for lo in (self.row_acc, self.row_spd, self.row_jerk, self.row_gap, self.row_eps):
            shift[lo : lo + n - 1] += 1
        self.dual_shift = shift
        # x = _resim (a0, u_0..u_(N-1)): the plan from the measured state (s~_0 = v~_0 = 0,
        # a_0 = a0) under the jerks u by the exact triple integrator, slacks 0 ("inputs" warm
        # start); _u_shift_idx picks the last plan's jerks one step on (the last one held)
        dt = p.dt_s
        step_a = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        step_b = np.array([dt**3 / 6.0, 0.5 * dt * dt, dt])
        resim = np.zeros((self.nz, n + 1))
        phi = np.eye(3)
        gam = np.zeros((3, n))
        for k in range(n + 1):
            for i, block in enumerate((self.i_s, self.i_v, self.i_a)):
                resim[block[k], 0] = phi[i, 2]  # only a0 is non-zero in the initial state
                resim[block[k], 1:] = gam[i]
            if k < n:
                phi = step_a @ phi
                gam = step_a @ gam
                gam[:, k] += step_b
        resim[self.i_u, 1 + np.arange(n)] = 1.0
        self.resim = resim
        self.u_shift_idx = np.minimum(self.i_u + 1, self.i_u[-1])
        # the same with the shift folded in: x = _resim_u u_last + a0 _resim_a0 (u_last: the
        # last plan's jerks, a contiguous slice, no gather)
        shift_u = np.zeros((n, n))
        shift_u[np.arange(n), self.u_shift_idx - self.i_u[0]] = 1.0
        self.resim_u = np.ascontiguousarray(resim[:, 1:] @ shift_u)
        self.resim_a0 = np.ascontiguousarray(resim[:, 0])
        self.sl_u = slice(int(self.i_u[0]), int(self.i_u[-1]) + 1)
        self.e_shift_idx = np.minimum(self.i_e + 1, self.i_e[-1])
        self._bounds_relaxed = True  # forces the first fill
        self._lo_jerk = self.lower[self.r_jerk]  # a view
        self.jb_now = math.nan  # forces the first fill
        self.acc_lo1 = p.accel_min_mps2  # the first step's acceleration bounds (floats)
        self.acc_hi1 = p.accel_max_mps2
        self.lower[1] = self.upper[1] = 0.0  # v~_0 = 0: deviation from the current speed

    def reachable_bounds(
        self, v0: float, a0: float, jb: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Lowest/highest reachable speed [m/s] and acceleration [m/s^2], k = 1..N, under the
        jerk limits: the hard bounds are relaxed to these so the QP is always feasible."""
        p = self.params
        dt = p.dt_s
        t = self.t_k
        a_lo = np.maximum(a0 - jb * t, min(p.accel_min_mps2, a0))
        a_hi = np.minimum(a0 + p.jerk_max_mps3 * t, max(p.accel_max_mps2, a0))
        # trapezoidal integration: v_k = v0 + dt (sum_{i<=k} a_i - a_k / 2 + a0 / 2)
        v_lo = (v0 + 0.5 * dt * a0) + dt * (np.cumsum(a_lo) - 0.5 * a_lo)
        v_hi = (v0 + 0.5 * dt * a0) + dt * (np.cumsum(a_hi) - 0.5 * a_hi)
        return v_lo, v_hi, a_lo, a_hi

    def braking_jerk(self, speed_mps: float) -> float:
        """Braking-jerk limit (positive) [m/s^3] at ``speed_mps`` (scalar fast path)."""
        p = self.params
        f = min(max(speed_mps / p.brake_jerk_speed_mps, 0.0), 1.0)
        return p.brake_jerk_standstill_mps3 + f * (
            p.brake_jerk_high_speed_mps3 - p.brake_jerk_standstill_mps3
        )

    def set_state_bounds(self, v0: float, a0: float, v_set: float) -> float:
        """Acceleration, speed and jerk bounds of this tick into l/u.

        The comfort bounds are relaxed only where the measured state makes them unreachable
        (acceleration outside the limits, overspeed that braking cannot remove at once, a
        standstill the jerk limit cannot hold), which keeps the QP feasible by construction.
        Scalar checks decide whether the relaxation is needed; the common case costs three
        slice fills.
        """
        p = self.params
        lo, up = self.lower, self.upper
        jb = self.braking_jerk(v0)
        # the jerk bound of the first step is the one applied; later steps use it too, which is
        # conservative while braking (the limit grows as the speed falls); constant above
        # brake_jerk_speed_mps, so the fill is skipped while it does not change
        if jb != self.jb_now:
            self._lo_jerk.fill(-jb)
            self.jb_now = jb
        ju = p.jerk_max_mps3
        relax = not (p.accel_min_mps2 <= a0 <= p.accel_max_mps2)
        # peak of the hardest-braking speed (it still rises while a > 0) and dip of the
        # hardest-accelerating speed (it still falls while a < 0), plus a discretisation margin
        v_peak_lo = v0 + max(a0, 0.0) ** 2 / (2.0 * jb) + 0.05
        v_dip_hi = v0 - min(a0, 0.0) ** 2 / (2.0 * ju) - 0.05
        # speed cap: the set speed, or, above it, the highest speed the hardest braking still
        # passes through (a cap at v_set itself would force maximal braking)
        v_cap = max(v_set, v_peak_lo)
        up[self.r_spd] = v_cap - v0
        relax = relax or v_dip_hi < 0.0
        if not relax:
            lo[self.r_spd] = -v0
            if self._bounds_relaxed:
                lo[self.r_acc] = p.accel_min_mps2
                up[self.r_acc] = p.accel_max_mps2
                self._bounds_relaxed = False
            self.acc_lo1 = p.accel_min_mps2
            self.acc_hi1 = p.accel_max_mps2
            return v_cap
        _, v_hi, a_lo, a_hi = self.reachable_bounds(v0, a0, jb)
        acc_lo = lo[self.r_acc]
        acc_hi = up[self.r_acc]
        np.minimum(p.accel_min_mps2, a_hi, out=acc_lo)
        np.maximum(p.accel_max_mps2, a_lo, out=acc_hi)
        self.acc_lo1 = float(acc_lo[0])
        self.acc_hi1 = float(acc_hi[0])
        # where even the fastest motion dips below 0 the car really just stops; a margin below
        # that single trajectory keeps the feasible set from collapsing onto it (OSQP cannot
        # converge on a degenerate set)
        lo[self.r_spd] = np.minimum(0.0, v_hi - p.standstill_speed_margin_mps) - v0
        self._bounds_relaxed = True
        return v_cap

    def lead_path(self, lead: LeadState, v0: float) -> tuple[np.ndarray, np.ndarray]:
        """The lead's predicted position relative to cruising at v0, ``sL_k - v0 t_k`` [m]
        (k = 1..N), and the relative-speed gradient term of q (``-2 w_rel (vL_k - v0)``)."""
        t = self.t_k
        vl0 = max(lead.speed_mps, 0.0)
        al = min(lead.accel_mps2, 0.0)
        if al < -1e-9:
            # braking: constant deceleration until it stops
            tc = np.minimum(t, vl0 / -al)
            rel = lead.gap_m + tc * (vl0 + 0.5 * al * tc) - v0 * t
            return rel, self.q_rel_v * (vl0 + al * tc - v0)
        rel = t * (vl0 - v0)
        rel += lead.gap_m
        return rel, (vl0 - v0) * self.q_rel_v

    def fill_lead_terms(self, lead: LeadState, v0: float) -> np.ndarray:
        """Writes this tick's lead-dependent data (q of s~_k and v~_k, the safe-gap rows'
        upper bounds) and returns the lead's relative path ``sL_k - v0 t_k``.

        The gradient of ``w_gap (c_k - s~_k - h v~_k)^2 + w_rel (v~_k - (vL_k - v0))^2``
        (P holds the quadratic part) with ``c_k = rel_k - d0 - h v0``. Unless the lead stops
        within the horizon (constant speed, or braking that does not reach 0 by t_N)
        everything is affine in (gap, vL - v0, v0, 1, aL): one product with a precomputed
        matrix instead of eight vector operations.
        """
        p = self.params
        q = self.q
        al = min(lead.accel_mps2, 0.0)
        vl0 = max(lead.speed_mps, 0.0)
        if al >= -1e-9 or vl0 + al * self.horizon_end_s >= 0.0:
            if al >= -1e-9:
                al = 0.0
            z = np.dot(self.lead_affine, np.array((lead.gap_m, vl0 - v0, v0, 1.0, al)))
            n = self.n
            q[1 : 2 * n + 2] = z[: 2 * n + 1]
            self.up_gap[:] = z[2 * n + 1 : 3 * n + 1]
            return z[3 * n + 1 :]
        rel, dv_rel = self.lead_path(lead, v0)
        np.subtract(rel, p.safe_standstill_gap_m + v0 * p.safe_time_gap_s, out=self.up_gap)
        c = rel - (p.standstill_gap_m + v0 * p.time_gap_s)
        np.multiply(self.q_gap_s, c, out=q[self.sl_s])
        qv = q[self.sl_v]
        np.multiply(self.q_gap_v, c, out=qv)
        qv += dv_rel
        return rel

    def gap_rows_inactive(self, up_gap: np.ndarray, v0: float, a0: float, v_cap: float) -> bool:
        """True when no trajectory the hard limits allow can reach the safe-gap constraint.

        In deviation coordinates the rows read ``s~_k + h_s v~_k - eps_k <= g_k``
        (``up_gap``, k = 1..N). Every feasible plan has ``v~_k <= b(t_k) = min(dv, A t_k)``
        (the speed cap ``dv = v_cap - v0``; the acceleration never exceeds
        ``A = max(a_max, a0)``, and the trapezoidal speed update then gives ``A t_k``), hence
        ``s~_k <= F(t_k) + A dt t_k / 2`` with ``F`` the integral of ``b`` (left sums of a
        non-decreasing function stay below its integral; the second term is the acceleration
        part of the exact position update). ``G(t) = g(t) - F(t) - A dt t / 2 - h_s b(t)`` is
        concave on each side of the knee ``t* = dv / A`` (g is linear, or concave for a
        braking lead; F is convex, b linear on either side), so its minimum over the grid is at
        the ends of the two pieces: a handful of scalar checks. When they all keep
        ``_REDUCED_GAP_MARGIN_M`` the rows cannot bind, the slacks are 0 at the optimum, and
        the QP without rows and slacks has the same solution. A test compares the bound with
        an LP over the QP's own constraints.
        """
        p = self.params
        dt = p.dt_s
        n = self.n
        acc = max(p.accel_max_mps2, a0)
        dv = v_cap - v0
        half_dt_acc = 0.5 * dt * acc
        hs = p.safe_time_gap_s
        t_knee = dv / acc
        # the bound grows with t and g's minimum is at an end (g linear or concave): when the
        # smaller end clears the bound at the horizon's end, every row does
        t_end = n * dt
        if t_end <= t_knee:
            bound_end = (0.5 * t_end + half_dt_acc / acc + hs) * acc * t_end
        else:
            bound_end = dv * (t_end - 0.5 * t_knee + hs) + half_dt_acc * t_end
        if min(up_gap.item(0), up_gap.item(n - 1)) - bound_end >= _REDUCED_GAP_MARGIN_M:
            return True
        # the grid points on either side of the knee: t_j <= t_knee < t_(j+1), or, should the
        # division round t_j just above the knee, t_(j-1) <= t_knee < t_j
        j = int(t_knee / dt + 1e-9)
        for k in (1, j - 1, j, j + 1, n):
            if not 1 <= k <= n:
                continue
            t = k * dt
            if t <= t_knee:
                bound = (0.5 * t + half_dt_acc / acc + hs) * acc * t
            else:
                bound = dv * (t - 0.5 * t_knee + hs) + half_dt_acc * t
            if up_gap.item(k - 1) - bound < _REDUCED_GAP_MARGIN_M:
                return False
        return True
