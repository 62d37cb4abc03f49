"""The simulated vehicle: a kinematic bicycle about the rear axle with actuator lag.

State (rear-axle reference point, local metric frame): x, y [m], yaw [rad], signed speed v
[m/s] (negative in reverse), steer angle [rad], actual longitudinal acceleration [m/s^2].
Inputs: a steer-angle command and an acceleration command along the direction of the
selected gear. Actuators follow their commands through first-order lags; the steering
also has a rate limit and an angle limit. The speed never crosses zero against the gear:
braking to a stop holds zero (a real car does not roll back by braking).

Integration: classical RK4 on (x, y, yaw) with the lagged actuators advanced exactly
(the first-order lag solved in closed form over the step), so a constant-steer run traces a
circle of radius wheelbase / tan(steer) to integration error O(dt^4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from controllers import wrap_angle_rad
from ssti_plan.messages import Gear


@dataclass(frozen=True)
class PlantParams:
    """Plant parameters (vehicle geometry and actuators)."""

    wheelbase_m: float = 2.8
    max_steer_rad: float = math.atan(2.8 / 6.0)
    max_steer_rate_radps: float = 0.7
    steer_lag_s: float = 0.1
    accel_lag_s: float = 0.25
    max_accel_mps2: float = 3.0
    max_brake_mps2: float = 9.0
    max_speed_mps: float = 30.0
    max_reverse_speed_mps: float = 5.0

    def __post_init__(self) -> None:
        for name in ("wheelbase_m", "max_steer_rad", "max_steer_rate_radps", "max_accel_mps2",
                     "max_brake_mps2", "max_speed_mps", "max_reverse_speed_mps"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"PlantParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("steer_lag_s", "accel_lag_s"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"PlantParams.{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class PlantState:
    """The vehicle's true state (rear axle)."""

    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0
    steer_rad: float = 0.0
    accel_mps2: float = 0.0
    gear: Gear = Gear.DRIVE


@dataclass(frozen=True)
class ActuatorCommand:
    """What the vehicle controller sends to the plant."""

    steer_rad: float
    accel_mps2: float
    gear: Gear = Gear.DRIVE


def _lag(current: float, target: float, tau_s: float, dt_s: float) -> float:
    if tau_s <= 0.0:
        return target
    return target + (current - target) * math.exp(-dt_s / tau_s)


class Plant:
    """Advances a :class:`PlantState` by ``dt_s`` under an :class:`ActuatorCommand`."""

    def __init__(self, params: PlantParams = PlantParams()) -> None:
        self.params = params

    def step(self, state: PlantState, cmd: ActuatorCommand, dt_s: float) -> PlantState:
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        if not (math.isfinite(cmd.steer_rad) and math.isfinite(cmd.accel_mps2)):
            raise ValueError(f"non-finite actuator command {cmd}")
        p = self.params
        # steering: lag toward the clipped command, then rate and angle limits
        steer_cmd = max(-p.max_steer_rad, min(p.max_steer_rad, cmd.steer_rad))
        steer_new = _lag(state.steer_rad, steer_cmd, p.steer_lag_s, dt_s)
        max_d = p.max_steer_rate_radps * dt_s
        steer_new = state.steer_rad + max(-max_d, min(max_d, steer_new - state.steer_rad))
        steer_new = max(-p.max_steer_rad, min(p.max_steer_rad, steer_new))

        gear = cmd.gear
        a_cmd = max(-p.max_brake_mps2, min(p.max_accel_mps2, cmd.accel_mps2))
        if gear is Gear.PARK:
            a_cmd = -p.max_brake_mps2
        a_new = _lag(state.accel_mps2, a_cmd, p.accel_lag_s, dt_s)

        # speed along the gear direction; a gear change while moving brakes first
        sign = gear.sign
        moving_against = state.v_mps * sign < 0.0 or (sign == 0.0 and state.v_mps != 0.0)
        speed = abs(state.v_mps)
        if moving_against:
            # the gear does not match the motion: brake the existing motion to zero
            speed_new = max(0.0, speed - p.max_brake_mps2 * dt_s)
            v_sign = math.copysign(1.0, state.v_mps)
        else:
            speed_new = speed + a_new * dt_s
            cap = p.max_reverse_speed_mps if sign < 0 else p.max_speed_mps
            speed_new = max(0.0, min(cap, speed_new))
            v_sign = sign if sign != 0.0 else 0.0
        v0 = state.v_mps
        v1 = v_sign * speed_new

        # RK4 on the pose with v and steer linear over the step
        def f(yaw: float, v: float, steer: float) -> tuple[float, float, float]:
            return v * math.cos(yaw), v * math.sin(yaw), v * math.tan(steer) / p.wheelbase_m

        s0, s1 = state.steer_rad, steer_new
        sm, vm = 0.5 * (s0 + s1), 0.5 * (v0 + v1)
        k1 = f(state.yaw_rad, v0, s0)
        k2 = f(state.yaw_rad + 0.5 * dt_s * k1[2], vm, sm)
        k3 = f(state.yaw_rad + 0.5 * dt_s * k2[2], vm, sm)
        k4 = f(state.yaw_rad + dt_s * k3[2], v1, s1)
        dx = dt_s / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dy = dt_s / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        dyaw = dt_s / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        actual_accel = (speed_new - speed) / dt_s
        return replace(
            state,
            x_m=state.x_m + dx,
            y_m=state.y_m + dy,
            yaw_rad=wrap_angle_rad(state.yaw_rad + dyaw),
            v_mps=v1,
            steer_rad=steer_new,
            accel_mps2=a_new if not moving_against else -actual_accel,
            gear=gear,
        )
