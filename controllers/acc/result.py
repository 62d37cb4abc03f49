"""What one ACC tick returns: ``AccResult`` with its status, source and QP mode, and a view of
the planned gap, speed and acceleration."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np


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
