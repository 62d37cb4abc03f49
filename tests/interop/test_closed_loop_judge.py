"""CommonRoad scenarios run closed loop with their recorded traffic, the result written as a
CommonRoad solution and judged by CommonRoad's own drivability checker (collision with the
recorded obstacles, road boundary, kinematic feasibility with its KS vehicle model, the goal)
plus the steering angles, which its feasibility check does not look at."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.interop.data import requires_commonroad
from tests.interop.judge import judge

pytestmark = requires_commonroad

#: scenario -> (our outcome, collisions we and CommonRoad expect). Peach: the car starts at
#: 0.01 m/s inside an intersection behind a slow lead and waits; a recorded car crossing the
#: intersection (NGSIM, it does not react) drives into it at 2.2 s. Both judges see it.
EXPECTED = {
    "USA_Lanker-1_1_T-1": ("completed", 0),
    "USA_US101-3_3_T-1": ("completed", 0),
    "USA_Peach-4_8_T-1": ("completed", 1),
}


@pytest.fixture(scope="module")
def runs(commonroad_files: list[Path], tmp_path_factory: pytest.TempPathFactory):
    """Each scenario run once: (imported scenario, result, commonroad scenario, problems,
    exported trajectory, solution, solution file)."""
    from ssti_plan.config import default_config
    from ssti_plan.interop.commonroad_export import ego_trajectory, solution, write_solution
    from ssti_plan.interop.commonroad_map import read_commonroad
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.sim.simulator import Simulation

    out = {}
    cfg = default_config()
    folder = tmp_path_factory.mktemp("solutions")
    for stem in EXPECTED:
        path = next(p for p in commonroad_files if p.stem == stem)
        imp = load_commonroad_scenario(path)
        result = Simulation(imp.scenario, cfg).run()
        cr, problems = read_commonroad(path)
        st = imp.scenario.start
        t0 = problems.planning_problem_dict[imp.problem_id].initial_state.time_step
        ego = ego_trajectory(result, cr.dt, (st.x_m, st.y_m, st.yaw_rad, st.v_mps), t0,
                             cfg.vehicle.wheelbase_m)
        sol = solution(ego, cr.scenario_id, imp.problem_id)
        file = write_solution(sol, folder / f"{stem}_solution.xml")
        out[stem] = (imp, result, cr, problems, ego, sol, file)
    return out


@pytest.mark.parametrize("stem", EXPECTED)
def test_runs_to_the_goal_with_recorded_traffic(stem: str, runs) -> None:
    _, result, *_ = runs[stem]
    outcome, collisions = EXPECTED[stem]
    assert result.outcome == outcome
    assert result.collisions == collisions
    assert result.road_violations == 0   # against the real lane bounds


@pytest.mark.parametrize("stem", EXPECTED)
def test_solution_file_loads_in_commonroad_io(stem: str, runs) -> None:
    from commonroad.common.solution import CommonRoadSolutionReader, VehicleModel, VehicleType

    *_, ego, _, file = runs[stem]
    back = CommonRoadSolutionReader.open(str(file))
    (pps,) = back.planning_problem_solutions
    assert pps.vehicle_model == VehicleModel.KS and pps.vehicle_type == VehicleType.VW_VANAGON
    states = pps.trajectory.state_list
    assert len(states) == len(ego.time_step)
    assert states[-1].position == pytest.approx((ego.x_m[-1], ego.y_m[-1]))


@pytest.mark.parametrize("stem", EXPECTED)
def test_drivability_checker_agrees(stem: str, runs) -> None:
    imp, result, cr, problems, _, sol, _ = runs[stem]
    v = judge(cr, problems, sol)
    assert v.starts_at_initial_state
    assert v.feasible                                       # KS kinematics
    assert not v.road_boundary_hit                          # the road boundary never touched
    # collisions with the recorded obstacles: CommonRoad says what our simulator says
    assert v.obstacle_hit == (EXPECTED[stem][1] > 0)
    if not v.obstacle_hit:
        assert v.goal_reached


@pytest.mark.parametrize("stem", ("USA_Lanker-1_1_T-1", "USA_US101-3_3_T-1"))
def test_steering_angles_within_the_vehicle_limits(stem: str, runs) -> None:
    from ssti_plan.interop.commonroad_export import steering_violations

    *_, cr, _, ego, _, _ = runs[stem]
    assert steering_violations(ego, cr.dt) == []


def test_steering_check_catches_a_bad_angle(runs) -> None:
    from dataclasses import replace

    from ssti_plan.interop.commonroad_export import steering_violations

    *_, cr, _, ego, _, _ = runs["USA_US101-3_3_T-1"]
    bad = ego.steer_rad.copy()
    bad[10] = 1.3                                           # beyond the 1.023 rad stop
    problems = steering_violations(replace(ego, steer_rad=bad), cr.dt)
    assert any("outside" in p for p in problems)
    assert any("rate" in p for p in problems)
    assert any("curvature" in p for p in problems)


def test_regression_a_back_up_is_exported_backwards() -> None:
    """The trace's speed is signed (negative in reverse); the export multiplied it by the gear
    and so wrote every back-up as forward motion, which the drivability checker found
    kinematically infeasible (the external scenarios that back up behind a parked car)."""
    from types import SimpleNamespace

    import numpy as np

    from ssti_plan.interop.commonroad_export import ego_trajectory

    t = np.arange(0.0, 2.0001, 0.02)
    back = t > 1.0
    v = np.where(back, -1.0, 1.0)
    x = np.where(back, 1.0 - (t - 1.0), t)
    tr = np.zeros((len(t), 10))
    tr[:, 0], tr[:, 1], tr[:, 4], tr[:, 7] = t, x, v, np.where(back, -1.0, 1.0)
    ego = ego_trajectory(SimpleNamespace(trace=tr), 0.1, (0.0, 0.0, 0.0, 1.0))
    step = np.diff(ego.x_m) / 0.1
    mid = 0.5 * (ego.v_mps[1:] + ego.v_mps[:-1])
    assert np.all(ego.v_mps[ego.time_step > 11] < 0)
    steady = np.arange(len(step)) != 10                  # but the instant of the reversal
    np.testing.assert_allclose(step[steady], mid[steady], atol=0.11)  # moves as it went
