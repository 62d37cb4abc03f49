"""Typed results of the maneuver solvers."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from maneuvers.trajectory import Trajectory


class ManeuverStatus(StrEnum):
    """Outcome of one maneuver solve (the caller acts on it; nothing is raised)."""

    SOLVED = "solved"
    """Converged; the trajectory satisfies the constraints to the solver tolerance."""
    INFEASIBLE = "infeasible"
    """The solver detected (local) infeasibility, or no phase count produced a solution."""
    MAX_ITERATIONS = "max_iterations"
    """The iteration cap was hit before convergence."""
    INVALID_INPUT = "invalid_input"
    """The request holds NaN/inf or inconsistent values; the solver was not called."""
    SOLVER_ERROR = "solver_error"
    """Any other solver failure (restoration failure, evaluation error, ...)."""


@dataclass(frozen=True, eq=False)
class ManeuverResult:
    """The result of a maneuver solve.

    status: what happened (``ManeuverStatus``).
    success: ``status is SOLVED`` (a trajectory is present).
    cost: objective value at the returned point (nan when not solved).
    iterations: solver iterations (summed over attempts for multi-attempt planners).
    solve_time_s: wall time spent in the solver(s) [s].
    trajectory: the trajectory at the rear axle, or None when not solved.
    message: the solver's return status or the reason for failure.
    frenet_states: for Frenet-frame planners, the stage states ``[s, d, mu, v, steer,
        accel]`` (shape (N + 1, 6)); None otherwise.
    """

    status: ManeuverStatus
    success: bool
    cost: float
    iterations: int
    solve_time_s: float
    trajectory: Trajectory | None
    message: str = ""
    frenet_states: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.success != (self.status is ManeuverStatus.SOLVED):
            raise ValueError("ManeuverResult.success must equal (status is SOLVED)")
        if self.success and self.trajectory is None:
            raise ValueError("ManeuverResult: a successful result needs a trajectory")


def status_from_ipopt(return_status: str, success: bool) -> ManeuverStatus:
    """Map a CasADi/IPOPT/FATROP ``return_status`` string onto ``ManeuverStatus``."""
    if success:
        return ManeuverStatus.SOLVED
    s = return_status.lower()
    if "infeasib" in s:
        return ManeuverStatus.INFEASIBLE
    if "maximum_iterations" in s or "max_iter" in s or "maxiter" in s or "limited" in s:
        return ManeuverStatus.MAX_ITERATIONS
    return ManeuverStatus.SOLVER_ERROR
