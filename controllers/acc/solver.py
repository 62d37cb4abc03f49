"""The ACC's built solvers: the two OSQP problems set up once from the formulation (``AccQp``),
the full one with the safe-gap rows and the reduced one without them, and OSQP's status mapped
to ``AccStatus``."""

from __future__ import annotations

import numpy as np
import osqp

from controllers._osqp import QpSolver
from controllers.acc.params import AccParams
from controllers.acc.qp import AccQp
from controllers.acc.result import AccMode, AccStatus

OSQP_STATUS = {
    osqp.SolverStatus.OSQP_SOLVED: AccStatus.SOLVED,
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE: AccStatus.SOLVED_INACCURATE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED: AccStatus.MAX_ITER_REACHED,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE: AccStatus.PRIMAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: AccStatus.PRIMAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE: AccStatus.DUAL_INFEASIBLE,
    osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: AccStatus.DUAL_INFEASIBLE,
}


class QpProblem:
    """One OSQP problem of the controller (full or reduced) and its per-solver state.

    ``nz`` / ``m`` are the leading variables and rows of the full formulation this problem
    keeps; q, l, u are views of the formulation's full vectors (``AccQp``), P's values a prefix of the full
    values (the dropped slack columns are the last ones of P).
    """

    __slots__ = (
        "solver", "nz", "m", "q", "l", "u", "P_follow", "P_cruise", "mode", "max_iter",
        "dual_shift",
    )

    def __init__(self, qp: AccQp, nz: int, m: int, settings: dict[str, object]) -> None:
        self.nz = nz
        self.m = m
        self.q = qp.q[:nz]
        self.l = qp.lower[:m]
        self.u = qp.upper[:m]
        P = qp.P[:nz, :nz].tocsc()
        nnz = int(P.nnz)
        if not (
            np.array_equal(P.indices, qp.P.indices[:nnz])
            and np.array_equal(P.indptr, qp.P.indptr[: nz + 1])
        ):
            raise AssertionError("the reduced P is not a prefix of the full P")
        self.P_follow = qp.P_follow[:nnz]
        self.P_cruise = qp.P_cruise[:nnz]
        self.mode = AccMode.FOLLOW
        self.dual_shift = qp.dual_shift[:m]
        self.max_iter = int(settings["max_iter"])  # type: ignore[call-overload]
        self.solver = QpSolver(
            P, np.zeros(nz), qp.A[:m, :nz].tocsc(), self.l, self.u, **settings
        )


def osqp_settings(params: AccParams) -> dict[str, object]:
    """The OSQP settings of both problems (docs/controllers.md: why these values)."""
    return dict(
        verbose=False,
        warm_starting=True,
        polishing=False,
        max_iter=params.max_iter,
        eps_abs=params.eps_abs,
        eps_rel=params.eps_rel,
        check_termination=5,
        adaptive_rho=True,
        adaptive_rho_interval=10,
        rho=params.osqp_rho,
        alpha=params.osqp_alpha,
    )
