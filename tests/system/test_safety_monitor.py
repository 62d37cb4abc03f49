"""The Vehicle Controller's safety monitor (ssti_plan/nodes/safety_monitor.py): the threat it
predicts against closed-form answers, what it ignores, its latch, and the controller's
emergency command; closed loop, it stops the car for an obstacle that appears too close
for the planner, and the same run without it collides (the metric can fail)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from controllers import ProfileLimits, SteeringParams
from ssti_plan.behaviors.runs import make_run
from ssti_plan.collision import VehicleDims
from ssti_plan.messages import EgoState, Gear
from ssti_plan.nodes.safety_monitor import SafetyMonitor, SafetyParams
from ssti_plan.nodes.vehicle_controller import VehicleController
from ssti_plan.path import ReferencePath

DIMS = VehicleDims(4.8, 1.9, 1.0)
FRONT_M = 4.8 - 1.0


def straight(length_m: float = 200.0, gear: Gear = Gear.DRIVE):
    xy = np.array([[0.0, 0.0], [length_m, 0.0]]) if gear is Gear.DRIVE \
        else np.array([[0.0, 0.0], [-length_m, 0.0]])
    return make_run(ReferencePath.from_points(xy, ds_m=0.5), gear, 15.0, 2.0)


def box(oid: str, x: float, y: float = 0.0, vx: float = 0.0, vy: float = 0.0,
        length: float = 1.0, width: float = 1.5, yaw: float = 0.0, **kw):
    return SimpleNamespace(id=oid, x_m=x, y_m=y, yaw_rad=yaw, length_m=length, width_m=width,
                           vx_mps=vx, vy_mps=vy, **kw)


def ego_at(v: float, t: float = 0.0, x: float = 0.0, gear: Gear = Gear.DRIVE) -> EgoState:
    # a reverse run here runs towards -x: the car faces +x, like on a forward run
    return EgoState(t, x, 0.0, 0.0, v if gear is Gear.DRIVE else -v, 0.0, 0.0, gear)


@pytest.mark.parametrize("v, gap", [(10.0, 12.0), (8.0, 20.0), (15.0, 25.0), (5.0, 3.0)])
def test_required_decel_matches_the_closed_form(v: float, gap: float) -> None:
    """A static box whose near face is ``gap`` ahead of the front bumper: contact after
    gap / v, and stopping short by the margin, with the brakes' lag, needs
    v^2 / (2 (gap - margin - v lag))."""
    mon = SafetyMonitor(DIMS, SafetyParams(margin_m=0.3, lag_s=0.3))
    ob = box("b", FRONT_M + gap + 0.5)  # 1 m long: near face at centre - 0.5
    th = mon.threat(straight(), 0.0, ego_at(v), [ob])
    assert th is not None and th.object_id == "b"
    assert th.ttc_s == pytest.approx(gap / v, abs=0.02)
    assert th.distance_m == pytest.approx(gap, abs=0.2)
    assert th.closing_mps == pytest.approx(v)
    assert th.required_decel_mps2 == pytest.approx(v * v / (2 * (gap - 0.3 - 0.3 * v)), rel=0.03)


def test_a_slower_lead_closes_at_the_speed_difference() -> None:
    mon = SafetyMonitor(DIMS)
    ob = box("lead", FRONT_M + 6.0 + 2.25, vx=6.0, length=4.5, is_moving=True)
    th = mon.threat(straight(), 0.0, ego_at(10.0), [ob])
    assert th is not None
    assert th.closing_mps == pytest.approx(4.0)
    assert th.ttc_s == pytest.approx(6.0 / 4.0, abs=0.03)
    assert th.required_decel_mps2 == pytest.approx(16.0 / (2 * (6.0 - 0.3 - 0.3 * 4.0)), rel=0.05)
    # a lead as fast as the car is no threat; one not yet classified moving counts static
    assert mon.threat(straight(), 0.0, ego_at(6.0),
                      [box("lead", FRONT_M + 6.0 + 2.25, vx=6.0, length=4.5)]) is None
    st = mon.threat(straight(), 0.0, ego_at(10.0),
                    [box("lead", FRONT_M + 6.0 + 2.25, vx=6.0, length=4.5, is_moving=False)])
    assert st is not None and st.closing_mps == pytest.approx(10.0)


def test_oncoming_traffic_beside_the_path_is_ignored_head_on_is_not() -> None:
    mon = SafetyMonitor(DIMS)
    # oncoming in the next lane, heading slightly across (a curve it follows): its constant
    # velocity crosses the path within the horizon, yet it is not a threat
    beside = box("opp", 30.0, 3.7, vx=-9.0, vy=-1.5, length=4.5, width=1.8, yaw=math.pi)
    assert mon.threat(straight(), 0.0, ego_at(10.0), [beside]) is None
    head_on = box("wrong_way", 30.0, 0.2, vx=-5.0, length=4.5, width=1.8, yaw=math.pi)
    th = mon.threat(straight(), 0.0, ego_at(10.0), [head_on])
    assert th is not None and th.object_id == "wrong_way"
    assert th.closing_mps == pytest.approx(10.0)  # only the car's own braking helps


def test_objects_off_the_path_already_touching_or_at_standstill_are_no_threat() -> None:
    mon = SafetyMonitor(DIMS)
    run = straight()
    assert mon.threat(run, 0.0, ego_at(10.0), [box("kerb", 15.0, 2.5)]) is None  # 1.0 m gap
    assert mon.threat(run, 0.0, ego_at(0.0), [box("b", FRONT_M + 1.0)]) is None
    touching = box("t", FRONT_M + 0.3)  # overlaps the bumper now
    far = box("f", FRONT_M + 5.0 + 0.5)
    th = mon.threat(run, 0.0, ego_at(3.0), [touching, far])
    assert th is not None and th.object_id == "f"
    assert mon.threat(run, 0.0, ego_at(3.0), [touching]) is None


def test_the_run_end_bounds_the_prediction() -> None:
    """The car stops at its run's end (a cusp, the finish): an object beyond is no threat."""
    mon = SafetyMonitor(DIMS)
    ob = box("b", 30.0 + FRONT_M + 2.0)
    assert mon.threat(straight(30.0), 0.0, ego_at(12.0), [ob]) is None
    assert mon.threat(straight(100.0), 0.0, ego_at(12.0), [ob]) is not None


def test_reverse_runs_are_watched_behind_the_car() -> None:
    mon = SafetyMonitor(DIMS)
    rear = 1.0  # rear overhang: the rear bumper is 1 m behind the axle
    ob = box("pole", -(rear + 1.2 + 0.25), length=0.5, width=0.5)
    th = mon.threat(straight(50.0, Gear.REVERSE), 0.0, ego_at(2.0, gear=Gear.REVERSE), [ob])
    assert th is not None
    assert th.distance_m == pytest.approx(1.2, abs=0.1)
    assert th.required_decel_mps2 == pytest.approx(4.0 / (2 * (1.2 - 0.3 - 0.3 * 2.0)), rel=0.15)


def test_latch_engages_once_holds_and_hands_back() -> None:
    p = SafetyParams(trigger_decel_mps2=5.0, hold_s=0.5)
    mon = SafetyMonitor(DIMS, p)
    run = straight()
    ob = [box("b", FRONT_M + 6.0 + 0.5)]  # 10 m/s: needs 100 / 5.4 = 18.5 m/s^2
    assert mon.update(run, 0.0, ego_at(10.0, 0.0), ob) is not None
    assert mon.engaged and mon.interventions == 1
    assert mon.update(run, 0.0, ego_at(5.0, 0.1), ob) is None  # still braking: no new count
    mon.update(run, 0.0, ego_at(0.0, 0.8), ob)
    assert mon.engaged  # standing, not yet hold_s
    mon.update(run, 0.0, ego_at(0.0, 1.35), ob)
    assert not mon.engaged and mon.interventions == 1
    # a gentle approach the planner's own braking covers never engages it
    calm = SafetyMonitor(DIMS, p)
    assert calm.update(run, 0.0, ego_at(10.0), [box("b", FRONT_M + 30.0)]) is None
    assert not calm.engaged
    off = SafetyMonitor(DIMS, SafetyParams(enabled=False))
    assert off.update(run, 0.0, ego_at(10.0, 0.0), ob) is None and not off.engaged


def test_the_controller_brakes_whatever_the_profile_says() -> None:
    run = straight()
    ctl = VehicleController(ProfileLimits(max_speed_mps=15.0), SteeringParams(),
                            safety=SafetyMonitor(DIMS, SafetyParams(brake_mps2=7.5)))
    ego = ego_at(10.0)
    ctl.start_run(run, ego)
    ctl.plan(ego, None, None)
    assert ctl.control(ego, 0.02).source != "emergency"
    assert ctl.monitor(ego, [box("b", FRONT_M + 5.0 + 0.5)]) is not None
    ctl.plan(ego, None, None)  # the planner still asks to cruise ...
    cmd = ctl.control(ego, 0.02)
    assert cmd.source == "emergency" and cmd.accel_mps2 == pytest.approx(-7.5)  # ... it brakes
    assert cmd.gear is Gear.DRIVE


def test_params_are_validated() -> None:
    with pytest.raises(ValueError, match="horizon_s"):
        SafetyParams(horizon_s=0.0)
    with pytest.raises(ValueError, match="margin_m"):
        SafetyParams(margin_m=-0.1)


def _back_up(monitor: bool, appear_at_s: float = 1.0) -> tuple[float, int, list[str], bool]:
    """A 12 m back-up (a non-final plan: it holds at its end) with a post that appears
    3.5 m behind the rear bumper once the car is reversing; the node pipeline (Basic
    Mobility, Vehicle Controller with or without the monitor) drives the plant. Returns the
    smallest gap between the rear bumper and the post [m], the interventions, the events
    and whether the car ended held."""
    from ssti_plan.drive_plan import DrivePlan
    from ssti_plan.nodes.basic_mobility import BasicMobility
    from ssti_plan.pipeline import Pipeline
    from ssti_plan.sim.plant import ActuatorCommand, Plant, PlantParams, PlantState

    run = straight(12.0, Gear.REVERSE)
    ctl = VehicleController(ProfileLimits(max_speed_mps=15.0), SteeringParams(),
                            safety=SafetyMonitor(DIMS, SafetyParams(enabled=monitor)))
    pipe = Pipeline(DrivePlan((run,), None), ctl, FRONT_M, DIMS.width_m)  # type: ignore[arg-type]
    pipe.mobility = BasicMobility(pipe.plan, FRONT_M, final=False)
    plant = Plant(PlantParams())
    state = PlantState(0.0, 0.0, 0.0, 0.0, gear=Gear.REVERSE)  # facing +x, backing to -x
    post = box("post", -(1.0 + 3.5 + 0.2), length=0.4, width=0.4)
    t, dt, gap_min, events = 0.0, 0.02, math.inf, []
    for k in range(int(14.0 / dt)):
        ego = EgoState(t, state.x_m, state.y_m, state.yaw_rad, state.v_mps, state.steer_rad,
                       state.accel_mps2, state.gear)
        objs = [post] if t >= appear_at_s else []
        if k % 5 == 0:
            events += [e.kind for e in pipe.plan_tick(ego, objs).events]
        cmd = pipe.control_tick(ego, dt)
        state = plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2, cmd.gear), dt)
        t += dt
        events += [e.kind for e in pipe.advance(t, ego)]
        rear_bumper_x = state.x_m - 1.0 * math.cos(state.yaw_rad)
        if t >= appear_at_s:
            gap_min = min(gap_min, rear_bumper_x - (post.x_m + 0.2))
    return gap_min, ctl.safety.interventions, events, pipe.mobility.held  # type: ignore[union-attr]


def test_a_backup_into_an_object_that_appears_behind_stops_short() -> None:
    """Nothing in the planner looks behind a back-up once it started: the monitor stops it,
    and the move ends there (Basic Mobility holds, the CIM would decide afresh); without the
    monitor the same back-up drives into the post (the check can fail)."""
    gap, n, events, held = _back_up(True)
    assert n == 1 and "safety.stop" in events and "safety.cut" in events
    assert 0.0 < gap < 1.5  # stopped short, by the margin and the lag
    assert held
    gap_off, n_off, events_off, _ = _back_up(False)
    assert n_off == 0 and "safety.stop" not in events_off
    assert gap_off < 0.0  # through the post
