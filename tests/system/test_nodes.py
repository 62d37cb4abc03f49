"""Each node of the closed loop with hand-made messages (no map, no routing)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import ProfileLimits, SteeringParams
from ssti_plan.drive_plan import DrivePlan, DriveRun, Mark
from ssti_plan.messages import EgoState, TurnSignal
from ssti_plan.nodes.basic_mobility import BasicMobility, MobilityParams
from ssti_plan.nodes.vehicle_controller import ControllerParams, VehicleController
from ssti_plan.nodes.vehicle_path import track_path, turn_signal
from ssti_plan.path import ReferencePath
from ssti_plan.routing import Route
from ssti_plan.sim.plant import ActuatorCommand, Gear, Plant, PlantParams, PlantState

FRONT = 3.8


def straight_run(length_m: float = 120.0, gear: Gear = Gear.DRIVE, marks=(), cap=8.0,
                 heading: float = 0.0) -> DriveRun:
    pts = np.array([[0.0, 0.0], [length_m * math.cos(heading), length_m * math.sin(heading)]])
    path = ReferencePath.from_points(pts, ds_m=0.5)
    return DriveRun(path, gear, np.full(len(path.s_m), cap), tuple(marks))


def plan_of(*runs: DriveRun) -> DrivePlan:
    return DrivePlan(tuple(runs), Route(()))


# ---- Vehicle Path ---------------------------------------------------------------------------
def test_track_path_forward_and_reverse_conventions() -> None:
    r = 10.0
    a = np.linspace(0, math.pi / 2, 30)
    path = ReferencePath.from_points(np.column_stack([r * np.sin(a), r - r * np.cos(a)]))
    fwd = DriveRun(path, Gear.DRIVE, np.ones(len(path.s_m)), ())
    rev = DriveRun(path, Gear.REVERSE, np.ones(len(path.s_m)), ())
    tf, tr = track_path(fwd), track_path(rev)
    mid = len(path.s_m) // 2
    assert tf.curvature_1pm[mid] == pytest.approx(1 / r, rel=0.05)
    # in reverse the car faces backwards and steers the other way for the same path
    assert tr.curvature_1pm[mid] == pytest.approx(-1 / r, rel=0.05)
    assert math.cos(tr.yaw_rad[mid] - tf.yaw_rad[mid]) == pytest.approx(-1.0)
    assert set(tr.direction) == {-1} and set(tf.direction) == {1}


def test_turn_signal_before_and_during_lane_change_only() -> None:
    run = straight_run(marks=(Mark(50.0, "lane_change", "a->b", 80.0, "left"),
                              Mark(100.0, "turn", "c->d", 110.0, "straight", 0.05)))
    assert turn_signal(run, 10.0) is TurnSignal.OFF
    assert turn_signal(run, 25.0) is TurnSignal.LEFT  # 30 m ahead of the change
    assert turn_signal(run, 79.0) is TurnSignal.LEFT
    assert turn_signal(run, 85.0) is TurnSignal.OFF
    assert turn_signal(run, 105.0) is TurnSignal.OFF  # straight through: no signal


# ---- Basic Mobility -------------------------------------------------------------------------
def test_stop_sign_then_go_then_finish() -> None:
    run = straight_run(marks=(Mark(60.0, "stop_sign", "1.1.3"), Mark(110.0, "checkpoint", "7")))
    bm = BasicMobility(plan_of(run), FRONT, MobilityParams(stop_hold_s=1.0))
    st = bm.stop_target(0.0)
    assert st.kind == "stop_sign" and st.s_m == pytest.approx(60.0 - FRONT - 0.5)
    # arrive and stand still: the stop event, then after the hold the stop is released
    ev, _ = bm.update(10.0, st.s_m, 0.0)
    assert [e.kind for e in ev] == ["stop_sign"] and "0.50 m before line" in ev[0].detail
    bm.update(10.5, st.s_m, 0.0)
    assert bm.stop_target(st.s_m).kind == "stop_sign"  # still holding
    bm.update(11.1, st.s_m, 0.0)
    fin = bm.stop_target(st.s_m)
    assert fin.kind == "finish" and fin.s_m == pytest.approx(110.0 - FRONT + 1.0)
    ev, _ = bm.update(20.0, fin.s_m, 3.0)
    assert [e.kind for e in ev] == ["checkpoint"] and bm.checkpoints_reached == ["7"]
    ev, _ = bm.update(22.0, fin.s_m, 0.0)
    assert [e.kind for e in ev] == ["finish"] and bm.done


def test_rolling_through_a_stop_does_not_serve_it() -> None:
    run = straight_run(marks=(Mark(60.0, "stop_sign", "1.1.3"),))
    bm = BasicMobility(plan_of(run, straight_run()), FRONT)
    bm.update(5.0, 55.7, 2.0)  # at the target but moving
    assert bm.stop_target(55.7).kind == "stop_sign"


def test_cusp_into_reverse_run_switches_after_hold() -> None:
    a = straight_run(60.0)
    b = straight_run(10.0, Gear.REVERSE, heading=math.pi)
    bm = BasicMobility(plan_of(a, b, straight_run(30.0)), FRONT, MobilityParams(shift_hold_s=0.5))
    st = bm.stop_target(0.0)
    assert st.kind == "cusp" and st.s_m == pytest.approx(60.0 - FRONT - 0.3)  # spot end
    bm.update(1.0, st.s_m, 0.0)
    ev, new = bm.update(1.6, st.s_m, 0.0)
    assert new and bm.run.gear is Gear.REVERSE and ev[-1].kind == "gear"


# ---- Vehicle Controller ---------------------------------------------------------------------
def drive(ctrl: VehicleController, plant: Plant, state: PlantState, stop_s: float | None,
          t_end: float) -> tuple[PlantState, list[float]]:
    t, dt, speeds = 0.0, 0.02, []
    ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps)
    ctrl.start_run(ctrl.run, ego)  # type: ignore[arg-type]
    for k in range(int(t_end / dt)):
        if k % 5 == 0:
            ctrl.plan(ego, stop_s, None)
        cmd = ctrl.control(ego, dt)
        state = plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2, cmd.gear), dt)
        t += dt
        ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps, state.steer_rad,
                       state.accel_mps2, state.gear)
        speeds.append(state.v_mps)
    return state, speeds


def make_controller(run: DriveRun) -> VehicleController:
    c = VehicleController(ProfileLimits(max_speed_mps=15.0), SteeringParams())
    c.run = run
    return c


def test_controller_stops_on_target_with_actuator_lag() -> None:
    run = straight_run(150.0, cap=10.0)
    ctrl = make_controller(run)
    final, speeds = drive(ctrl, Plant(PlantParams()), PlantState(0.0, 0.5, 0.05), 100.0, 40.0)
    assert abs(final.v_mps) < 0.05
    assert final.x_m == pytest.approx(100.0, abs=0.3)
    assert max(speeds) <= 10.0 * 1.05  # the cap, within the PI's overshoot
    assert abs(final.y_m) < 0.05  # the steering took out the 0.5 m offset


def short_move_errors(params: ControllerParams, limits: ProfileLimits,
                      seed: int) -> list[float]:
    """Stop errors [m] of short turnaround-like moves (3-10 m, forward and reverse) from a
    standstill with the hold brake still applied, through the plant's 0.25 s powertrain lag."""
    rng = np.random.default_rng(seed)
    errors = []
    for _ in range(4):
        length = float(rng.uniform(3.0, 10.0))
        gear = Gear.DRIVE if rng.random() < 0.5 else Gear.REVERSE
        run = straight_run(length, gear, cap=4.0, heading=0.0 if gear is Gear.DRIVE else math.pi)
        ctrl = VehicleController(limits, SteeringParams(), params=params)
        ctrl.run = run
        state = PlantState(0.0, 0.0, 0.0, accel_mps2=-2.0, gear=gear)
        final, _ = drive(ctrl, Plant(PlantParams()), state, length, 15.0)
        errors.append(abs(final.x_m) - length)  # + past the cusp, - short of it
    return errors


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_short_moves_stop_on_the_cusp(seed: int) -> None:
    """A K-turn's moves end at the kerb: the car stops on the cusp, not decimetres past it."""
    limits = ProfileLimits(max_speed_mps=15.0, reverse_max_speed_mps=2.5,
                           firm_decel_mps2=3.5, firm_jerk_mps3=3.0)
    errors = short_move_errors(ControllerParams(), limits, seed)
    assert max(abs(e) for e in errors) <= 0.15, errors


def test_short_moves_overshoot_without_lag_compensation() -> None:
    """The same check fails for a controller that plans at its limits without previewing the
    powertrain lag (the behaviour that put K-turns 0.6 m past their cusps)."""
    limits = ProfileLimits(max_speed_mps=15.0, reverse_max_speed_mps=2.5, stop_plan_fraction=1.0)
    errors = [e for seed in (0, 1, 2)
              for e in short_move_errors(ControllerParams(accel_preview_s=0.0), limits, seed)]
    assert max(errors) > 0.3, errors


def test_controller_respects_caps_ahead() -> None:
    path = ReferencePath.from_points(np.array([[0.0, 0.0], [200.0, 0.0]]))
    cap = np.where(path.s_m < 100.0, 12.0, 4.0)  # a slow stretch from 100 m on
    run = DriveRun(path, Gear.DRIVE, cap, ())
    ctrl = make_controller(run)
    plant = Plant(PlantParams())
    state = PlantState(0.0, 0.0, 0.0)
    t, ego = 0.0, EgoState(0.0, 0.0, 0.0, 0.0, 0.0)
    ctrl.start_run(run, ego)
    worst = 0.0
    for k in range(2500):
        if k % 5 == 0:
            ctrl.plan(ego, None, None)
        cmd = ctrl.control(ego, 0.02)
        state = plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2, cmd.gear), 0.02)
        t += 0.02
        ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps, state.steer_rad,
                       state.accel_mps2)
        if state.x_m > 101.0:
            worst = max(worst, state.v_mps)
    assert 0.0 < worst <= 4.0 * 1.1


def test_controller_before_start_is_an_error() -> None:
    c = VehicleController(ProfileLimits(), SteeringParams())
    with pytest.raises(RuntimeError, match="before start_run"):
        c.control(EgoState(0, 0, 0, 0, 0), 0.02)


def test_no_gear_change_while_moving() -> None:
    """A reverse run handed over while the car still rolls forward (a back-up decided while
    creeping behind a barrier): the controller brakes in DRIVE to a standstill, then shifts.
    The plant would otherwise brake the motion at 9 m/s^2 in one tick."""
    run = straight_run(10.0, Gear.REVERSE, heading=math.pi)
    ctrl = make_controller(run)
    plant = Plant(PlantParams())
    state = PlantState(0.0, 0.0, 0.0, v_mps=0.6, accel_mps2=0.0, gear=Gear.DRIVE)
    ego = EgoState(0.0, 0.0, 0.0, 0.0, 0.6, 0.0, 0.0, Gear.DRIVE)
    ctrl.start_run(run, ego)
    gears, t = [], 0.0
    for k in range(400):
        if k % 5 == 0:
            ctrl.plan(ego, 10.0, None)
        cmd = ctrl.control(ego, 0.02)
        if cmd.gear is not state.gear:
            assert abs(state.v_mps) <= 0.05, (t, state.v_mps)  # shifts only at a standstill
        gears.append(cmd.gear)
        state = plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2, cmd.gear), 0.02)
        t += 0.02
        ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps, state.steer_rad,
                       state.accel_mps2, state.gear)
    assert gears[0] is Gear.DRIVE and gears[-1] is Gear.REVERSE
    assert state.x_m < -1.0  # and then it reversed


def arc_run(radius_m: float, length_m: float = 12.0) -> DriveRun:
    """A left arc of ``radius_m`` from the origin heading +x (a turnaround move at full lock)."""
    th = np.linspace(0.0, length_m / radius_m, 80)
    pts = np.column_stack([radius_m * np.sin(th), radius_m * (1.0 - np.cos(th))])
    path = ReferencePath.from_points(pts, ds_m=0.25)
    return DriveRun(path, Gear.DRIVE, np.full(len(path.s_m), 3.0), ())


def drive_arc(params: ControllerParams) -> tuple[float, list[str]]:
    """The largest lateral error [m] driving a full-lock left arc from rest with the wheels
    at full right lock (where a K-turn's previous move ended), and the command sources."""
    run = arc_run(6.0)
    ctrl = VehicleController(ProfileLimits(max_speed_mps=15.0), SteeringParams(), params=params)
    plant = Plant(PlantParams())
    lock = -math.atan(2.8 / 6.0)
    state = PlantState(0.0, 0.0, 0.0, steer_rad=lock, accel_mps2=-2.0)
    ego = EgoState(0.0, 0.0, 0.0, 0.0, 0.0, lock, -2.0, Gear.DRIVE)
    ctrl.start_run(run, ego)
    worst, sources, t = 0.0, [], 0.0
    for k in range(500):
        if k % 5 == 0:
            ctrl.plan(ego, run.path.length_m, None)
        cmd = ctrl.control(ego, 0.02)
        sources.append(cmd.source)
        state = plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2, cmd.gear), 0.02)
        t += 0.02
        ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps, state.steer_rad,
                       state.accel_mps2, state.gear)
        worst = max(worst, abs(ctrl.lateral_error_m))
    return worst, sources


def test_a_start_from_rest_turns_the_wheels_first() -> None:
    """A full-lock move from rest with the wheels at the other lock: the brake holds while the
    wheels come round (``pre_steer``), then the car tracks the arc closely; without it the
    car sets off turning the wrong way and, at full lock, can never catch the arc up."""
    with_pre, sources = drive_arc(ControllerParams())
    without, sources_off = drive_arc(ControllerParams(pre_steer_max_s=0.0))
    assert "pre_steer" in sources and "pre_steer" not in sources_off
    k = sources.index("pre_steer")
    assert sources[k + 1:].count("pre_steer") < 100  # bounded: about a second of steering
    assert with_pre < 0.1, with_pre
    assert without > 2.0 * with_pre and without > 0.1, (without, with_pre)


def test_pre_steer_gives_up_after_its_time() -> None:
    """Wheels that never settle (a steering goal the plant does not reach) cannot hold the
    car for ever: after ``pre_steer_max_s`` it drives on."""
    run = arc_run(6.0)
    ctrl = VehicleController(ProfileLimits(max_speed_mps=15.0), SteeringParams(),
                             params=ControllerParams(pre_steer_max_s=0.5))
    ego = EgoState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, Gear.DRIVE)
    ctrl.start_run(run, ego)
    sources = []
    for k in range(60):  # the wheels are reported straight all along
        t = 0.02 * k
        ego = EgoState(t, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, Gear.DRIVE)
        if k % 5 == 0:
            ctrl.plan(ego, run.path.length_m, None)
        sources.append(ctrl.control(ego, 0.02).source)
    assert sources[0] == "pre_steer" and sources[-1] != "pre_steer"
    assert sources.count("pre_steer") == pytest.approx(25, abs=2)


def test_a_box_across_the_road_is_a_lead_though_its_centre_is_beside_the_path() -> None:
    """A closure fitted as one 10 m x 1.8 m box across the road, its centre 2.6 m beside the
    lane (campaign seed 3195): it is on the path. The same box lying along the road 2.6 m to
    the side is not."""
    from types import SimpleNamespace

    from ssti_plan.pipeline import lead_on_path

    run = straight_run(100.0)

    def box(yaw: float) -> SimpleNamespace:
        return SimpleNamespace(id="b", x_m=40.0, y_m=2.6, yaw_rad=yaw, length_m=10.1,
                               width_m=1.8, vx_mps=0.0, vy_mps=0.0)

    lead, lead_id = lead_on_path(run, 0.0, 3.8, 1.9, [box(math.pi / 2)])
    assert lead_id == "b" and lead is not None
    assert lead.gap_m == pytest.approx(40.0 - 3.8 - 0.9, abs=0.05)  # its half depth, 0.9 m
    assert lead_on_path(run, 0.0, 3.8, 1.9, [box(0.0)]) == (None, None)
