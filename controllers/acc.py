"""Adaptive cruise control as a linear MPC solved with OSQP.

The formulation (see docs/controllers.md for the derivation):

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

Below the QP sits an emergency layer: if the constant deceleration needed to stop behind the
(possibly braking) lead exceeds the comfort limit, the command is the emergency deceleration,
reported as ``source="emergency"``. Any solver status other than solved gives the fallback
(braking at ``fallback_decel_mps2``, jerk-limited), reported as ``source="fallback"``.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np
import osqp
import scipy.sparse as sp

from controllers._osqp import OSQP_INFTY, QpSolver

__all__ = [
    "AccController",
    "AccMode",
    "AccParams",
    "AccResult",
    "AccSource",
    "AccStatus",
    "LeadState",
    "braking_jerk_limit_mps3",
    "required_decel_mps2",
    "time_to_collision_s",
]

TIME_GAP_RANGE_S = (0.8, 2.2)  # ISO 15622 selectable time-gap range
# clearance [m] the reduced QP (no safe-gap rows) needs between the farthest any feasible plan
# can reach and the safe gap; covers OSQP's tolerance on the bounds (a few cm at most)
_REDUCED_GAP_MARGIN_M = 1.0


class AccStatus(enum.Enum):
    """Outcome of one ACC tick."""

    SOLVED = "solved"
    SOLVED_INACCURATE = "solved_inaccurate"
    MAX_ITER_REACHED = "max_iter_reached"
    PRIMAL_INFEASIBLE = "primal_infeasible"
    DUAL_INFEASIBLE = "dual_infeasible"
    NONFINITE_SOLUTION = "nonfinite_solution"
    INVALID_INPUT = "invalid_input"
    SOLVER_ERROR = "solver_error"
    STANDSTILL_HOLD = "standstill_hold"  # stopped behind a stopped lead at d0: no QP, hold

    @property
    def success(self) -> bool:
        """A regular command: the QP was solved, or the car is held at standstill."""
        return self is AccStatus.SOLVED or self is AccStatus.STANDSTILL_HOLD


class AccSource(enum.Enum):
    """Which layer produced the command."""

    QP = "qp"
    CRUISE = "cruise"
    FALLBACK = "fallback"
    EMERGENCY = "emergency"
    HOLD = "hold"


class AccMode(enum.Enum):
    """Cost structure of the QP: follow a lead, or track the set speed."""

    FOLLOW = "follow"
    CRUISE = "cruise"


_OSQP_STATUS = {
    osqp.SolverStatus.OSQP_SOLVED: AccStatus.SOLVED,
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE: AccStatus.SOLVED_INACCURATE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED: AccStatus.MAX_ITER_REACHED,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: AccStatus.PRIMAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: AccStatus.PRIMAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE: AccStatus.DUAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: AccStatus.DUAL_INFEASIBLE,
}


@dataclass(frozen=True)
class AccParams:
    """ACC tuning and limits (SI units).

    horizon_steps: MPC horizon N [steps].
    dt_s: MPC step and controller period [s].
    standstill_gap_m: d0, desired gap at standstill [m].
    time_gap_s: h, desired time gap [s], selectable in [0.8, 2.2] (ISO 15622).
    accel_min_mps2 / accel_max_mps2: comfort acceleration limits [m/s^2].
    jerk_max_mps3: upward jerk limit [m/s^3].
    brake_jerk_standstill_mps3 / brake_jerk_high_speed_mps3: braking-jerk limit at 0 m/s and at
        or above ``brake_jerk_speed_mps`` [m/s^3], linear in between.
    safe_standstill_gap_m / safe_time_gap_s: the safe gap ``d_s + h_s v`` never to be undercut
        (soft constraint with slack).
    far_gap_m: a lead farther than this is ignored (pure speed tracking) [m].
    emergency_decel_mps2: deceleration of the emergency layer (positive) [m/s^2].
    emergency_margin_m: gap kept at standstill behind the lead by the emergency layer [m].
    emergency_ttc_s: the emergency layer also acts below this time to collision [s].
    standstill_speed_mps: below this speed a negative measured acceleration is treated as 0
        (the brakes hold the car) [m/s].
    standstill_speed_margin_mps: slack on the relaxed speed lower bound while stopping [m/s].
    standstill_hold_decel_mps2: brake command holding the car when stopped too close [m/s^2].
    standstill_creep_margin_m: stopped behind a stopped lead within d0 + this, or behind any
        lead within safe_standstill_gap_m + this, the car is held; farther away the QP creeps
        up to d0 [m].
    fallback_decel_mps2: braking used when the QP fails (positive) [m/s^2].
    w_*: cost weights; slack_weight is quadratic, slack_weight_linear linear (exact penalty).
    terminal_weight: multiplier on the tracking terms of the last step.
    max_iter, osqp_rho, eps_abs, eps_rel: OSQP settings (eps 2e-3: the plan's accelerations
        are then accurate to a few mm/s^2, far below what a 0.1 s tick can actuate; measured,
        12 % fewer iterations and a 30 % lower iteration p99 than 1e-3 on the benchmark).
    osqp_alpha: ADMM relaxation (OSQP's default 1.6). With the re-simulated warm start less
        over-relaxation pays: on the ``acc_qp`` scenario 1.4 needs 6.4 warm iterations (mean,
        79 % of the ticks done at the first check) against 9.9 at 1.6, and 15.7 cold against
        22; commands stay within 0.006 m/s^2 of a 1e-7-tolerance solve.
    warm_start: reuse the previous solution (False: every solve starts cold, a baseline).
    reduce_inactive_gap_rows: solve the QP without the safe-gap rows and their slacks on ticks
        where no plan the hard limits allow can come near the safe gap (then both QPs have the
        same solution; see ``AccController._gap_rows_inactive``). False: always the full QP.
    The warm start (when ``warm_start``): the primal iterate is the last plan's jerks (and
        slacks) shifted one step, the states re-simulated from the measured state (so the
        dynamics rows hold exactly), and the multipliers shifted one step (the active jerk and
        acceleration limits move one step per tick, so do their multipliers). It won against
        three other warm starts on the ``acc_qp`` benchmark (docs/controllers.md, which has the
        measurements); those were removed.
    """

    horizon_steps: int = 30
    dt_s: float = 0.1
    standstill_gap_m: float = 5.0
    time_gap_s: float = 1.8
    accel_min_mps2: float = -3.5
    accel_max_mps2: float = 2.0
    jerk_max_mps3: float = 2.5
    brake_jerk_standstill_mps3: float = 5.0
    brake_jerk_high_speed_mps3: float = 2.5
    brake_jerk_speed_mps: float = 20.0
    safe_standstill_gap_m: float = 2.0
    safe_time_gap_s: float = 0.6
    far_gap_m: float = 200.0
    emergency_decel_mps2: float = 8.0
    emergency_margin_m: float = 1.0
    emergency_ttc_s: float = 1.0
    standstill_speed_mps: float = 0.05
    standstill_speed_margin_mps: float = 0.3
    standstill_hold_decel_mps2: float = 0.5
    standstill_creep_margin_m: float = 0.5
    fallback_decel_mps2: float = 3.0
    w_gap: float = 0.2
    w_rel_speed: float = 1.0
    w_speed: float = 1.0
    w_accel: float = 1.0
    w_jerk: float = 0.5
    slack_weight: float = 0.1
    slack_weight_linear: float = 10.0
    terminal_weight: float = 5.0
    max_iter: int = 1000
    warm_start: bool = True
    reduce_inactive_gap_rows: bool = True
    osqp_rho: float = 3.0
    osqp_alpha: float = 1.4
    eps_abs: float = 2.0e-3
    eps_rel: float = 2.0e-3

    def __post_init__(self) -> None:
        lo, hi = TIME_GAP_RANGE_S
        if not (lo <= self.time_gap_s <= hi):
            raise ValueError(
                f"AccParams.time_gap_s = {self.time_gap_s} s is outside the selectable range "
                f"[{lo}, {hi}] s (ISO 15622)"
            )
        if self.horizon_steps < 2:
            raise ValueError(f"AccParams.horizon_steps = {self.horizon_steps} must be >= 2")
        positive = (
            "dt_s",
            "accel_max_mps2",
            "jerk_max_mps3",
            "brake_jerk_standstill_mps3",
            "brake_jerk_high_speed_mps3",
            "brake_jerk_speed_mps",
            "emergency_decel_mps2",
            "fallback_decel_mps2",
            "far_gap_m",
            "w_accel",
            "w_jerk",
            "slack_weight",
        )
        if self.safe_time_gap_s < 0.0:
            raise ValueError(f"AccParams.safe_time_gap_s = {self.safe_time_gap_s} must be >= 0")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"AccParams.{name} = {getattr(self, name)} must be > 0")
        if not self.accel_min_mps2 < 0.0:
            raise ValueError(f"AccParams.accel_min_mps2 = {self.accel_min_mps2} must be < 0")
        if self.emergency_decel_mps2 < -self.accel_min_mps2:
            raise ValueError(
                f"AccParams.emergency_decel_mps2 = {self.emergency_decel_mps2} must be >= "
                f"-accel_min_mps2 = {-self.accel_min_mps2}"
            )
        if self.standstill_gap_m < self.safe_standstill_gap_m:
            raise ValueError(
                f"AccParams.standstill_gap_m = {self.standstill_gap_m} must be >= "
                f"safe_standstill_gap_m = {self.safe_standstill_gap_m}"
            )
        if not 0.0 < self.osqp_alpha < 2.0:
            raise ValueError(
                f"AccParams.osqp_alpha = {self.osqp_alpha} must be in (0, 2) (ADMM relaxation)"
            )
        if self.max_iter < 1:
            raise ValueError(f"AccParams.max_iter = {self.max_iter} must be >= 1")

    def desired_gap_m(self, speed_mps: float) -> float:
        """The gap to keep behind a lead, d0 + h v [m]."""
        return self.standstill_gap_m + self.time_gap_s * speed_mps

    def safe_gap_m(self, speed_mps: float) -> float:
        """The gap never to undercut (soft QP constraint) [m]."""
        return self.safe_standstill_gap_m + self.safe_time_gap_s * speed_mps


@dataclass(frozen=True)
class LeadState:
    """The vehicle ahead in the ego lane.

    gap_m: bumper-to-bumper distance [m]; speed_mps: its speed [m/s];
    accel_mps2: its acceleration [m/s^2] (negative when braking).
    """

    gap_m: float
    speed_mps: float
    accel_mps2: float = 0.0


@dataclass(frozen=True)
class AccResult:
    """One ACC tick.

    accel_cmd_mps2: commanded acceleration [m/s^2].
    status: solver outcome (``AccStatus.SOLVED`` when the QP was solved).
    source: which layer produced the command.
    mode: QP cost structure used this tick.
    iterations: OSQP iterations (0 when the QP was not run).
    solve_time_s: wall time of the QP update and solve incl. glue [s].
    required_decel_mps2: constant deceleration needed to stop behind the lead [m/s^2].
    time_to_collision_s: gap / closing speed at constant speeds [s] (inf when not closing).
    plan_x, plan_v0_mps, plan_gap0_m, plan_lead_rel_m, plan_n_steps: the raw QP solution and
        what is needed to read it; use the properties predicted_gap_m / predicted_speed_mps /
        predicted_accel_mps2 (k = 0..N, empty when the QP failed) and max_slack_m.
    """

    accel_cmd_mps2: float
    status: AccStatus
    source: AccSource
    mode: AccMode
    iterations: int
    solve_time_s: float
    required_decel_mps2: float = 0.0
    time_to_collision_s: float = math.inf
    # the raw plan; the predicted_* views are computed on first access (keeps the tick cheap)
    plan_x: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    plan_v0_mps: float = 0.0
    plan_gap0_m: float | None = None
    plan_lead_rel_m: np.ndarray | None = field(default=None, repr=False)
    plan_n_steps: int = 0

    @property
    def success(self) -> bool:
        """True when the command comes from a solved QP."""
        return self.status.success

    @cached_property
    def _n1(self) -> int:
        return self.plan_n_steps + 1 if self.plan_x.size else 0

    @cached_property
    def predicted_speed_mps(self) -> np.ndarray:
        """Planned speed, k = 0..N [m/s] (empty when the QP failed)."""
        n1 = self._n1
        return self.plan_x[n1 : 2 * n1] + self.plan_v0_mps

    @cached_property
    def predicted_accel_mps2(self) -> np.ndarray:
        """Planned acceleration, k = 0..N [m/s^2] (empty when the QP failed)."""
        n1 = self._n1
        return self.plan_x[2 * n1 : 3 * n1]

    @cached_property
    def predicted_gap_m(self) -> np.ndarray:
        """Planned gap to the predicted lead, k = 0..N [m] (empty without a lead or plan)."""
        if self.plan_lead_rel_m is None or self.plan_gap0_m is None or not self._n1:
            return np.zeros(0)
        gap = np.empty(self._n1)
        gap[0] = self.plan_gap0_m
        gap[1:] = self.plan_lead_rel_m - self.plan_x[1 : self._n1]
        return gap

    @cached_property
    def max_slack_m(self) -> float:
        """Largest safe-gap slack in the plan [m] (0 when the safe gap is kept)."""
        n1 = self._n1
        slacks = self.plan_x[3 * n1 + n1 - 1 :]  # absent when the reduced QP was solved
        return float(slacks.max()) if slacks.size else 0.0


_RESULT_FIELDS = tuple(f.name for f in fields(AccResult))


def _new_result(*values: object) -> AccResult:
    """An ``AccResult`` from all its fields in declaration order, without the frozen
    dataclass's per-field ``object.__setattr__`` (~3 us of the ~20 us of Python per tick)."""
    result = object.__new__(AccResult)
    result.__dict__.update(zip(_RESULT_FIELDS, values, strict=True))
    return result


def braking_jerk_limit_mps3(
    params: AccParams, speed_mps: float | np.ndarray
) -> float | np.ndarray:
    """Speed-dependent braking-jerk limit (positive) [m/s^3]: linear from the standstill value
    to the high-speed value at ``brake_jerk_speed_mps``, constant above."""
    return np.interp(
        speed_mps,
        (0.0, params.brake_jerk_speed_mps),
        (params.brake_jerk_standstill_mps3, params.brake_jerk_high_speed_mps3),
    )


def required_decel_mps2(
    ego_speed_mps: float, lead: LeadState, margin_m: float
) -> float:
    """Constant ego deceleration (positive) [m/s^2] that ends behind the lead with ``margin_m``.

    The lead keeps its current acceleration if braking (until it stops) or its speed otherwise.
    Returns ``inf`` when the gap is already below the margin and the ego is still closing.
    """
    v = max(ego_speed_mps, 0.0)
    vl = max(lead.speed_mps, 0.0)
    room = lead.gap_m - margin_m
    al = min(lead.accel_mps2, 0.0)
    if room <= 0.0:
        closing = v > vl or (v > 0.0 and al < 0.0)
        return math.inf if closing else 0.0
    b_closing = (v - vl) ** 2 / (2.0 * room) if v > vl else 0.0
    if al >= -1e-9:
        return b_closing
    # braking lead: it stops after t_l, having covered vl^2 / (2 |al|)
    t_l = vl / -al
    b_stop = v * v / (2.0 * (room + vl * vl / (2.0 * -al)))
    b = b_stop
    if v > vl:
        # the gap is smallest when the speeds meet; if that happens before the lead stops, the
        # relative deceleration b - |al| must absorb the closing speed within the room
        b1 = -al + b_closing
        t_meet = 2.0 * room / (v - vl)
        if t_meet <= t_l:
            b = max(b, b1)
    return b


def time_to_collision_s(ego_speed_mps: float, lead: LeadState) -> float:
    """Gap over closing speed at constant speeds [s]; ``inf`` when the gap is not closing."""
    closing = ego_speed_mps - lead.speed_mps
    if closing <= 0.0:
        return math.inf
    return max(lead.gap_m, 0.0) / closing


class _QpSlot:
    """One OSQP problem of the controller (full or reduced) and its per-solver state.

    ``nz`` / ``m`` are the leading variables and rows of the full formulation this problem
    keeps; q, l, u are views of the controller's full vectors, P's values a prefix of the full
    values (the dropped slack columns are the last ones of P).
    """

    __slots__ = (
        "solver", "nz", "m", "q", "l", "u", "P_follow", "P_cruise", "mode", "max_iter",
        "dual_shift",
    )

    def __init__(self, ctrl: AccController, nz: int, m: int, settings: dict[str, object]) -> None:
        self.nz = nz
        self.m = m
        self.q = ctrl._q[:nz]
        self.l = ctrl._l[:m]
        self.u = ctrl._u[:m]
        P = ctrl._P[:nz, :nz].tocsc()
        nnz = int(P.nnz)
        if not (
            np.array_equal(P.indices, ctrl._P.indices[:nnz])
            and np.array_equal(P.indptr, ctrl._P.indptr[: nz + 1])
        ):
            raise AssertionError("the reduced P is not a prefix of the full P")
        self.P_follow = ctrl._P_follow[:nnz]
        self.P_cruise = ctrl._P_cruise[:nnz]
        self.mode = AccMode.FOLLOW
        self.dual_shift = ctrl._dual_shift[:m]
        self.max_iter = int(settings["max_iter"])  # type: ignore[call-overload]
        self.solver = QpSolver(
            P, np.zeros(nz), ctrl._A[:m, :nz].tocsc(), self.l, self.u, **settings
        )


class AccController:
    """Linear-MPC ACC. Builds the OSQP problem once; each :meth:`step` updates q, l, u only."""

    def __init__(self, params: AccParams | None = None) -> None:
        self.params = params if params is not None else AccParams()
        p = self.params
        n_steps = p.horizon_steps
        self._n = n_steps
        self._build_index()
        self._build_matrices()
        self._P_follow, self._P_cruise = self._cost_values()
        self._precompute()
        settings = dict(
            verbose=False,
            warm_starting=True,
            polishing=False,
            max_iter=p.max_iter,
            eps_abs=p.eps_abs,
            eps_rel=p.eps_rel,
            check_termination=5,
            adaptive_rho=True,
            adaptive_rho_interval=10,
            rho=p.osqp_rho,
            alpha=p.osqp_alpha,
        )
        # the full QP (safe-gap rows and their slacks) and the reduced one without them: the
        # slacks are the last variables and the gap/slack rows the last rows, so the reduced
        # problem's data are prefixes (views) of the full vectors and of P's values
        self._full = _QpSlot(self, self._nz, self._m, settings)
        self._reduced = _QpSlot(self, self._nz_reduced, self._row_gap, settings)
        self._slot = self._full
        self._warm = p.warm_start
        self._reduce = p.reduce_inactive_gap_rows
        self._have_good = False
        self._last_x = np.zeros(self._nz)
        self._in_emergency = False
        self._last_cmd = 0.0

    @property
    def _solver(self) -> QpSolver:
        """The OSQP handle of the full problem (kept for introspection and tests)."""
        return self._full.solver

    # ----------------------------------------------------------------- formulation
    def _build_index(self) -> None:
        n = self._n
        self._i_s = np.arange(0, n + 1)
        self._i_v = np.arange(n + 1, 2 * (n + 1))
        self._i_a = np.arange(2 * (n + 1), 3 * (n + 1))
        self._i_u = np.arange(3 * (n + 1), 3 * (n + 1) + n)
        self._i_e = np.arange(3 * (n + 1) + n, 3 * (n + 1) + 2 * n)
        self._nz = 3 * (n + 1) + 2 * n
        self._nz_reduced = 3 * (n + 1) + n  # without the slacks (the last n variables)

    def _build_matrices(self) -> None:
        p = self.params
        n = self._n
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
        put(r, self._i_s[0], 1.0)
        put(r + 1, self._i_v[0], 1.0)
        put(r + 2, self._i_a[0], 1.0)
        r += 3
        self._row_dyn = r
        for k in range(n):
            s0, s1 = self._i_s[k], self._i_s[k + 1]
            v0, v1 = self._i_v[k], self._i_v[k + 1]
            a0, a1 = self._i_a[k], self._i_a[k + 1]
            u = self._i_u[k]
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
        self._row_acc = r
        for k in range(1, n + 1):
            put(r, self._i_a[k], 1.0)
            r += 1
        self._row_spd = r
        for k in range(1, n + 1):
            put(r, self._i_v[k], 1.0)
            r += 1
        self._row_jerk = r
        for k in range(n):
            put(r, self._i_u[k], 1.0)
            r += 1
        self._row_gap = r
        for k in range(1, n + 1):
            # s_k + h_s v_k - eps_k <= sL_k - d_s
            put(r, self._i_s[k], 1.0)
            put(r, self._i_v[k], p.safe_time_gap_s)
            put(r, self._i_e[k - 1], -1.0)
            r += 1
        self._row_eps = r
        for k in range(n):
            put(r, self._i_e[k], 1.0)
            r += 1
        self._m = r
        self._A = sp.csc_matrix((vals, (rows, cols)), shape=(self._m, self._nz))
        self._A.sort_indices()
        self._l = np.zeros(self._m)
        self._u = np.zeros(self._m)
        self._l[self._row_eps :] = 0.0
        self._u[self._row_eps :] = OSQP_INFTY
        self._l[self._row_gap : self._row_eps] = -OSQP_INFTY
        self._u[self._row_gap : self._row_eps] = OSQP_INFTY

    def _stage_weights(self) -> np.ndarray:
        """Tracking weight per step k = 1..N (terminal step heavier)."""
        w = np.ones(self._n)
        w[-1] = self.params.terminal_weight
        return w

    def _cost_values(self) -> tuple[np.ndarray, np.ndarray]:
        """Builds the fixed upper-triangular sparsity of P and its values in both modes."""
        p = self.params
        n = self._n
        wk = self._stage_weights()
        h = p.time_gap_s
        entries_f: dict[tuple[int, int], float] = {}
        entries_c: dict[tuple[int, int], float] = {}

        def add(d: dict[tuple[int, int], float], i: int, j: int, v: float) -> None:
            key = (min(i, j), max(i, j))
            d[key] = d.get(key, 0.0) + v

        for k in range(1, n + 1):
            s, v, a = self._i_s[k], self._i_v[k], self._i_a[k]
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
                add(d, self._i_u[k], self._i_u[k], 2 * p.w_jerk)
                add(d, self._i_e[k], self._i_e[k], 2 * p.slack_weight)
        # s_0, v_0, a_0 are fixed by equality rows: explicit zeros keep P's pattern complete
        for i in (self._i_s[0], self._i_v[0], self._i_a[0]):
            for d in (entries_f, entries_c):
                add(d, i, i, 0.0)
        keys = sorted(entries_f, key=lambda ij: (ij[1], ij[0]))  # CSC order: column, then row
        rows = np.array([ij[0] for ij in keys])
        cols = np.array([ij[1] for ij in keys])
        vf = np.array([entries_f[ij] for ij in keys])
        vc = np.array([entries_c[ij] for ij in keys])
        indptr = np.searchsorted(cols, np.arange(self._nz + 1))
        self._P = sp.csc_matrix((vf.copy(), rows, indptr), shape=(self._nz, self._nz))
        return vf, vc

    # ----------------------------------------------------------------- per tick
    def _precompute(self) -> None:
        """Constant per-tick data: time grid, slices, the fixed parts of q, l, u."""
        p = self.params
        n = self._n
        self._t_k = p.dt_s * np.arange(1, n + 1)
        self._sl_s = slice(1, n + 1)
        self._sl_v = slice(n + 2, 2 * n + 2)
        self._sl_a = slice(2 * n + 3, 3 * n + 3)
        self._sl_e = slice(4 * n + 3, 5 * n + 3)
        ra, rs, rj, rg = self._row_acc, self._row_spd, self._row_jerk, self._row_gap
        self._r_acc = slice(ra, ra + n)
        self._r_spd = slice(rs, rs + n)
        self._r_jerk = slice(rj, rj + n)
        self._r_gap = slice(rg, rg + n)
        self._q = np.zeros(self._nz)
        self._q[self._sl_e] = p.slack_weight_linear
        self._u[self._r_jerk] = p.jerk_max_mps3
        wk = self._stage_weights()
        self._q_gap_s = -2.0 * wk * p.w_gap
        self._q_gap_v = -2.0 * wk * p.w_gap * p.time_gap_s
        self._q_rel_v = -2.0 * wk * p.w_rel_speed
        self._q_set_v = -2.0 * wk * p.w_speed
        self._up_gap = self._u[self._r_gap]  # a view: the safe-gap rows' upper bounds
        # a lead that does not stop within the horizon: [q(s~_1..N), q(v~_0), q(v~_1..N),
        # up_gap, rel] = M (gap, vL - v0, v0, 1, aL) with rel_k = gap + t_k (vL - v0) +
        # aL t_k^2 / 2 and vL_k - v0 = (vL - v0) + aL t_k (see _fill_lead_terms)
        t = self._t_k
        ones = np.ones(n)
        zeros = np.zeros(n)
        rel_rows = np.column_stack((ones, t, zeros, zeros, 0.5 * t * t))
        c_rows = rel_rows - np.array((0.0, 0.0, p.time_gap_s, p.standstill_gap_m, 0.0))
        qs_rows = self._q_gap_s[:, None] * c_rows
        qv_rows = self._q_gap_v[:, None] * c_rows
        qv_rows[:, 1] += self._q_rel_v
        qv_rows[:, 4] += self._q_rel_v * t
        gap_rows = rel_rows - np.array(
            (0.0, 0.0, p.safe_time_gap_s, p.safe_standstill_gap_m, 0.0)
        )
        self._lead_affine = np.ascontiguousarray(
            np.vstack((qs_rows, np.zeros((1, 5)), qv_rows, gap_rows, rel_rows))
        )
        self._horizon_end_s = float(t[-1])
        self._zeros_x = np.zeros(self._nz)
        self._zeros_y = np.zeros(self._m)
        # the multipliers of the gap and slack rows while the gap rows are inactive: 0 on the
        # gap rows, and on the rows eps_k >= 0 (at their bound) the value that cancels the
        # linear slack cost: the warm start when the full problem takes over from the reduced
        self._y_inactive_gap = np.zeros(self._m)
        self._y_inactive_gap[self._row_eps :] = -p.slack_weight_linear
        # y[_dual_shift] moves every row's multiplier one step along the horizon (the last
        # step's repeated; the initial-state rows stay); a prefix serves the reduced problem
        shift = np.arange(self._m)
        d0, d1 = self._row_dyn, self._row_acc
        shift[d0 : d1 - 3] += 3
        for lo in (self._row_acc, self._row_spd, self._row_jerk, self._row_gap, self._row_eps):
            shift[lo : lo + n - 1] += 1
        self._dual_shift = shift
        # x = _resim (a0, u_0..u_(N-1)): the plan from the measured state (s~_0 = v~_0 = 0,
        # a_0 = a0) under the jerks u by the exact triple integrator, slacks 0 ("inputs" warm
        # start); _u_shift_idx picks the last plan's jerks one step on (the last one held)
        dt = p.dt_s
        step_a = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        step_b = np.array([dt**3 / 6.0, 0.5 * dt * dt, dt])
        resim = np.zeros((self._nz, n + 1))
        phi = np.eye(3)
        gam = np.zeros((3, n))
        for k in range(n + 1):
            for i, block in enumerate((self._i_s, self._i_v, self._i_a)):
                resim[block[k], 0] = phi[i, 2]  # only a0 is non-zero in the initial state
                resim[block[k], 1:] = gam[i]
            if k < n:
                phi = step_a @ phi
                gam = step_a @ gam
                gam[:, k] += step_b
        resim[self._i_u, 1 + np.arange(n)] = 1.0
        self._resim = resim
        self._u_shift_idx = np.minimum(self._i_u + 1, self._i_u[-1])
        # the same with the shift folded in: x = _resim_u u_last + a0 _resim_a0 (u_last: the
        # last plan's jerks, a contiguous slice, no gather)
        shift_u = np.zeros((n, n))
        shift_u[np.arange(n), self._u_shift_idx - self._i_u[0]] = 1.0
        self._resim_u = np.ascontiguousarray(resim[:, 1:] @ shift_u)
        self._resim_a0 = np.ascontiguousarray(resim[:, 0])
        self._sl_u = slice(int(self._i_u[0]), int(self._i_u[-1]) + 1)
        self._e_shift_idx = np.minimum(self._i_e + 1, self._i_e[-1])
        self._last_y = np.zeros(self._m)
        self._bounds_relaxed = True  # forces the first fill
        self._lo_jerk = self._l[self._r_jerk]  # a view
        self._jb_now = math.nan  # forces the first fill
        self._acc_lo1 = p.accel_min_mps2  # the first step's acceleration bounds (floats)
        self._acc_hi1 = p.accel_max_mps2
        self._l[1] = self._u[1] = 0.0  # v~_0 = 0: deviation from the current speed

    def _reachable_bounds(
        self, v0: float, a0: float, jb: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Lowest/highest reachable speed [m/s] and acceleration [m/s^2], k = 1..N, under the
        jerk limits: the hard bounds are relaxed to these so the QP is always feasible."""
        p = self.params
        dt = p.dt_s
        t = self._t_k
        a_lo = np.maximum(a0 - jb * t, min(p.accel_min_mps2, a0))
        a_hi = np.minimum(a0 + p.jerk_max_mps3 * t, max(p.accel_max_mps2, a0))
        # trapezoidal integration: v_k = v0 + dt (sum_{i<=k} a_i - a_k / 2 + a0 / 2)
        v_lo = (v0 + 0.5 * dt * a0) + dt * (np.cumsum(a_lo) - 0.5 * a_lo)
        v_hi = (v0 + 0.5 * dt * a0) + dt * (np.cumsum(a_hi) - 0.5 * a_hi)
        return v_lo, v_hi, a_lo, a_hi

    def _braking_jerk(self, speed_mps: float) -> float:
        """Braking-jerk limit (positive) [m/s^3] at ``speed_mps`` (scalar fast path)."""
        p = self.params
        f = min(max(speed_mps / p.brake_jerk_speed_mps, 0.0), 1.0)
        return p.brake_jerk_standstill_mps3 + f * (
            p.brake_jerk_high_speed_mps3 - p.brake_jerk_standstill_mps3
        )

    def _set_state_bounds(self, v0: float, a0: float, v_set: float) -> float:
        """Acceleration, speed and jerk bounds of this tick into l/u.

        The comfort bounds are relaxed only where the measured state makes them unreachable
        (acceleration outside the limits, overspeed that braking cannot remove at once, a
        standstill the jerk limit cannot hold), which keeps the QP feasible by construction.
        Scalar checks decide whether the relaxation is needed; the common case costs three
        slice fills.
        """
        p = self.params
        lo, up = self._l, self._u
        jb = self._braking_jerk(v0)
        # the jerk bound of the first step is the one applied; later steps use it too, which is
        # conservative while braking (the limit grows as the speed falls); constant above
        # brake_jerk_speed_mps, so the fill is skipped while it does not change
        if jb != self._jb_now:
            self._lo_jerk.fill(-jb)
            self._jb_now = jb
        ju = p.jerk_max_mps3
        relax = not (p.accel_min_mps2 <= a0 <= p.accel_max_mps2)
        # peak of the hardest-braking speed (it still rises while a > 0) and dip of the
        # hardest-accelerating speed (it still falls while a < 0), plus a discretisation margin
        v_peak_lo = v0 + max(a0, 0.0) ** 2 / (2.0 * jb) + 0.05
        v_dip_hi = v0 - min(a0, 0.0) ** 2 / (2.0 * ju) - 0.05
        # speed cap: the set speed, or, above it, the highest speed the hardest braking still
        # passes through (a cap at v_set itself would force maximal braking)
        v_cap = max(v_set, v_peak_lo)
        up[self._r_spd] = v_cap - v0
        relax = relax or v_dip_hi < 0.0
        if not relax:
            lo[self._r_spd] = -v0
            if self._bounds_relaxed:
                lo[self._r_acc] = p.accel_min_mps2
                up[self._r_acc] = p.accel_max_mps2
                self._bounds_relaxed = False
            self._acc_lo1 = p.accel_min_mps2
            self._acc_hi1 = p.accel_max_mps2
            return v_cap
        _, v_hi, a_lo, a_hi = self._reachable_bounds(v0, a0, jb)
        acc_lo = lo[self._r_acc]
        acc_hi = up[self._r_acc]
        np.minimum(p.accel_min_mps2, a_hi, out=acc_lo)
        np.maximum(p.accel_max_mps2, a_lo, out=acc_hi)
        self._acc_lo1 = float(acc_lo[0])
        self._acc_hi1 = float(acc_hi[0])
        # where even the fastest motion dips below 0 the car really just stops; a margin below
        # that single trajectory keeps the feasible set from collapsing onto it (OSQP cannot
        # converge on a degenerate set)
        lo[self._r_spd] = np.minimum(0.0, v_hi - p.standstill_speed_margin_mps) - v0
        self._bounds_relaxed = True
        return v_cap

    def _lead_path(self, lead: LeadState, v0: float) -> tuple[np.ndarray, np.ndarray]:
        """The lead's predicted position relative to cruising at v0, ``sL_k - v0 t_k`` [m]
        (k = 1..N), and the relative-speed gradient term of q (``-2 w_rel (vL_k - v0)``)."""
        t = self._t_k
        vl0 = max(lead.speed_mps, 0.0)
        al = min(lead.accel_mps2, 0.0)
        if al < -1e-9:
            # braking: constant deceleration until it stops
            tc = np.minimum(t, vl0 / -al)
            rel = lead.gap_m + tc * (vl0 + 0.5 * al * tc) - v0 * t
            return rel, self._q_rel_v * (vl0 + al * tc - v0)
        rel = t * (vl0 - v0)
        rel += lead.gap_m
        return rel, (vl0 - v0) * self._q_rel_v

    def _fill_lead_terms(self, lead: LeadState, v0: float) -> np.ndarray:
        """Writes this tick's lead-dependent data (q of s~_k and v~_k, the safe-gap rows'
        upper bounds) and returns the lead's relative path ``sL_k - v0 t_k``.

        The gradient of ``w_gap (c_k - s~_k - h v~_k)^2 + w_rel (v~_k - (vL_k - v0))^2``
        (P holds the quadratic part) with ``c_k = rel_k - d0 - h v0``. Unless the lead stops
        within the horizon (constant speed, or braking that does not reach 0 by t_N)
        everything is affine in (gap, vL - v0, v0, 1, aL): one product with a precomputed
        matrix instead of eight vector operations.
        """
        p = self.params
        q = self._q
        al = min(lead.accel_mps2, 0.0)
        vl0 = max(lead.speed_mps, 0.0)
        if al >= -1e-9 or vl0 + al * self._horizon_end_s >= 0.0:
            if al >= -1e-9:
                al = 0.0
            z = np.dot(self._lead_affine, np.array((lead.gap_m, vl0 - v0, v0, 1.0, al)))
            n = self._n
            q[1 : 2 * n + 2] = z[: 2 * n + 1]
            self._up_gap[:] = z[2 * n + 1 : 3 * n + 1]
            return z[3 * n + 1 :]
        rel, dv_rel = self._lead_path(lead, v0)
        np.subtract(rel, p.safe_standstill_gap_m + v0 * p.safe_time_gap_s, out=self._up_gap)
        c = rel - (p.standstill_gap_m + v0 * p.time_gap_s)
        np.multiply(self._q_gap_s, c, out=q[self._sl_s])
        qv = q[self._sl_v]
        np.multiply(self._q_gap_v, c, out=qv)
        qv += dv_rel
        return rel

    def _gap_rows_inactive(self, up_gap: np.ndarray, v0: float, a0: float, v_cap: float) -> bool:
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
        n = self._n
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

    def reset(self) -> None:
        """Forget the warm start and the emergency latch (e.g. after a disengagement)."""
        for slot in (self._full, self._reduced):
            slot.solver.warm_start(x=self._zeros_x[: slot.nz], y=self._zeros_y[: slot.m])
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

        q = self._q
        lo = self._l
        up = self._u
        lo[2] = up[2] = a0
        v_cap = self._set_state_bounds(v0, a0, v_set)
        rel = None
        slot = self._reduced if self._reduce else self._full
        if lead is not None:
            rel = self._fill_lead_terms(lead, v0)
            up_gap = self._up_gap
            if self._reduce and not self._gap_rows_inactive(up_gap, v0, a0, v_cap):
                slot = self._full
        else:
            q[self._sl_s] = 0.0
            q[self._sl_v] = self._q_set_v * (v_set - v0)
            if not self._reduce:
                up[self._r_gap] = OSQP_INFTY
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
            solver.warm_start(x=self._zeros_x[: slot.nz], y=self._zeros_y[: slot.m])
        elif self._have_good and not switched:
            # the last plan's jerks one step on, the states re-simulated from the measured
            # state, the multipliers one step on
            x_ws = np.dot(self._resim_u[: slot.nz], self._last_x[self._sl_u])
            x_ws += a0 * self._resim_a0[: slot.nz]
            if slot.nz > self._nz_reduced:
                # the slacks one step on (zeros in the resimulation would restart an
                # active slack from nothing: 25-55 iterations after a cut-in)
                np.take(self._last_x, self._e_shift_idx, out=x_ws[self._nz_reduced :])
            solver.warm_start(x_ws, self._last_y[slot.dual_shift])
        solver.update_vectors(slot.q, slot.l, slot.u)
        status_val, iterations, objective, x = solver.solve_raw()
        status = _OSQP_STATUS.get(status_val, AccStatus.SOLVER_ERROR)
        accel = x[self._sl_a.start]  # a_1: the acceleration the first step ends with
        if status is AccStatus.SOLVED and not math.isfinite(objective + accel):
            status = AccStatus.NONFINITE_SOLUTION
        if status is not AccStatus.SOLVED:
            # the iterate of a failed solve is no warm start: restart cold next tick
            self._have_good = False
            solver.warm_start(x=self._zeros_x[: slot.nz], y=self._zeros_y[: slot.m])
            return self._fallback(v0, a0, lead, status, iterations, t0, mode)
        self._last_x = x
        self._have_good = True
        self._last_y = solver.dual()
        # the first planned acceleration, clamped to this tick's hard bounds: OSQP meets them
        # only to its tolerance, and the command itself must respect the limits exactly
        dt = p.dt_s
        a_min_k = max(self._acc_lo1, a0 - self._jb_now * dt)
        a_max_k = min(self._acc_hi1, a0 + p.jerk_max_mps3 * dt)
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
            self._n,
        )

    def _switch_to(self, slot: _QpSlot) -> None:
        """Make ``slot`` the active problem; it is warm-started from the other problem's last
        solution (the slack variables and the gap/slack duals are 0 when they come from the
        reduced problem, and dropped when going to it)."""
        prev = self._slot
        self._slot = slot
        if not (self._warm and self._have_good):
            slot.solver.warm_start(x=self._zeros_x[: slot.nz], y=self._zeros_y[: slot.m])
            return
        x = np.zeros(self._nz)
        x[: prev.nz] = self._last_x[: prev.nz]
        y = self._y_inactive_gap.copy()
        y[: prev.m] = prev.solver.dual()[: prev.m]
        y = y[self._dual_shift]  # one step on, as on every other tick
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
