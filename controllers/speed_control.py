"""Longitudinal speed controller: acceleration feed-forward plus PI on the speed error, with
anti-windup, tracking a speed profile's (v, a)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SpeedCommand", "SpeedController", "SpeedControllerParams"]


@dataclass(frozen=True)
class SpeedControllerParams:
    """Gains and limits.

    kp_per_s: proportional gain [(m/s^2)/(m/s)]; ki_per_s2: integral gain [(m/s^2)/m];
    accel_min_mps2 / accel_max_mps2: command limits [m/s^2];
    anti_windup: conditional integration (the integrator freezes while the output is
    saturated and the error would push it further); False gives a plain PI (a baseline);
    integrator_limit_mps2: bound on the integral term [m/s^2].
    """

    kp_per_s: float = 1.0
    ki_per_s2: float = 0.3
    accel_min_mps2: float = -4.0
    accel_max_mps2: float = 2.0
    anti_windup: bool = True
    integrator_limit_mps2: float = 2.0

    def __post_init__(self) -> None:
        for name in ("kp_per_s", "accel_max_mps2", "integrator_limit_mps2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SpeedControllerParams.{name} = {value} must be > 0")
        if not (math.isfinite(self.ki_per_s2) and self.ki_per_s2 >= 0.0):
            raise ValueError(f"SpeedControllerParams.ki_per_s2 = {self.ki_per_s2} must be >= 0")
        if not self.accel_min_mps2 < 0.0:
            raise ValueError(
                f"SpeedControllerParams.accel_min_mps2 = {self.accel_min_mps2} must be < 0"
            )


@dataclass(frozen=True)
class SpeedCommand:
    """One tick: accel_cmd_mps2 (limited) [m/s^2]; its feed-forward, P and I parts [m/s^2];
    speed_error_mps = v_ref - v [m/s]; saturated: the command was limited."""

    accel_cmd_mps2: float
    feedforward_mps2: float
    p_term_mps2: float
    i_term_mps2: float
    speed_error_mps: float
    saturated: bool


class SpeedController:
    """``a = a_ref + kp (v_ref - v) + ki * integral(v_ref - v)``, limited, anti-windup."""

    def __init__(self, params: SpeedControllerParams | None = None) -> None:
        self.params = params if params is not None else SpeedControllerParams()
        self._i_term = 0.0

    def reset(self) -> None:
        self._i_term = 0.0

    def step(
        self, v_ref_mps: float, a_ref_mps2: float, v_mps: float, dt_s: float
    ) -> SpeedCommand:
        """Command for the next ``dt_s`` [s] tracking (v_ref [m/s], a_ref [m/s^2]) from the
        measured speed ``v_mps`` [m/s] (speeds along the direction of travel)."""
        p = self.params
        if not all(math.isfinite(x) for x in (v_ref_mps, a_ref_mps2, v_mps, dt_s)) or dt_s <= 0:
            raise ValueError(
                f"SpeedController.step: non-finite input or dt_s <= 0 (v_ref={v_ref_mps}, "
                f"a_ref={a_ref_mps2}, v={v_mps}, dt={dt_s})"
            )
        err = v_ref_mps - v_mps
        p_term = p.kp_per_s * err
        raw = a_ref_mps2 + p_term + self._i_term
        cmd = min(max(raw, p.accel_min_mps2), p.accel_max_mps2)
        saturated = cmd != raw
        pushing_out = (raw > p.accel_max_mps2 and err > 0.0) or (
            raw < p.accel_min_mps2 and err < 0.0
        )
        i_used = self._i_term
        if not (p.anti_windup and pushing_out):
            lim = p.integrator_limit_mps2 if p.anti_windup else math.inf
            self._i_term = min(max(self._i_term + p.ki_per_s2 * err * dt_s, -lim), lim)
        return SpeedCommand(cmd, a_ref_mps2, p_term, i_used, err, saturated)
