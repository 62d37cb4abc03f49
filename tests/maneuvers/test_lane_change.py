"""Lane-change NMPC: the feasibility grid, known answers, warm start, failure paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from maneuvers import (
    FrenetState,
    LaneChangeComfort,
    LaneChangeConfig,
    LaneChangePlanner,
    LaneChangeRequest,
    ManeuverStatus,
    ReferencePath,
    VehicleParams,
    check_feasibility,
    footprint_corners,
    plan_lane_change,
)

VEH = VehicleParams(max_speed_mps=35.0)
COMFORT = LaneChangeComfort()


@pytest.fixture(scope="module")
def planner() -> LaneChangePlanner:
    return LaneChangePlanner(VEH, LaneChangeConfig())


@pytest.fixture(scope="module")
def ref() -> ReferencePath:
    return ReferencePath.straight(2000.0)


def _request(state: FrenetState, target: float = 3.5, speed: float = 10.0, **kw) -> LaneChangeRequest:
    lo, hi = (-1.75, 5.25) if target >= 0 else (-5.25, 1.75)
    return LaneChangeRequest(state, target, speed, lo, hi, start_s_m=0.0, start_offset_m=0.0, **kw)


@pytest.mark.parametrize("speed", [3.0, 10.0, 20.0, 30.0])
@pytest.mark.parametrize("width", [3.0, 4.5])
@pytest.mark.parametrize("direction", ["left", "right"])
@pytest.mark.parametrize("with_obstacle", [False, True])
def test_lane_change_grid_is_feasible(speed: float, width: float, direction: str,
                                      with_obstacle: bool) -> None:
    # the obstacle sits between the minimal and the comfortable length: the plan must hurry
    obstacle_s = max(40.0, 4.0 * speed) if with_obstacle else None
    plan = plan_lane_change(speed, width, direction, obstacle_s_m=obstacle_s, vehicle=VEH)
    assert plan.feasible, plan.result.message
    tr = plan.result.trajectory
    region = plan.corridor
    if with_obstacle:
        # the parked car itself (4.8 x 1.9 m, centred in the current lane), not its ellipse
        region = region.difference(shapely.box(obstacle_s - 2.4, -0.95, obstacle_s + 2.4, 0.95))
    assert check_feasibility(tr, VEH, region) == []
    # terminal lane reached: centred and aligned
    z = plan.result.frenet_states
    h = width if direction == "left" else -width
    assert z[-1, 1] == pytest.approx(h, abs=0.06)
    assert abs(z[-1, 2]) <= 0.011
    assert math.isfinite(plan.length_m) and plan.length_m > 0
    # comfort: the hard lateral-acceleration limit always; the comfort profile when unhurried
    assert plan.max_lat_accel_mps2 <= VEH.max_lat_accel_mps2 + 1e-6
    if not with_obstacle:
        assert plan.max_lat_accel_mps2 <= COMFORT.lat_accel_mps2
        assert plan.max_lat_jerk_mps3 <= COMFORT.lat_jerk_mps3
        assert plan.length_m <= plan.lengths.comfortable_m + 1.0


def test_obstacle_forces_a_shorter_lane_change() -> None:
    free = plan_lane_change(20.0, 3.5, "left", vehicle=VEH)
    hurried = plan_lane_change(20.0, 3.5, "left", obstacle_s_m=80.0, vehicle=VEH)
    assert free.feasible and hurried.feasible
    assert hurried.length_m < free.length_m
    # the footprint has left the current lane (d < 0.95 + 0.95) before the parked car's rear
    tr = hurried.result.trajectory
    corners = footprint_corners(tr.x_m, tr.y_m, tr.yaw_rad, VEH)
    front_x = corners[:, :2, 0].max(axis=1)
    near = front_x >= 80.0 - 2.4
    assert np.all(corners[near, :, 1].min(axis=1) > 0.95)


def test_moving_obstacle_in_target_lane_is_avoided(planner: LaneChangePlanner,
                                                   ref: ReferencePath) -> None:
    from maneuvers import Obstacle

    planner.reset()
    # a slower car in the target lane 30 m ahead, predicted at constant velocity
    mover = Obstacle.from_box(30.0, 3.5, 4.8, 1.9, vs_mps=8.0)
    res = planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0), obstacles=(mover,)),
                        warm_start=False)
    assert res.success, res.message
    z = res.frenet_states
    t = np.arange(z.shape[0]) * planner.config.dt_s
    gap_s = (30.0 + 8.0 * t) - z[:, 0]
    in_target = z[:, 1] > 1.75
    # whenever the ego is in the target lane it stays behind the mover by a car length
    assert np.all(gap_s[in_target] > 4.8)


def test_one_obstacle_uses_the_one_slot_formulation_with_the_same_answer(
        planner: LaneChangePlanner, ref: ReferencePath) -> None:
    """With two slots and one car, the tick solves the 1-slot formulation (no parked slot's
    rows); a planner with only the 2-slot formulation (second slot parked) finds the same
    optimum, since a parked slot's constraints are inactive."""
    from maneuvers import Obstacle

    assert sorted(planner._cores) == [0, 1, 2]
    mover = Obstacle.from_box(30.0, 3.5, 4.8, 1.9, vs_mps=8.0)
    req = _request(FrenetState(0, 0, 0, 10.0), obstacles=(mover,))
    planner.reset()
    one = planner.solve(ref, req, warm_start=False)
    assert planner._last is planner._cores[1]
    slots_only = LaneChangePlanner(VEH, LaneChangeConfig(count_variants=False))
    assert sorted(slots_only._cores) == [0, 2]
    two = slots_only.solve(ref, req, warm_start=False)
    assert slots_only._last is slots_only._cores[2]
    assert one.success and two.success, (one.message, two.message)
    np.testing.assert_allclose(one.frenet_states, two.frenet_states, atol=1e-4)
    assert one.cost == pytest.approx(two.cost, rel=1e-6, abs=1e-9)
    # the warm start moves from the 1-slot to the 2-slot formulation and back
    two_cars = (mover, Obstacle.from_box(60.0, 0.0, 4.8, 1.9, vs_mps=9.0))
    res = planner.solve(ref, _request(FrenetState(1.0, 0, 0, 10.0), obstacles=two_cars))
    assert res.success and planner._last is planner._cores[2]
    res = planner.solve(ref, _request(FrenetState(2.0, 0, 0, 10.0), obstacles=(mover,)))
    assert res.success and planner._last is planner._cores[1]


def test_a_cold_solve_does_not_depend_on_the_previous_solve(planner: LaneChangePlanner,
                                                            ref: ReferencePath) -> None:
    """warm_start=False gives the same answer whatever was solved before (the predicted arc
    lengths used to follow the previous, warm solution)."""
    a = _request(FrenetState(0, 0, 0, 10.0))
    b = _request(FrenetState(3.0, 0.8, 0.05, 14.0), target=0.0, speed=14.0)
    planner.reset()
    fresh = planner.solve(ref, a, warm_start=False)
    planner.solve(ref, b, warm_start=False)
    planner.solve(ref, b)
    again = planner.solve(ref, a, warm_start=False)
    assert fresh.success and again.success
    np.testing.assert_allclose(again.frenet_states, fresh.frenet_states, atol=1e-6)


def test_one_planner_shared_by_threads_gives_the_serial_answers(planner: LaneChangePlanner,
                                                                ref: ReferencePath) -> None:
    """Solves from several threads are serialised (CasADi releases the GIL while it solves;
    without the planner's lock two threads in one planner crashed the process)."""
    import threading

    reqs = [_request(FrenetState(0.5 * k, 0.0, 0.0, 8.0 + k)) for k in range(4)]
    planner.reset()
    serial = [planner.solve(ref, r, warm_start=False).frenet_states for r in reqs]
    got: dict[tuple[int, int], np.ndarray] = {}

    def work(i: int) -> None:
        for rep in range(3):
            k = (i + rep) % len(reqs)
            got[(i, rep)] = planner.solve(ref, reqs[k], warm_start=False).frenet_states

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 12
    for (i, rep), z in got.items():
        np.testing.assert_allclose(z, serial[(i + rep) % len(reqs)], atol=1e-6)


def test_straight_drive_at_constant_speed(planner: LaneChangePlanner, ref: ReferencePath) -> None:
    planner.reset()
    res = planner.solve(ref, LaneChangeRequest(FrenetState(5.0, 0, 0, 15.0), 0.0, 15.0,
                                               -1.75, 1.75), warm_start=False)
    assert res.success
    z = res.frenet_states
    t = np.arange(z.shape[0]) * planner.config.dt_s
    assert np.allclose(z[:, 0], 5.0 + 15.0 * t, atol=1e-4)
    assert np.allclose(z[:, 1], 0.0, atol=1e-6) and np.allclose(z[:, 3], 15.0, atol=1e-5)
    assert res.trajectory.length_m == pytest.approx(15.0 * t[-1], abs=1e-3)


def test_steady_arc_on_a_curved_reference(planner: LaneChangePlanner) -> None:
    # centreline: a 100 m radius arc; the car stays centred: steer = atan(L kappa)
    r = 100.0
    a = np.linspace(0, 1.6, 30)
    curved = ReferencePath.from_waypoints(np.column_stack([r * np.sin(a), r * (1 - np.cos(a))]))
    planner.reset()
    x0 = FrenetState(10.0, 0, 0, 10.0, math.atan(VEH.wheelbase_m / r))
    res = planner.solve(curved, LaneChangeRequest(x0, 0.0, 10.0, -1.75, 1.75), warm_start=False)
    assert res.success
    z = res.frenet_states
    assert np.max(np.abs(z[:, 1])) < 0.02
    assert np.allclose(z[:, 4], math.atan(VEH.wheelbase_m / r), atol=2e-3)
    # the world-frame trajectory stays on the circle
    rad = np.hypot(res.trajectory.x_m, res.trajectory.y_m - r)
    assert np.allclose(rad, r, atol=0.05)


def _advance(planner: LaneChangePlanner, res) -> FrenetState:
    return FrenetState(*res.frenet_states[1])


def test_warm_start_takes_fewer_iterations_than_cold(planner: LaneChangePlanner,
                                                     ref: ReferencePath) -> None:
    planner.reset()
    res = planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0)))
    assert res.success
    warm_iters, cold_iters = [], []
    state = _advance(planner, res)
    for _ in range(5):
        cold = planner.solve(ref, _request(state), warm_start=False)
        assert cold.success
        # the cold solve of this tick is the warm start of the next one
        nxt = _advance(planner, cold)
        warm = planner.solve(ref, _request(nxt))
        assert warm.success
        cold_next = planner.solve(ref, _request(nxt), warm_start=False)
        assert cold_next.success
        cold_iters.append(cold_next.iterations)
        warm_iters.append(warm.iterations)
        state = _advance(planner, cold_next)
    assert sum(warm_iters) < sum(cold_iters)
    assert max(warm_iters) < min(cold_iters)


def test_nmpc_loop_along_moving_state_stays_feasible(planner: LaneChangePlanner,
                                                     ref: ReferencePath) -> None:
    planner.reset()
    state = FrenetState(0, 0, 0, 12.0)
    region = ref.corridor_polygon(-1.75, 5.25, -10.0, 2000.0)
    for _tick in range(25):
        res = planner.solve(ref, _request(state, speed=12.0))
        assert res.success, res.message
        assert check_feasibility(res.trajectory, VEH, region) == []
        state = FrenetState(*res.frenet_states[1])
    assert state.d_m > 1.0  # the lane change is under way


def test_nan_initial_state_is_a_status_and_the_next_solve_succeeds(
        planner: LaneChangePlanner, ref: ReferencePath) -> None:
    res = planner.solve(ref, _request(FrenetState(0, math.nan, 0, 10.0)))
    assert res.status is ManeuverStatus.INVALID_INPUT and not res.success
    assert res.trajectory is None and math.isnan(res.cost)
    assert planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0))).success


def test_impossible_corridor_is_a_status(planner: LaneChangePlanner, ref: ReferencePath) -> None:
    # narrower than the car: rejected before the solver
    req = LaneChangeRequest(FrenetState(0, 0, 0, 10.0), 0.0, 10.0, -0.8, 0.8)
    res = planner.solve(ref, req)
    assert res.status is ManeuverStatus.INFEASIBLE and "narrower" in res.message
    # wide enough, but the target lane lies outside it: the solver reports the failure
    req = LaneChangeRequest(FrenetState(0, 0, 0, 10.0), 3.5, 10.0, -1.75, 1.75,
                            start_s_m=0.0, start_offset_m=0.0, length_m=40.0)
    res = planner.solve(ref, req, warm_start=False)
    assert not res.success and res.status in (ManeuverStatus.INFEASIBLE,
                                              ManeuverStatus.SOLVER_ERROR,
                                              ManeuverStatus.MAX_ITERATIONS)
    assert planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0))).success


def test_iteration_cap_is_a_status_and_the_next_solve_succeeds(
        planner: LaneChangePlanner, ref: ReferencePath) -> None:
    res = planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0)), warm_start=False,
                        max_iterations=2)
    assert res.status is ManeuverStatus.MAX_ITERATIONS and res.iterations == 2
    assert planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0))).success


def test_too_many_obstacles_is_invalid_input(planner: LaneChangePlanner, ref: ReferencePath) -> None:
    from maneuvers import Obstacle

    obs = tuple(Obstacle(50.0 + 10 * i, 0.0, 2.0, 1.0) for i in range(5))
    res = planner.solve(ref, _request(FrenetState(0, 0, 0, 10.0), obstacles=obs))
    assert res.status is ManeuverStatus.INVALID_INPUT


@pytest.mark.slow
def test_fatrop_is_feasible_and_close_to_ipopt(ref: ReferencePath) -> None:
    pl = LaneChangePlanner(VEH, LaneChangeConfig(solver="fatrop"))
    a = pl.solve(ref, _request(FrenetState(0, 0, 0, 10.0)), warm_start=False)
    b = pl.solve(ref, _request(FrenetState(0, 0, 0, 10.0)), solver="ipopt", warm_start=False)
    assert a.success and b.success
    region = ref.corridor_polygon(-1.75, 5.25, -10.0, 2000.0)
    assert check_feasibility(a.trajectory, VEH, region) == []
    # the same problem, the same optimum (the "1 % above IPOPT" once seen here was the cold
    # solve reading the previous solve's prediction: two different problems)
    assert a.cost == pytest.approx(b.cost, rel=1e-8)
    assert np.allclose(a.frenet_states, b.frenet_states, atol=1e-5)
    # warm FATROP ticks along the moving state keep succeeding
    state = FrenetState(*a.frenet_states[1])
    for _ in range(5):
        r = pl.solve(ref, _request(state))
        assert r.success
        state = FrenetState(*r.frenet_states[1])


@pytest.mark.parametrize("target", [3.5, -3.5])
def test_lane_change_on_a_curved_rndf_like_centreline(planner: LaneChangePlanner,
                                                      target: float) -> None:
    """Waypoints on a 120 m radius arc (as RNDF lanes give them): the corridor polygon built
    from the same centreline contains every footprint (the Frenet corner approximation's
    error, ~cx^2 kappa / 2 = 6 cm here, stays inside the 0.1 m margin)."""
    r = 120.0
    a = np.linspace(0, 250.0 / r, 20)
    curved = ReferencePath.from_waypoints(np.column_stack([r * np.sin(a), r * (1 - np.cos(a))]))
    planner.reset()
    state = FrenetState(5.0, 0.0, 0.0, 10.0, math.atan(VEH.wheelbase_m / r))
    lo, hi = (-1.75, 5.25) if target > 0 else (-5.25, 1.75)
    region = curved.corridor_polygon(lo, hi, 0.0, curved.length_m)
    for _tick in range(30):
        res = planner.solve(curved, LaneChangeRequest(state, target, 10.0, lo, hi,
                                                      start_s_m=5.0, start_offset_m=0.0))
        assert res.success, res.message
        assert check_feasibility(res.trajectory, VEH, region) == []
        state = FrenetState(*res.frenet_states[1])
    z = res.frenet_states
    assert z[-1, 1] == pytest.approx(target, abs=0.06)


@pytest.mark.parametrize("speed", [5.0, 30.0])
def test_minimal_length_is_feasible_for_the_nmpc(speed: float) -> None:
    """The CIM relies on `minimal_m`: a parked car that leaves exactly that much room (its rear
    minus the ego's front length) must still be passable."""
    from maneuvers import lane_change_length
    from maneuvers.lane_change_problem import Obstacle

    lengths = lane_change_length(speed, 3.5, VEH)
    obs = Obstacle.from_box(0.0, 0.0, 4.8, 1.9)
    obstacle_s = lengths.minimal_m + obs.semi_s_m + VEH.front_length_m + 0.2
    plan = plan_lane_change(speed, 3.5, "left", obstacle_s_m=obstacle_s, vehicle=VEH)
    assert plan.feasible, plan.result.message
    region = plan.corridor.difference(
        shapely.box(obstacle_s - 2.4, -0.95, obstacle_s + 2.4, 0.95))
    assert check_feasibility(plan.result.trajectory, VEH, region) == []
