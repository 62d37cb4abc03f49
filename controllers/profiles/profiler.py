"""``SpeedProfiler``: ONE reused ruckig instance (one degree of freedom, the arc length) that
builds every :class:`SpeedProfile`:

* :meth:`SpeedProfiler.set_speed`: a new set speed (velocity interface);
* :meth:`SpeedProfiler.stop`: stop at a line ``d`` metres ahead (position interface, final error
  well below 0.1 m), with full-limit braking and a reported overshoot when the line is too close;
* :meth:`SpeedProfiler.curve`: ``v <= sqrt(a_lat_max / |kappa(s)|)`` along a curvature array
  (the governor of ``controllers.profiles.curve``);
* :meth:`SpeedProfiler.multi_point_turn`: rest-to-rest moves between the cusps of a K-point turn.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig, RuckigError, Trajectory

from controllers.profiles.curve import CurveGovernor
from controllers.profiles.envelope import curvature_speed_limit, speed_envelope
from controllers.profiles.model import (
    Phase,
    ProfileKind,
    ProfileLimits,
    ProfileStatus,
    SpeedProfile,
    _hold_profile,
)


class SpeedProfiler:
    """Builds :class:`SpeedProfile` objects with ONE reused ruckig instance."""

    def __init__(self, limits: ProfileLimits | None = None) -> None:
        self.limits = limits if limits is not None else ProfileLimits()
        self._ruckig = Ruckig(1)
        self._inp = InputParameter(1)
        self._traj_aux = Trajectory(1)  # the scratch trajectory of feasibility checks
        lim = self.limits
        self._inp.max_acceleration = [lim.max_accel_mps2]
        self._inp.min_acceleration = [-lim.max_decel_mps2]
        self._inp.max_jerk = [lim.max_jerk_mps3]
        self._inp.min_velocity = [0.0]

    # ------------------------------------------------------------------ ruckig core
    @contextlib.contextmanager
    def _braking(self, decel_mps2: float, jerk_mps3: float) -> Iterator[None]:
        """Temporarily brake at ``decel_mps2`` with jerk ``jerk_mps3`` (the firm stop)."""
        inp, lim = self._inp, self.limits
        if (decel_mps2, jerk_mps3) == (lim.max_decel_mps2, lim.max_jerk_mps3):
            yield
            return
        inp.min_acceleration = [-decel_mps2]
        inp.max_jerk = [jerk_mps3]
        try:
            yield
        finally:
            inp.min_acceleration = [-lim.max_decel_mps2]
            inp.max_jerk = [lim.max_jerk_mps3]

    def velocity_trajectory(
        self, v0: float, a0: float, v_target: float, out: Trajectory | None = None
    ) -> Trajectory:
        """Velocity interface from (v0, a0) to v_target with a = 0, into ``out`` (default: the
        scratch trajectory used by feasibility checks). Raises ``RuckigError``."""
        inp = self._start(ControlInterface.Velocity, v0, a0)
        inp.target_velocity = [v_target]
        inp.max_velocity = [max(v0, v_target, 1e-3)]
        return self._calculate(self._traj_aux if out is None else out, "velocity")

    def _calc_position(
        self, v0: float, a0: float, distance: float, v_max: float, out: Trajectory
    ) -> Trajectory:
        """Position interface: from (0, v0, a0) to rest at ``distance``, speed <= v_max."""
        inp = self._start(ControlInterface.Position, v0, a0)
        inp.target_position = [distance]
        inp.target_velocity = [0.0]
        inp.max_velocity = [v_max]
        return self._calculate(out, "position")

    def _start(self, interface: ControlInterface, v0: float, a0: float) -> InputParameter:
        """The input set for a plan from (0, v0, a0) that ends at a = 0 on ``interface``."""
        inp = self._inp
        inp.control_interface = interface
        inp.current_position = [0.0]
        inp.current_velocity = [v0]
        inp.current_acceleration = [a0]
        inp.target_acceleration = [0.0]
        return inp

    def _calculate(self, out: Trajectory, interface: str) -> Trajectory:
        result = self._ruckig.calculate(self._inp, out)
        if result not in (Result.Working, Result.Finished):
            raise RuckigError(f"ruckig {interface} interface returned {result}")
        return out

    # ------------------------------------------------------------------ profiles
    def set_speed(
        self, target_speed_mps: float, v0_mps: float, a0_mps2: float = 0.0
    ) -> SpeedProfile:
        """Jerk-limited change from (v0 [m/s], a0 [m/s^2]) to ``target_speed_mps`` (capped by
        the speed limit); after the change the profile cruises on at the target."""
        _check_finite(target_speed_mps=target_speed_mps, v0_mps=v0_mps, a0_mps2=a0_mps2)
        target = min(max(target_speed_mps, 0.0), self.limits.max_speed_mps)
        try:
            traj = self.velocity_trajectory(max(v0_mps, 0.0), a0_mps2, target, Trajectory(1))
        except RuckigError as exc:
            return _hold_profile(ProfileKind.SET_SPEED, v0_mps, str(exc))
        return SpeedProfile(ProfileKind.SET_SPEED, ProfileStatus.OK, trajectory=traj)

    def stop(
        self,
        distance_m: float,
        v0_mps: float,
        a0_mps2: float = 0.0,
        cruise_speed_mps: float | None = None,
        direction: int = 1,
    ) -> SpeedProfile:
        """Stop exactly ``distance_m`` [m] ahead (a stop line, the final checkpoint, a cusp).

        Drives at most ``cruise_speed_mps`` [m/s] (default: the gear's speed limit; a faster
        start is braked down first). The position interface places the stop exactly; when the
        line is too close to stop within the limits, the profile brakes at the limits and the
        status is ``STOP_OVERSHOOT``, the overshoot in the message.
        """
        _check_finite(distance_m=distance_m, v0_mps=v0_mps, a0_mps2=a0_mps2)
        if distance_m < 0.0:
            raise ValueError(f"stop: distance_m = {distance_m} must be >= 0")
        if direction not in (1, -1):
            raise ValueError(f"stop: direction = {direction} must be +1 or -1")
        lim = self.limits
        gear_max = lim.max_speed_mps if direction > 0 else lim.reverse_max_speed_mps
        v_max = gear_max if cruise_speed_mps is None else min(cruise_speed_mps, gear_max)
        return self._stop_from(distance_m, max(v0_mps, 0.0), a0_mps2, max(v_max, 1e-3), direction)

    def _stop_from(
        self, distance_m: float, v0: float, a0: float, v_max: float, direction: int
    ) -> SpeedProfile:
        tol = self.limits.stop_tolerance_m
        if distance_m <= 0.0 and v0 <= 0.0 and a0 <= 0.0:
            return SpeedProfile(
                ProfileKind.STOP, ProfileStatus.OK,
                (Phase(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, direction),), target_s_m=0.0,
            )
        traj = Trajectory(1)
        message = "line too close to stop within the limits"
        lim = self.limits
        firm = lim.firm
        comfort = (lim.max_decel_mps2, lim.max_jerk_mps3)
        gentle = (lim.stop_plan_fraction * comfort[0], comfort[1])
        # with a margin first, then at the comfortable limits, then at the vehicle's firm ones
        for decel, jerk in dict.fromkeys((gentle, comfort, firm)):
            # past the margin the car must not speed up any more: a time-optimal profile at
            # the limits would, and a tick of lag then puts the line out of reach
            cap = v_max if (decel, jerk) == gentle else \
                min(v_max, max(v0 + max(a0, 0.0) ** 2 / (2.0 * jerk), 0.05))
            try:
                with self._braking(decel, jerk):
                    self._calc_position(v0, a0, distance_m, cap, traj)
                (s_end,), _, _ = traj.at_time(traj.duration)
                err = s_end - distance_m
                if abs(err) <= tol:
                    return SpeedProfile(
                        ProfileKind.STOP, ProfileStatus.OK, trajectory=traj,
                        target_s_m=distance_m, direction=direction,
                        message="" if (decel, jerk) != firm or firm == comfort else
                        f"firm stop (braking {decel:.1f} m/s^2, jerk {jerk:.1f} m/s^3)",
                    )
                message = f"ruckig stop ended {err:+.3f} m from the line"
            except RuckigError:
                message = "line too close to stop within the limits"
        # brake at the firm limits; report where the car stops
        try:
            with self._braking(*firm):
                self.velocity_trajectory(v0, a0, 0.0, traj)
        except RuckigError as exc:
            return _hold_profile(ProfileKind.STOP, v0, str(exc), direction=direction)
        (s_end,), _, _ = traj.at_time(traj.duration)
        over = s_end - distance_m
        return SpeedProfile(
            ProfileKind.STOP,
            ProfileStatus.STOP_OVERSHOOT if over > tol else ProfileStatus.OK,
            message=f"{message}; braking at the limits stops {over:+.3f} m from it",
            target_s_m=distance_m,
            trajectory=traj,
            direction=direction,
        )

    def multi_point_turn(
        self,
        segment_lengths_m: Sequence[float],
        directions: Sequence[int],
        cruise_speed_mps: float | None = None,
    ) -> SpeedProfile:
        """Rest-to-rest moves of a K-point turn: one stop profile per segment, a full stop at
        every cusp. ``directions[i]`` is +1 (forward) or -1 (reverse) for segment i."""
        if len(segment_lengths_m) != len(directions) or not segment_lengths_m:
            raise ValueError(
                "multi_point_turn: segment_lengths_m and directions must be non-empty and "
                f"equally long (got {len(segment_lengths_m)} and {len(directions)})"
            )
        phases: list[Phase] = []
        status = ProfileStatus.OK
        messages = []
        t0 = 0.0
        s0 = 0.0
        for i, (length, direction) in enumerate(zip(segment_lengths_m, directions, strict=True)):
            if direction not in (1, -1):
                raise ValueError(f"multi_point_turn: directions[{i}] = {direction} must be +1 or -1")
            _check_finite(**{f"segment_lengths_m[{i}]": length})
            if length < 0.0:
                raise ValueError(f"multi_point_turn: segment_lengths_m[{i}] = {length} < 0")
            lim = self.limits
            gear_max = lim.max_speed_mps if direction > 0 else lim.reverse_max_speed_mps
            v_max = gear_max if cruise_speed_mps is None else min(cruise_speed_mps, gear_max)
            seg = self._stop_from(length, 0.0, 0.0, v_max, direction)
            if not seg.success:
                status = seg.status
                messages.append(f"segment {i}: {seg.message}")
            phases.extend(ph._replace(t0_s=ph.t0_s + t0, s0_m=ph.s0_m + s0) for ph in seg.phases)
            t0 += seg.duration_s
            s0 += length
        return SpeedProfile(
            ProfileKind.MULTI_POINT, status, tuple(phases), "; ".join(messages), target_s_m=s0
        )

    def curve(
        self,
        s_m: np.ndarray,
        curvature_1pm: np.ndarray,
        v0_mps: float,
        a0_mps2: float = 0.0,
        end_speed_mps: float | None = None,
        dt_s: float = 0.1,
        max_steps: int = 20000,
    ) -> SpeedProfile:
        """Jerk-limited profile along a path with curvature ``curvature_1pm`` at arc lengths
        ``s_m`` (strictly increasing), keeping ``v <= sqrt(a_lat_max / |kappa|)``.

        A governor steps in ``dt_s``: it steers ruckig (velocity interface) towards the
        forward/backward-pass envelope, accepting a step only if full-limit braking from the
        resulting state stays under every cap ahead; otherwise it brakes towards the binding
        cap (or to a stop). Braking is the pointwise-slowest motion, so the caps hold whenever
        the start state allows it; if not, ``CAP_EXCEEDED`` reports the excess.
        """
        s = np.asarray(s_m, dtype=float)
        k = np.asarray(curvature_1pm, dtype=float)
        if s.ndim != 1 or s.shape != k.shape or len(s) < 2:
            raise ValueError(
                f"curve: s_m and curvature_1pm must be 1-D arrays of equal length >= 2 "
                f"(got shapes {s.shape} and {k.shape})"
            )
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(k))):
            raise ValueError("curve: s_m and curvature_1pm must be finite")
        if np.any(np.diff(s) <= 0.0):
            raise ValueError("curve: s_m must be strictly increasing")
        _check_finite(v0_mps=v0_mps, a0_mps2=a0_mps2)
        lim = self.limits
        cap = curvature_speed_limit(k, lim.max_lat_accel_mps2, lim.max_speed_mps)
        if end_speed_mps is not None:
            if not end_speed_mps > 0.0:
                raise ValueError(
                    f"curve: end_speed_mps = {end_speed_mps} must be > 0 (use stop() to stop)"
                )
            cap[-1] = min(cap[-1], end_speed_mps)
        # the governor steers towards the braking (backward-pass) envelope; ruckig itself
        # supplies the jerk-limited acceleration out of slow sections
        env = speed_envelope(s, cap, None, lim.max_accel_mps2, lim.max_decel_mps2)
        return CurveGovernor(
            self.limits, self.velocity_trajectory, s, cap, env, dt_s, max_steps
        ).run(max(v0_mps, 0.0), a0_mps2)


def _check_finite(**values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value} must be finite")
