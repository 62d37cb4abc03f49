"""The simulated plant against closed-form kinematics."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.sim.plant import ActuatorCommand, Gear, Plant, PlantParams, PlantState

NOLAG = PlantParams(steer_lag_s=0.0, accel_lag_s=0.0, max_steer_rate_radps=100.0)


def run(plant: Plant, state: PlantState, cmd: ActuatorCommand, t_s: float, dt_s: float = 0.02):
    for _ in range(round(t_s / dt_s)):
        state = plant.step(state, cmd, dt_s)
    return state


def test_straight_constant_speed_20mps_for_2s_is_40m() -> None:
    s = run(Plant(NOLAG), PlantState(0, 0, 0, v_mps=20.0), ActuatorCommand(0.0, 0.0), 2.0)
    assert s.x_m == pytest.approx(40.0, abs=1e-9)
    assert s.y_m == pytest.approx(0.0, abs=1e-12)


def test_constant_steer_traces_circle_of_min_radius() -> None:
    p = NOLAG
    r = p.wheelbase_m / math.tan(p.max_steer_rad)
    assert r == pytest.approx(6.0)
    v = 3.0
    t_full = 2 * math.pi * r / v
    s0 = PlantState(0, 0, 0, v_mps=v, steer_rad=p.max_steer_rad)
    s = run(Plant(p), s0, ActuatorCommand(p.max_steer_rad, 0.0), t_full / 4, dt_s=t_full / 4 / 200)
    # a quarter circle to the left from the origin heading +x ends at (r, r) heading +y
    assert s.x_m == pytest.approx(r, abs=1e-6)
    assert s.y_m == pytest.approx(r, abs=1e-6)
    assert s.yaw_rad == pytest.approx(math.pi / 2, abs=1e-8)


def test_constant_accel_distance() -> None:
    s = run(Plant(NOLAG), PlantState(0, 0, 0), ActuatorCommand(0.0, 2.0), 3.0)
    assert s.v_mps == pytest.approx(6.0, abs=1e-9)
    assert s.x_m == pytest.approx(0.5 * 2.0 * 9.0, abs=1e-6)


def test_braking_stops_and_holds_zero() -> None:
    s = run(Plant(NOLAG), PlantState(0, 0, 0, v_mps=5.0), ActuatorCommand(0.0, -5.0), 3.0)
    assert s.v_mps == 0.0
    assert s.x_m == pytest.approx(2.5, abs=0.02)  # v^2 / 2a


def test_reverse_gear_moves_backward() -> None:
    s = run(Plant(NOLAG), PlantState(0, 0, 0, gear=Gear.REVERSE),
            ActuatorCommand(0.0, 1.0, Gear.REVERSE), 2.0)
    assert s.v_mps == pytest.approx(-2.0)
    assert s.x_m == pytest.approx(-2.0, abs=1e-6)


def test_steer_rate_and_angle_limits() -> None:
    p = PlantParams(steer_lag_s=0.0)
    s = Plant(p).step(PlantState(0, 0, 0), ActuatorCommand(1.0, 0.0), 0.1)
    assert s.steer_rad == pytest.approx(p.max_steer_rate_radps * 0.1)
    s = run(Plant(p), PlantState(0, 0, 0), ActuatorCommand(1.0, 0.0), 5.0)
    assert s.steer_rad == pytest.approx(p.max_steer_rad)


def test_bad_inputs_are_errors_not_nan() -> None:
    plant = Plant()
    with pytest.raises(ValueError, match="non-finite"):
        plant.step(PlantState(0, 0, 0), ActuatorCommand(float("nan"), 0.0), 0.02)
    with pytest.raises(ValueError, match="dt_s"):
        plant.step(PlantState(0, 0, 0), ActuatorCommand(0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="wheelbase_m"):
        PlantParams(wheelbase_m=0.0)


@settings(max_examples=60, deadline=None)
@given(
    v=st.floats(-4.0, 25.0),
    steer=st.floats(-1.0, 1.0),
    accel=st.floats(-20.0, 20.0),
    gear=st.sampled_from(list(Gear)),
)
def test_limits_hold_for_any_command(v: float, steer: float, accel: float, gear: Gear) -> None:
    p = PlantParams()
    s = PlantState(0, 0, 0, v_mps=v)
    for _ in range(20):
        s = Plant(p).step(s, ActuatorCommand(steer, accel, gear), 0.05)
        assert abs(s.steer_rad) <= p.max_steer_rad + 1e-12
        assert -p.max_reverse_speed_mps - 4.0 <= s.v_mps <= p.max_speed_mps
        assert all(math.isfinite(z) for z in (s.x_m, s.y_m, s.yaw_rad, s.v_mps))
    if gear is Gear.PARK:
        assert abs(s.v_mps) <= max(abs(v) - 20 * 0.05 * p.max_brake_mps2, 0.0) + 1e-9
