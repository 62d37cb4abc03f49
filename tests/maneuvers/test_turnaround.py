"""Turnarounds: the paper's decision rule, feasibility over a grid, minimal cusps, failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuvers import (
    Box,
    ManeuverStatus,
    Road,
    TurnaroundConfig,
    TurnaroundKind,
    VehicleParams,
    check_feasibility,
    construct,
    footprint_corners,
    moves_lower_bound,
    plan_backup,
    plan_turnaround,
)
from maneuvers.turnaround import _CACHE

HARD_CAR = VehicleParams(length_m=4.5, width_m=1.8, wheelbase_m=2.7, rear_overhang_m=0.9,
                         min_turn_radius_m=6.0)
EXHAUSTIVE = TurnaroundConfig(exhaustive=True, max_iterations=1000)


def _assert_valid_turnaround(res, road: Road, veh: VehicleParams) -> None:
    assert res.feasible, res.result.message
    tr = res.trajectory
    assert check_feasibility(tr, veh, road.region()) == []
    # start: ego lane centre heading +x at rest; end: furthest opposing lane heading -x at rest
    assert (tr.x_m[0], tr.y_m[0], tr.yaw_rad[0], tr.v_mps[0]) == pytest.approx(
        (0.0, road.start_y_m, 0.0, 0.0), abs=1e-6)
    assert tr.y_m[-1] == pytest.approx(road.goal_y_m, abs=1e-4)
    assert tr.yaw_rad[-1] == pytest.approx(math.pi, abs=1e-4)
    assert tr.v_mps[-1] == pytest.approx(0.0, abs=1e-6)
    assert tr.n_cusps == res.cusps == res.n_phases - 1
    assert np.all(np.abs(tr.v_mps[tr.cusps]) < 1e-6)
    # the point-model bound never exceeds what the real car needs
    assert res.n_phases >= res.moves_lower_bound


# (lanes each way, lane width, R_min, expected kind, expected phases)
GRID = [
    (1, 3.5, 5.0, TurnaroundKind.K_TURN, 5),
    (1, 5.0, 5.0, TurnaroundKind.K_TURN, 3),
    (1, 5.0, 7.0, TurnaroundKind.K_TURN, 3),
    (1, 5.0, 9.0, TurnaroundKind.K_TURN, 5),
    (2, 2.7, 5.0, TurnaroundKind.K_TURN, 3),
    (2, 2.7, 9.0, TurnaroundKind.K_TURN, 3),
    (2, 3.5, 5.0, TurnaroundKind.U_TURN, 1),   # D = 10.5 >= 2R = 10
    (2, 3.5, 7.0, TurnaroundKind.K_TURN, 3),   # D = 10.5 < 14
    (2, 5.0, 7.0, TurnaroundKind.U_TURN, 1),   # D = 15 >= 14
    (2, 5.0, 9.0, TurnaroundKind.K_TURN, 3),   # D = 15 < 18
]


@pytest.mark.parametrize(("lanes", "lane_w", "radius", "kind", "phases"), GRID)
def test_turnaround_grid(lanes: int, lane_w: float, radius: float, kind: TurnaroundKind,
                         phases: int) -> None:
    road = Road(2 * lanes * lane_w, lanes)
    veh = VehicleParams(min_turn_radius_m=radius)
    res = plan_turnaround(road, veh)
    # the paper's rule: a U-turn is tried exactly when D >= 2 R_min
    assert res.u_turn_tried == (road.opposing_distance_m >= 2 * radius)
    assert (res.attempts[0].n_phases == 1) == res.u_turn_tried
    assert res.kind is kind and res.n_phases == phases
    assert res.moves_lower_bound == moves_lower_bound(road, veh)
    _assert_valid_turnaround(res, road, veh)


def test_hard_case_7m_road_r6_small_car() -> None:
    road = Road(7.0, 1)
    res = plan_turnaround(road, HARD_CAR)
    assert res.kind is TurnaroundKind.K_TURN and not res.u_turn_tried
    assert res.moves_lower_bound == math.ceil(12.0 / (7.0 - 1.8)) == 3
    # the real car needs more moves than the point-model bound: 5 (4 cusps)
    assert res.n_phases == 5 and res.geometric_moves == 5
    _assert_valid_turnaround(res, road, HARD_CAR)


VAN = VehicleParams(length_m=6.0, width_m=1.9, wheelbase_m=3.5, rear_overhang_m=1.1,
                    min_turn_radius_m=5.0)


def test_reference_point_fits_but_corners_do_not() -> None:
    # two 3.4 m lanes each way: D = 10.2 m >= 2 R = 10 m, so a U-turn is tried; the long
    # front of a 6 m van would cross the far kerb, so a 3-point turn is taken
    road = Road(4 * 3.4, 2)
    assert road.opposing_distance_m >= 2 * VAN.min_turn_radius_m
    res = plan_turnaround(road, VAN)
    assert res.u_turn_tried and res.attempts[0].n_phases == 1
    assert res.attempts[0].status is not ManeuverStatus.SOLVED
    assert res.kind is TurnaroundKind.K_TURN and res.n_phases == 3
    _assert_valid_turnaround(res, road, VAN)


def test_tight_u_turn_is_found_for_a_car_whose_corners_just_fit() -> None:
    # regression: with a plain half-circle seed IPOPT reported this U-turn infeasible; the
    # swerve + R_min + wide-arc seed finds it (D = 10.002 m, R = 5 m, 4.8 m car)
    road = Road(4 * 3.334, 2)
    veh = VehicleParams(min_turn_radius_m=5.0)
    res = plan_turnaround(road, veh)
    assert res.kind is TurnaroundKind.U_TURN
    _assert_valid_turnaround(res, road, veh)
    # the R_min half circle alone would not fit: the footprint needed the swerve
    assert res.geometric_moves != 1


@pytest.mark.slow
def test_u_turn_infeasible_for_corners_even_with_a_large_budget() -> None:
    res = plan_turnaround(Road(4 * 3.4, 2), VAN, EXHAUSTIVE, phase_counts=(3,))
    assert res.attempts[0].n_phases == 1
    assert res.attempts[0].status is ManeuverStatus.INFEASIBLE  # IPOPT: infeasible detected
    assert res.n_phases == 3


@pytest.mark.slow
@pytest.mark.parametrize(("road", "veh", "minimal"), [
    (Road(7.0, 1), HARD_CAR, 5),
    (Road(7.0, 1), VehicleParams(min_turn_radius_m=5.0), 5),
])
def test_cusps_are_minimal_next_smaller_phase_count_is_infeasible(road: Road, veh: VehicleParams,
                                                                  minimal: int) -> None:
    """The minimality evidence: with a 1000-iteration budget the next smaller phase count
    fails (IPOPT detects local infeasibility or exhausts the budget) and `minimal` succeeds."""
    smaller = plan_turnaround(road, veh, EXHAUSTIVE, phase_counts=(minimal - 2,))
    assert not smaller.feasible
    assert smaller.attempts[-1].status in (ManeuverStatus.INFEASIBLE, ManeuverStatus.MAX_ITERATIONS)
    res = plan_turnaround(road, veh)
    assert res.n_phases == minimal
    _assert_valid_turnaround(res, road, veh)


def test_obstacle_box_ahead_is_respected_and_costs_moves() -> None:
    free_road = Road(10.0, 1)
    veh = VehicleParams()
    free = plan_turnaround(free_road, veh)
    assert free.n_phases == 3
    blocked = Road(10.0, 1, obstacles=(Box(7.0, 0.0, 11.0, 5.0),))
    # the obstacle-free solution would hit the box
    assert check_feasibility(free.trajectory, veh, blocked.region()) != []
    res = plan_turnaround(blocked, veh)
    assert res.n_phases == 5
    _assert_valid_turnaround(res, blocked, veh)


@pytest.mark.parametrize(("road", "solved"), [
    # too narrow for any turnaround: the construction needs 71 moves (> phase_limit 41),
    # so no phase count is solved
    (Road(5.4, 1), []),
    # too little space ahead and behind: the construction stalls, every probe fails
    (Road(7.0, 1, space_ahead_m=4.5, space_behind_m=1.2), [3, 5, 7, 9]),
])
def test_no_turnaround_is_a_typed_failure(road: Road, solved: list[int]) -> None:
    res = plan_turnaround(road, VehicleParams())
    assert not res.feasible and res.kind is TurnaroundKind.NONE
    assert res.result.status is ManeuverStatus.INFEASIBLE and res.trajectory is None
    assert res.cusps == 0 and "no feasible turnaround" in res.reason
    assert [a.n_phases for a in res.attempts] == solved
    if not solved:
        assert res.geometric_moves == 71 and "more than phase_limit 41" in res.reason


def test_start_that_does_not_fit_is_a_typed_failure() -> None:
    res = plan_turnaround(Road(10.0, 1, space_behind_m=0.5), VehicleParams())
    assert res.result.status is ManeuverStatus.INFEASIBLE and res.attempts == ()


def test_problems_are_built_once_and_reused() -> None:
    road = Road(10.0, 1)
    veh = VehicleParams(min_turn_radius_m=6.5)
    a = plan_turnaround(road, veh)
    n = len(_CACHE)
    b = plan_turnaround(Road(10.2, 1), veh)  # another road: parameters only
    assert len(_CACHE) == n
    assert a.feasible and b.feasible


def test_geometric_construction_counts_moves() -> None:
    g = construct(Road(7.0, 1), HARD_CAR)
    assert g.reached_heading and g.n_moves == 5
    assert [m.gear for m in g.moves] == [1, -1, 1, -1, 1]
    wide = construct(Road(16.0, 2), VehicleParams(min_turn_radius_m=5.0))
    assert wide.n_moves == 1


def test_backup_by_distance() -> None:
    veh = VehicleParams()
    res = plan_backup((2.0, 1.0, 0.3), veh, distance_m=6.0)
    assert res.success
    tr = res.trajectory
    assert tr.length_m == pytest.approx(6.0, abs=1e-6)
    assert (tr.x_m[-1], tr.y_m[-1]) == pytest.approx((2.0 - 6 * math.cos(0.3), 1.0 - 6 * math.sin(0.3)))
    assert np.all(tr.v_mps <= 1e-12) and tr.v_mps[0] == 0.0 and tr.v_mps[-1] == pytest.approx(0.0)
    assert check_feasibility(tr, veh, None) == []


def test_backup_until_clearance_and_failures() -> None:
    veh = VehicleParams()
    res = plan_backup((0.0, 0.0, 0.0), veh, gap_ahead_m=1.0, clearance_m=4.0)
    assert res.success and res.trajectory.x_m[-1] == pytest.approx(-3.0)
    # the footprint never leaves the space behind
    corners = footprint_corners(res.trajectory.x_m, res.trajectory.y_m, res.trajectory.yaw_rad, veh)
    assert corners[..., 0].min() == pytest.approx(-3.0 - veh.rear_overhang_m)
    assert plan_backup((0, 0, 0), veh, distance_m=5.0, space_behind_m=2.0).status \
        is ManeuverStatus.INFEASIBLE
    assert plan_backup((0, 0, 0), veh, distance_m=math.nan).status is ManeuverStatus.INVALID_INPUT
    assert plan_backup((0, 0, 0), veh).status is ManeuverStatus.INVALID_INPUT


@pytest.mark.slow
def test_three_point_turn_is_minimal_when_a_u_turn_is_out_of_reach() -> None:
    """D = 10.5 m < 2 R = 14 m: the rule skips the U-turn; the 1-phase OCP (whole budget)
    confirms that it is infeasible, so the 3-point turn found has the fewest cusps."""
    from maneuvers.turnaround import phase_problem, u_turn_seed

    road = Road(14.0, 2)
    veh = VehicleParams(min_turn_radius_m=7.0)
    one = phase_problem(1, veh, EXHAUSTIVE, 0)
    res, _ = one.solve(road, one.seed(u_turn_seed(road, veh)), 1000)
    assert not res.success
    assert res.status in (ManeuverStatus.INFEASIBLE, ManeuverStatus.MAX_ITERATIONS,
                          ManeuverStatus.SOLVER_ERROR)
    three = plan_turnaround(road, veh)
    assert three.n_phases == 3 and not three.u_turn_tried


def test_threads_sharing_the_cached_problems_get_the_serial_answers() -> None:
    """The phase problems are cached per process and shared; solves from several threads are
    serialised per problem (two threads in one CasADi solver crashed the process)."""
    import threading

    veh = VehicleParams(min_turn_radius_m=7.0)
    roads = [Road(10.0, 1), Road(8.0, 1), Road(14.0, 2), Road(7.5, 1)]
    serial = [plan_turnaround(r, veh) for r in roads]
    got: dict[tuple[int, int], object] = {}

    def work(i: int) -> None:
        for rep in range(3):
            k = (i + rep) % len(roads)
            got[(i, rep)] = (k, plan_turnaround(roads[k], veh))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 12
    for k, res in got.values():
        ref = serial[k]
        assert (res.kind, res.feasible, res.cusps) == (ref.kind, ref.feasible, ref.cusps)
        if ref.feasible:
            assert res.trajectory.length_m == pytest.approx(ref.trajectory.length_m, abs=1e-6)
