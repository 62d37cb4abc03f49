"""Speed controller (feed-forward + PI, anti-windup) on a lagged double integrator."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import (
    ProfileLimits,
    SpeedController,
    SpeedControllerParams,
    SpeedProfiler,
)


def run(ctrl: SpeedController, ref, duration: float, drag_mps2: float = 0.0, tau_s: float = 0.3,
        dt: float = 0.02, v0: float = 0.0):
    """Plant: a' = (cmd - a) / tau, v' = a - drag (a constant resistance). ``ref(t)`` gives
    (v_ref, a_ref). Returns times, speeds, references and commands."""
    v, a = v0, 0.0
    rows = []
    for k in range(int(duration / dt)):
        t = k * dt
        v_ref, a_ref = ref(t)
        cmd = ctrl.step(v_ref, a_ref, v, dt)
        rows.append((t, v, v_ref, cmd.accel_cmd_mps2, cmd.saturated))
        a += (cmd.accel_cmd_mps2 - a) * dt / tau_s
        v = max(v + (a - drag_mps2) * dt, 0.0)
    return np.array(rows)


def test_tracks_a_jerk_limited_profile_and_removes_a_constant_drag() -> None:
    prof = SpeedProfiler(ProfileLimits(max_speed_mps=15.0)).set_speed(12.0, 0.0)

    def ref(t: float) -> tuple[float, float]:
        s = prof.at_time(t)
        return s.v_mps, s.a_mps2

    out = run(SpeedController(), ref, duration=prof.duration_s + 25.0, drag_mps2=0.3)
    err = out[:, 2] - out[:, 1]
    assert np.abs(err).max() < 0.6  # the feed-forward keeps the lag error small during the ramp
    assert abs(err[-1]) < 0.02  # integral action removes the drag offset


def test_without_integral_action_a_drag_leaves_an_offset() -> None:
    """The reference for the test above: P + feed-forward alone cannot remove the offset."""
    out = run(SpeedController(SpeedControllerParams(ki_per_s2=0.0)), lambda t: (10.0, 0.0),
              duration=40.0, drag_mps2=0.3, v0=10.0)
    # steady state of kp * e = drag
    assert out[-1, 2] - out[-1, 1] == pytest.approx(0.3 / 1.0, rel=0.02)


def test_anti_windup_limits_overshoot_after_saturation() -> None:
    """A speed step far beyond what 2 m/s^2 can follow saturates the command for seconds."""
    def step(t: float) -> tuple[float, float]:
        return 20.0, 0.0

    with_aw = run(SpeedController(SpeedControllerParams(ki_per_s2=0.5)), step, 40.0)
    without = run(SpeedController(SpeedControllerParams(ki_per_s2=0.5, anti_windup=False)),
                  step, 40.0)
    over_aw = with_aw[:, 1].max() - 20.0
    over_plain = without[:, 1].max() - 20.0
    assert with_aw[:, 4].any()  # it did saturate
    # what remains is ordinary PI overshoot from the final approach, not wind-up
    assert over_aw < 0.6
    assert over_plain > 10.0 * over_aw
    assert abs(with_aw[-1, 1] - 20.0) < 0.05


def test_command_respects_the_limits() -> None:
    p = SpeedControllerParams()
    ctrl = SpeedController(p)
    hi = ctrl.step(30.0, 1.0, 0.0, 0.05)
    lo = ctrl.step(0.0, -1.0, 30.0, 0.05)
    assert hi.accel_cmd_mps2 == p.accel_max_mps2 and hi.saturated
    assert lo.accel_cmd_mps2 == p.accel_min_mps2 and lo.saturated


def test_bad_input_and_params_are_rejected_by_name() -> None:
    with pytest.raises(ValueError, match="kp_per_s"):
        SpeedControllerParams(kp_per_s=-1.0)
    with pytest.raises(ValueError, match="dt"):
        SpeedController().step(1.0, 0.0, 1.0, 0.0)
