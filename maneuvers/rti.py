"""SQP real-time iteration (RTI) of a least-squares NLP: one structured QP per tick.

The lane-change NMPC's objective is a sum of squared residuals ``f(w, p) = |r(w, p)|^2``
(``maneuvers.lane_change``), so its Gauss-Newton Hessian ``2 J_r' J_r`` is positive
semidefinite and needs no multipliers. One real-time iteration linearises the constraints
``lbg <= g(w, p) <= ubg`` and the residuals at the current guess ``w`` (the previous solution
shifted by one stage, with the measured state as stage 0) and solves

    min_dw  1/2 dw' (2 J_r' J_r + eps I) dw + (2 J_r' r)' dw
    s.t.    lbg - g <= J_g dw <= ubg - g,   lbx - w <= dw <= ubx - w

The new guess is ``w + dw``. Repeating the iteration at a fixed ``p`` is a Gauss-Newton SQP
that converges to the NLP's local solution (tests: it reaches IPOPT's optimum); in the loop one
iteration per tick tracks that solution as the parameters move (Diehl, Bock, Schloeder 2005,
"A real-time iteration scheme for nonlinear optimization in optimal feedback control").

The QP keeps the NLP's stage-wise layout (``w = [z_0, u_0, ..., z_N]``, dynamics rows first
in every stage), which is the optimal-control structure HPIPM (a Riccati-based interior point
method for OCP-structured QPs) exploits: its cost grows linearly with the horizon. Measured on
the N = 50 lane change (406 variables, 563 rows, one obstacle slot), one QP from a converged
neighbour: HPIPM 0.7-0.9 ms in 7-8 iterations; OSQP (ADMM) 0.5 ms when the active set does not
change but up to 4000 iterations without converging when an obstacle row becomes active;
qpOASES 30-70 ms, DAQP 16 ms, PROXQP 4.7 ms. HPIPM is the default, the others stay selectable.

Built once: the CasADi function that returns every QP matrix in one call (fixed sparsity) and
the QP solver on that sparsity, both evaluated in preallocated buffers
(``maneuvers.fastcall``). Per tick: two buffered calls and a few vector operations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from maneuvers.fastcall import BufferedFunction

HESSIAN_REGULARISATION = 1e-8
"""Added to the Gauss-Newton Hessian's diagonal (variables no residual touches, such as the
arc length, would otherwise leave the QP's Hessian singular in their direction)."""

QP_SOLVERS = ("hpipm", "osqp", "proxqp", "qpoases")


@dataclass(frozen=True)
class RtiSettings:
    """The per-tick QP.

    qp_solver: one of ``QP_SOLVERS`` (CasADi ``conic`` plugins); max_iterations: its
    iteration cap; tolerance: HPIPM's stationarity / equality / inequality / complementarity
    tolerances (the other solvers keep their defaults).
    """

    qp_solver: str = "hpipm"
    max_iterations: int = 100
    tolerance: float = 1e-8

    def __post_init__(self) -> None:
        if self.qp_solver not in QP_SOLVERS:
            raise ValueError(f"RtiSettings.qp_solver must be one of {QP_SOLVERS}, "
                             f"got {self.qp_solver!r}")
        if self.max_iterations < 1 or not self.tolerance > 0:
            raise ValueError("RtiSettings: max_iterations >= 1 and tolerance > 0 required")


@dataclass(frozen=True)
class RtiStep:
    """One real-time iteration: the new guess ``w`` (None when the QP failed), the QP's
    multipliers of the constraint rows ``lam_g`` and of the variable bounds ``lam_x`` (None
    when it failed), the QP solver's return status and iteration count, the step norm
    ``|dw|_inf``, and the wall time of the linearisation and of the QP [s]."""

    w: np.ndarray | None
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    status: str
    qp_iterations: int
    step_inf: float
    linearise_s: float
    qp_s: float

    @property
    def ok(self) -> bool:
        return self.w is not None


def _conic_options(settings: RtiSettings) -> dict:
    opts: dict = {"error_on_fail": False, "print_time": False}
    s = settings
    if s.qp_solver == "hpipm":
        # CasADi's names of HPIPM's exit tolerances: stationarity (g), equalities (b),
        # inequalities (d), complementarity (m)
        opts["hpipm"] = {"iter_max": s.max_iterations, "res_g_max": s.tolerance,
                         "res_b_max": s.tolerance, "res_d_max": s.tolerance,
                         "res_m_max": s.tolerance}
    elif s.qp_solver == "osqp":
        opts["osqp"] = {"verbose": False, "max_iter": max(s.max_iterations, 4000),
                        "polish": False}
        opts["warm_start_primal"] = True
        opts["warm_start_dual"] = True
    elif s.qp_solver == "qpoases":
        opts.update({"printLevel": "none", "sparse": True})
    return opts


class RtiQp:
    """The Gauss-Newton QP of a least-squares NLP, built once and re-solved per tick.

    w, p: the NLP's decision and parameter symbols (SX, w in stage-wise order); residual:
    r(w, p) with f = |r|^2; g: the constraint expression; lbx / ubx: the variable bounds.
    """

    def __init__(self, w: ca.SX, p: ca.SX, residual: ca.SX, g: ca.SX,
                 lbx: np.ndarray, ubx: np.ndarray, settings: RtiSettings | None = None) -> None:
        self.settings = settings or RtiSettings()
        self.nw = int(w.numel())
        self.ng = int(g.numel())
        j_r = ca.jacobian(residual, w)
        j_g = ca.jacobian(g, w)
        hess = 2.0 * ca.mtimes(j_r.T, j_r) + HESSIAN_REGULARISATION * ca.SX.eye(self.nw)
        grad = ca.densify(2.0 * ca.mtimes(j_r.T, residual))
        fn = ca.Function("rti_qp", [w, p], [hess, grad, j_g, ca.densify(g)],
                         ["w", "p"], ["h", "q", "a", "g"])
        self._fn = BufferedFunction(fn)
        self._eval = BufferedFunction(ca.Function("rti_eval", [w, p],
                                                  [ca.densify(g), ca.sumsqr(residual)],
                                                  ["w", "p"], ["g", "f"]))
        qp = ca.conic("rti_qp_solver", self.settings.qp_solver,
                      {"h": hess.sparsity(), "a": j_g.sparsity()},
                      _conic_options(self.settings))
        self._qp = BufferedFunction(qp, sparse_inputs=True, fresh_memory=True)
        self._lbx = np.asarray(lbx, dtype=float)
        self._ubx = np.asarray(ubx, dtype=float)

    def step(self, w: np.ndarray, p: np.ndarray, lbg: np.ndarray, ubg: np.ndarray,
             lam_g0: np.ndarray | None = None, lam_x0: np.ndarray | None = None) -> RtiStep:
        """One iteration from the guess ``w`` with parameters ``p`` and constraint bounds
        ``lbg`` / ``ubg``; ``lam_g0`` / ``lam_x0`` warm-start the QP's multipliers where the
        solver takes them (the previous tick's, shifted). Never raises for numbers: a
        non-finite linearisation or a failed QP is a status."""
        t0 = time.perf_counter()
        out = self._fn({"w": w, "p": p})
        g = out["g"]
        finite = all(np.all(np.isfinite(out[k])) for k in ("h", "q", "a", "g"))
        t1 = time.perf_counter()
        if not finite:
            return RtiStep(None, None, None, "non-finite linearisation", 0, float("nan"),
                           t1 - t0, 0.0)
        args = {"h": out["h"], "g": out["q"], "a": out["a"], "lba": lbg - g, "uba": ubg - g,
                "lbx": self._lbx - w, "ubx": self._ubx - w}
        if lam_g0 is not None:
            args["lam_a0"] = lam_g0
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        sol = self._qp(args)
        t2 = time.perf_counter()
        stats = self._qp.stats()
        status = str(stats.get("return_status", ""))
        iters = int(stats.get("iter_count", 0))
        dw = sol["x"]
        if not stats.get("success", False) or not np.all(np.isfinite(dw)):
            return RtiStep(None, None, None, status or "failed", iters, float("nan"),
                           t1 - t0, t2 - t1)
        return RtiStep(w + dw, sol["lam_a"].copy(), sol["lam_x"].copy(), status, iters,
                       float(np.max(np.abs(dw))), t1 - t0, t2 - t1)

    def constraints(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """g(w, p) (a copy)."""
        return self._eval({"w": w, "p": p})["g"].copy()

    def cost(self, w: np.ndarray, p: np.ndarray) -> float:
        """The objective |r(w, p)|^2."""
        return float(self._eval({"w": w, "p": p})["f"][0])
