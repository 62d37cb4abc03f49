"""What a closed-loop run produced (:class:`RunResult`, its JSON form in docs/scenarios.md) and
how it ended (the ``OUTCOME_*`` names)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rndf import RoadNetwork
from ssti_plan.behaviors.receding import RecedingStats
from ssti_plan.drive_plan import DrivePlan
from ssti_plan.messages import Event
from ssti_plan.sim.metrics import RunMetrics

OUTCOME_COMPLETED = "completed"
"""The mission's finish (or ``stop_after_checkpoints``) was reached."""
OUTCOME_UNREACHABLE = "unreachable"
"""Route Management found no route to the next checkpoint around the blocked points: the run
ended there (``RunResult.unreachable`` names the leg and the excluded points)."""
OUTCOME_TIME_LIMIT = "time_limit"
"""The simulated time limit ended the run before the finish."""


@dataclass
class RunResult:
    """Everything a run produced (see docs/scenarios.md for the JSON form)."""

    completed: bool
    checkpoints_reached: list[str]
    events: list[Event]
    collisions: int
    road_violations: int
    max_curvature_ratio: float
    planned_curvature_ratio: float
    min_clearance_m: float
    sim_time_s: float
    wall_time_s: float
    worst_plan_tick_s: float
    vehicle: dict[str, float]
    trace: np.ndarray  # rows t, x, y, yaw, v, steer, accel, gear(+1/-1/0), behaviour, lat err
    behaviors: list[str]
    obstacles: list[tuple[float, str, float, float, float, float, float]]
    plan: DrivePlan
    network: RoadNetwork
    expectations_met: bool | None = None
    expectation_failures: list[str] = field(default_factory=list)
    worst_cim_tick_s: float = 0.0
    cim_curvature_ratio: float = 0.0
    turnaround_plan_s: list[float] = field(default_factory=list)
    outcome: str = ""
    unreachable: dict[str, Any] | None = None
    metrics: RunMetrics | None = None  # the strict post-hoc metrics (ssti_plan/sim/metrics/)
    safety_interventions: int = 0  # the safety monitor's emergency stops
    plans: dict[str, Any] | None = None  # the CIM's verified / rejected plans (verify.py)
    receding: dict[str, Any] | None = None  # the receding lane-change ticks (receding.py)

    def __post_init__(self) -> None:
        if not self.outcome:
            self.outcome = OUTCOME_COMPLETED if self.completed else OUTCOME_TIME_LIMIT

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "outcome": self.outcome,
            "completed": self.completed,
            "checkpoints_reached": self.checkpoints_reached,
            "events": [{"t": round(e.t_s, 3), "kind": e.kind, "where": e.where,
                        "detail": e.detail} for e in self.events],
            "collisions": self.collisions,
            "road_violations": self.road_violations,
            "max_curvature_ratio": round(self.max_curvature_ratio, 4),
            "planned_curvature_ratio": round(self.planned_curvature_ratio, 4),
            "min_clearance_m": None if math.isinf(self.min_clearance_m)
            else round(self.min_clearance_m, 3),
            "sim_time_s": round(self.sim_time_s, 3),
            "wall_time_s": round(self.wall_time_s, 3),
            "real_time_factor": round(self.real_time_factor, 2),
            "worst_plan_tick_s": round(self.worst_plan_tick_s, 5),
            "worst_cim_tick_s": round(self.worst_cim_tick_s, 5),
            "cim_curvature_ratio": round(self.cim_curvature_ratio, 4),
            "turnaround_plan_s": [round(x, 4) for x in self.turnaround_plan_s],
            "safety_interventions": self.safety_interventions,
            "plans": self.plans if self.plans is not None else
            {"released": 0, "rejected": 0, "runs_checked": 0, "warnings": 0, "rejections": []},
            "receding": self.receding if self.receding is not None else RecedingStats().as_dict(),
            "vehicle": self.vehicle,
        }
        if self.unreachable is not None:
            out["unreachable"] = self.unreachable
        if self.metrics is not None:
            out["metrics"] = self.metrics.to_json()
        if self.expectations_met is not None:
            out["expectations_met"] = self.expectations_met
            out["expectation_failures"] = self.expectation_failures
        return out
