"""CommonRoad's drivability checker as the second judge of a solution: the start state, the
kinematic feasibility with its KS model, the road boundary, the recorded obstacles and the goal
(the tests of tests/interop that judge solutions share it)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

import pytest


def checker() -> Any:
    """commonroad_dc's solution checker, or a skip saying why it cannot import."""
    try:
        return importlib.import_module("commonroad_dc.feasibility.solution_checker")
    except ImportError as exc:
        pytest.skip(f"the CommonRoad drivability checker cannot be imported ({exc}): it needs "
                    'commonroad-io < 2026 (pip install -e ".[interop]" pins it)')


@dataclass(frozen=True)
class Verdict:
    """What the drivability checker says of a solution."""

    starts_at_initial_state: bool
    feasible: bool         # KS kinematics, every step
    road_boundary_hit: bool
    obstacle_hit: bool
    goal_reached: bool

    def describe(self) -> str:
        return (f"start {'ok' if self.starts_at_initial_state else 'WRONG'}, KS "
                f"{'feasible' if self.feasible else 'INFEASIBLE'}, road boundary "
                f"{'HIT' if self.road_boundary_hit else 'clear'}, obstacles "
                f"{'HIT' if self.obstacle_hit else 'clear'}, goal "
                f"{'reached' if self.goal_reached else 'NOT reached'}")


def judge(scenario: Any, problems: Any, solution: Any) -> Verdict:
    """The checker's verdict on ``solution`` (one planning-problem solution) of ``scenario``.
    The road boundary is the default oriented rectangles (triangulation needs the non-free
    ``triangle`` package)."""
    sc = checker()
    from commonroad_dc.boundary.boundary import create_road_boundary_obstacle

    feasible = sc.solution_feasible(solution, scenario.dt, problems)
    _, road = create_road_boundary_obstacle(scenario, method="obb_rectangles")
    ego = sc._create_pp_solution_collision_object(
        problems, solution.planning_problem_solutions[0], scenario.dt)
    try:
        hit = bool(sc.obstacle_collision(scenario, problems, solution))
    except sc.CollisionException:
        hit = True
    try:
        goal = bool(sc.goal_reached(scenario, problems, solution))
    except sc.GoalNotReachedException:
        goal = False
    return Verdict(starts_at_initial_state=bool(sc.starts_at_correct_state(solution, problems)),
                   feasible=all(ok for ok, *_ in feasible.values()),
                   road_boundary_hit=bool(road.collide(ego)), obstacle_hit=hit,
                   goal_reached=goal)
