"""Typed results of turning a CIM decision into drivable runs."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from maneuvers import Trajectory
from ssti_plan.drive_plan import DriveRun


class BehaviorStatus(StrEnum):
    """What happened when a behaviour was planned (the caller acts on it)."""

    OK = "ok"
    SOLVER_FAILED = "solver_failed"   # the NMPC / OCP did not converge
    INFEASIBLE = "infeasible"         # solved, but the feasibility check found violations
    COLLISION = "collision"           # solved, but the collision check hits an obstacle
    NO_ROUTE = "no_route"             # the reroute found no route
    INVALID = "invalid"               # the request cannot be planned (bad geometry)


@dataclass(frozen=True, eq=False)
class BehaviorPlan:
    """The runs of one behaviour, in driving order, or a typed failure.

    status / success; runs: the drive runs (empty on failure); trajectory: the maneuver's
    time-parametrised trajectory (rear axle, world frame) when there is one; solve_time_s:
    solver time [s]; message: what happened (the failure's reason); detail: the maneuver
    kind (``u_turn`` / ``k_turn`` with its phase count, ...).
    """

    status: BehaviorStatus
    runs: tuple[DriveRun, ...] = ()
    trajectory: Trajectory | None = None
    solve_time_s: float = 0.0
    message: str = ""
    detail: str = ""

    def __post_init__(self) -> None:
        if (self.status is BehaviorStatus.OK) != bool(self.runs):
            raise ValueError("BehaviorPlan: runs must be present exactly when status is OK")

    @property
    def success(self) -> bool:
        return self.status is BehaviorStatus.OK


def failed(status: BehaviorStatus, message: str, solve_time_s: float = 0.0,
           trajectory: Trajectory | None = None) -> BehaviorPlan:
    """A failed behaviour plan (no runs)."""
    return BehaviorPlan(status, (), trajectory, solve_time_s, message)
