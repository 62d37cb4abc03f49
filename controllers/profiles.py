"""Jerk-limited speed profiles along a path, computed with ruckig.

A :class:`SpeedProfile` is a list of constant-jerk phases (exactly what ruckig plans), so it can
be evaluated at any time (:meth:`SpeedProfile.at_time`), at any distance along the path
(:meth:`SpeedProfile.at_distance`) and sampled on a grid (:meth:`SpeedProfile.sample`).
``s`` is the arc length along the path [m] (it grows in reverse gear too), ``v`` the speed
along it [m/s] (never negative), ``direction`` +1 forward, -1 reverse.

:class:`SpeedProfiler` owns ONE ruckig instance (one degree of freedom: the arc length) and
reuses it for every profile:

* :meth:`SpeedProfiler.set_speed`: a new set speed (velocity interface);
* :meth:`SpeedProfiler.stop`: stop at a line ``d`` metres ahead (position interface, final error
  well below 0.1 m), with full-limit braking and a reported overshoot when the line is too close;
* :meth:`SpeedProfiler.curve`: ``v <= sqrt(a_lat_max / |kappa(s)|)`` along a curvature array: a
  forward/backward-pass envelope is the target, and a braking-feasibility governor makes the
  result jerk-limited while keeping it under the curvature caps;
* :meth:`SpeedProfiler.multi_point_turn`: rest-to-rest moves between the cusps of a K-point turn.
"""

from __future__ import annotations

import bisect
import contextlib
import enum
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig, RuckigError, Trajectory

__all__ = [
    "Phase",
    "ProfileKind",
    "ProfileLimits",
    "ProfileSamples",
    "ProfileState",
    "ProfileStatus",
    "SpeedProfile",
    "SpeedProfiler",
    "curvature_speed_limit",
    "speed_envelope",
]

_EPS_T = 1e-12


class ProfileKind(enum.Enum):
    SET_SPEED = "set_speed"
    STOP = "stop"
    CURVE = "curve"
    MULTI_POINT = "multi_point"


class ProfileStatus(enum.Enum):
    """OK, or why the profile does not do what was asked (it is still a valid motion)."""

    OK = "ok"
    STOP_OVERSHOOT = "stop_overshoot"  # line too close: braking at the limits ends past it
    CAP_EXCEEDED = "cap_exceeded"  # a curvature cap cannot be met from the start state
    RUCKIG_ERROR = "ruckig_error"
    STEP_LIMIT = "step_limit"  # the curve governor did not reach the path end

    @property
    def success(self) -> bool:
        return self is ProfileStatus.OK


@dataclass(frozen=True)
class ProfileLimits:
    """Kinematic limits of a profile (SI, all positive).

    max_speed_mps: forward speed limit [m/s]; reverse_max_speed_mps: in reverse [m/s];
    max_accel_mps2 / max_decel_mps2: longitudinal limits [m/s^2]; max_jerk_mps3 [m/s^3];
    max_lat_accel_mps2: lateral acceleration allowed in curves [m/s^2];
    stop_tolerance_m: accepted final error of a stop [m];
    firm_decel_mps2 / firm_jerk_mps3: the vehicle's own braking and jerk limits, used only
    when a stop cannot be made exactly within the comfortable ones (a cusp reached ahead of
    the profile): a firmer stop on the line beats a comfortable one past it. Default (None):
    the comfortable limits, i.e. no firmer stop;
    stop_plan_fraction: a stop is planned at this fraction of the comfortable braking limit
    when it can be (the jerk limit stays: a lower one would carry a start acceleration
    further past the speed limit), so that a car running a little ahead of its profile (actuator lag)
    still stops on the line within them: a time-optimal profile at the limits has no margin.
    """

    max_speed_mps: float = 15.0
    reverse_max_speed_mps: float = 2.0
    max_accel_mps2: float = 1.5
    max_decel_mps2: float = 2.5
    max_jerk_mps3: float = 1.5
    max_lat_accel_mps2: float = 2.0
    stop_tolerance_m: float = 0.1
    firm_decel_mps2: float | None = None
    firm_jerk_mps3: float | None = None
    stop_plan_fraction: float = 0.75

    def __post_init__(self) -> None:
        for name in (
            "max_speed_mps",
            "reverse_max_speed_mps",
            "max_accel_mps2",
            "max_decel_mps2",
            "max_jerk_mps3",
            "max_lat_accel_mps2",
            "stop_tolerance_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"ProfileLimits.{name} = {value} must be finite and > 0")
        for name, comfort in (("firm_decel_mps2", self.max_decel_mps2),
                              ("firm_jerk_mps3", self.max_jerk_mps3)):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= comfort):
                raise ValueError(f"ProfileLimits.{name} = {value} must be finite and >= the "
                                 f"comfortable limit {comfort}")
        if not 0.0 < self.stop_plan_fraction <= 1.0:
            raise ValueError(f"ProfileLimits.stop_plan_fraction = {self.stop_plan_fraction} "
                             "must be in (0, 1]")

    @property
    def firm(self) -> tuple[float, float]:
        """(decel [m/s^2], jerk [m/s^3]) of a firm stop."""
        return (self.firm_decel_mps2 or self.max_decel_mps2,
                self.firm_jerk_mps3 or self.max_jerk_mps3)


class Phase(NamedTuple):
    """A constant-jerk piece: starts at t0_s [s] with state (s0_m [m], v0_mps [m/s],
    a0_mps2 [m/s^2]) and lasts duration_s [s] at jerk j_mps3 [m/s^3]; direction +1/-1.

    A NamedTuple (immutable, typed) rather than a dataclass: profiles hold many of them and
    building one must cost well under a microsecond.
    """

    t0_s: float
    duration_s: float
    s0_m: float
    v0_mps: float
    a0_mps2: float
    j_mps3: float
    direction: int = 1

    def state(self, tau_s: float) -> tuple[float, float, float]:
        """(s [m], v [m/s], a [m/s^2]) at ``tau_s`` after the phase start."""
        j, a, v = self.j_mps3, self.a0_mps2, self.v0_mps
        return (
            self.s0_m + tau_s * (v + tau_s * (0.5 * a + tau_s * j / 6.0)),
            v + tau_s * (a + 0.5 * j * tau_s),
            a + j * tau_s,
        )


@dataclass(frozen=True)
class ProfileState:
    """The profile at one instant: time [s], arc length [m], speed [m/s], accel [m/s^2],
    direction (+1 forward, -1 reverse)."""

    t_s: float
    s_m: float
    v_mps: float
    a_mps2: float
    direction: int


@dataclass(frozen=True)
class ProfileSamples:
    """A profile sampled on a time grid (arrays of equal length, same units as ProfileState)."""

    t_s: np.ndarray
    s_m: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    j_mps3: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class SpeedProfile:
    """A jerk-limited motion along the path.

    kind: what was asked; status: OK or why not; message: detail for a non-OK status;
    target_s_m: the stop line / path end asked for (None for a set-speed change);
    max_cap_excess_mps: largest speed above a curvature cap.
    The motion is either ``phase_data`` (constant-jerk phases contiguous in time from t = 0) or
    a single ruckig ``trajectory`` from s = 0 at t = 0 in ``direction``; :attr:`phases` gives
    the phases in both cases (extracted lazily, so building a profile stays cheap).
    """

    kind: ProfileKind
    status: ProfileStatus
    phase_data: tuple[Phase, ...] = ()
    message: str = ""
    target_s_m: float | None = None
    max_cap_excess_mps: float = 0.0
    trajectory: Trajectory | None = field(default=None, repr=False, compare=False)
    direction: int = 1

    def __post_init__(self) -> None:
        if not self.phase_data and self.trajectory is None:
            raise ValueError("SpeedProfile needs phase_data or a trajectory")

    @property
    def success(self) -> bool:
        return self.status.success

    @cached_property
    def phases(self) -> tuple[Phase, ...]:
        """The constant-jerk phases of the whole profile."""
        if self.phase_data:
            return self.phase_data
        assert self.trajectory is not None
        return tuple(_trajectory_phases(self.trajectory, 0.0, 0.0, self.direction))

    @cached_property
    def _starts(self) -> list[float]:
        return [ph.t0_s for ph in self.phases]

    @cached_property
    def duration_s(self) -> float:
        """Total duration [s]."""
        if self.trajectory is not None and not self.phase_data:
            return float(self.trajectory.duration)
        last = self.phases[-1]
        return last.t0_s + last.duration_s

    @cached_property
    def final_state(self) -> ProfileState:
        """The state at the end of the profile."""
        last = self.phases[-1]
        s, v, a = last.state(last.duration_s)
        return ProfileState(self.duration_s, s, v, a, last.direction)

    @property
    def distance_m(self) -> float:
        """Arc length covered by the end of the profile [m]."""
        return self.final_state.s_m - self.phases[0].s0_m

    def at_time(self, t_s: float) -> ProfileState:
        """The state at time ``t_s`` [s]; before 0 the start, after the end the final speed is
        held (a stop stays stopped, a speed change cruises on)."""
        if t_s >= self.duration_s:
            fin = self.final_state
            dt = t_s - fin.t_s
            return ProfileState(t_s, fin.s_m + fin.v_mps * dt, fin.v_mps, 0.0, fin.direction)
        t = max(t_s, 0.0)
        if self.trajectory is not None and not self.phase_data:
            (s,), (v,), (a,) = self.trajectory.at_time(t)
            return ProfileState(t, s, v, a, self.direction)
        ph = self.phases[max(bisect.bisect_right(self._starts, t) - 1, 0)]
        s, v, a = ph.state(t - ph.t0_s)
        return ProfileState(t, s, v, a, ph.direction)

    def time_at_distance(self, s_m: float) -> float:
        """First time [s] the profile reaches arc length ``s_m``; ``inf`` if it never does."""
        phases = self.phases
        if s_m <= phases[0].s0_m:
            return 0.0
        i = bisect.bisect_right([ph.s0_m for ph in phases], s_m) - 1
        for ph in phases[max(i - 1, 0) :]:
            if ph.state(ph.duration_s)[0] >= s_m:
                return ph.t0_s + _solve_phase_time(ph, s_m)
        fin = self.final_state
        if fin.v_mps > 1e-9:
            return fin.t_s + (s_m - fin.s_m) / fin.v_mps
        return math.inf

    def at_distance(self, s_m: float) -> ProfileState:
        """The state when the profile first reaches ``s_m`` [m] (the final state if never)."""
        t = self.time_at_distance(s_m)
        if math.isinf(t):
            return self.final_state
        return self.at_time(t)

    def sample(self, dt_s: float = 0.05) -> ProfileSamples:
        """The profile on the grid 0, dt, 2 dt, ..., ending with the exact final instant."""
        if not dt_s > 0.0:
            raise ValueError(f"sample: dt_s = {dt_s} must be > 0")
        t = np.arange(0.0, self.duration_s, dt_s)
        t = t[t < self.duration_s - 1e-9]  # no near-duplicate of the end instant
        t = np.append(t, self.duration_s)
        return self.sample_at(t)

    def sample_at(self, t_s: np.ndarray) -> ProfileSamples:
        """The profile at the given times [s] (vectorised :meth:`at_time`)."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, None)
        arr = self._arrays
        idx = np.clip(np.searchsorted(arr[0], t, side="right") - 1, 0, len(arr[0]) - 1)
        tau = np.minimum(t - arr[0][idx], arr[1][idx])
        extra = t - arr[0][idx] - tau  # time beyond the end of the profile
        extra = np.where(extra > 1e-9, extra, 0.0)
        s0, v0, a0, j = arr[2][idx], arr[3][idx], arr[4][idx], arr[5][idx]
        v = v0 + tau * (a0 + 0.5 * j * tau)
        s = s0 + tau * (v0 + tau * (0.5 * a0 + tau * j / 6.0)) + v * extra
        a = np.where(extra > 0.0, 0.0, a0 + j * tau)
        jj = np.where(extra > 0.0, 0.0, j)
        return ProfileSamples(t, s, v, a, jj, arr[6][idx].astype(int))

    @cached_property
    def _arrays(self) -> tuple[np.ndarray, ...]:
        cols = np.array(self.phases, dtype=float).reshape(-1, 7)
        return tuple(cols[:, i].copy() for i in range(7))


def _trajectory_phases(
    traj: Trajectory, t0: float, s0: float, direction: int, until_s: float = math.inf
) -> list[Phase]:
    """A ruckig trajectory's constant-jerk phases, offset to (t0, s0), cut at ``until_s``.

    Past its end, a trajectory cut later than its duration cruises at its final speed.
    """
    prof = traj.profiles[0][0]
    out: list[Phase] = []
    t = 0.0
    brake = prof.brake
    pieces: list[tuple[float, float, float, float, float]] = []
    if brake.duration > 0.0:
        bt, bp, bv, ba, bj = brake.t, brake.p, brake.v, brake.a, brake.j
        pieces += [(bt[i], bp[i], bv[i], ba[i], bj[i]) for i in (0, 1)]
    pt, pp, pv, pa, pj = prof.t, prof.p, prof.v, prof.a, prof.j
    pieces += zip(pt, pp, pv, pa, pj, strict=False)
    for dur, p, v, a, j in pieces:
        if dur <= _EPS_T:
            continue
        if t >= until_s:
            break
        d = min(dur, until_s - t)
        out.append(Phase(t0 + t, d, s0 + p, v, a, j, direction))
        t += dur
    if math.isfinite(until_s) and t < until_s:
        out.append(Phase(t0 + t, until_s - t, s0 + pp[7], pv[7], 0.0, 0.0, direction))
    if not out:  # already at the target: a zero-length hold keeps the profile well formed
        out.append(Phase(t0, 0.0, s0 + pp[7], pv[7], pa[7], 0.0, direction))
    return out


def _solve_phase_time(ph: Phase, s_m: float) -> float:
    """Time into phase ``ph`` at which it reaches ``s_m`` (s is monotone: v >= 0)."""
    lo, hi = 0.0, ph.duration_s
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if ph.state(mid)[0] < s_m:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-10:
            break
    return hi


def curvature_speed_limit(
    curvature_1pm: np.ndarray, max_lat_accel_mps2: float, max_speed_mps: float
) -> np.ndarray:
    """Speed cap [m/s] from curvature: ``min(v_max, sqrt(a_lat_max / |kappa|))``."""
    k = np.abs(np.asarray(curvature_1pm, dtype=float))
    with np.errstate(divide="ignore"):
        cap = np.sqrt(max_lat_accel_mps2 / k)
    return np.minimum(cap, max_speed_mps)


def speed_envelope(
    s_m: np.ndarray,
    cap_mps: np.ndarray,
    v0_mps: float | None,
    max_accel_mps2: float,
    max_decel_mps2: float,
) -> np.ndarray:
    """Forward/backward-pass envelope [m/s] under the caps with acceleration limits (infinite
    jerk): the fastest speed at each ``s`` from which every later cap can still be met
    (backward pass) and that can be reached from ``v0_mps`` (forward pass; skipped when
    ``v0_mps`` is None)."""
    s = np.asarray(s_m, dtype=float)
    v = np.array(cap_mps, dtype=float)
    ds = np.diff(s)
    for i in range(len(v) - 2, -1, -1):  # backward: braking into later caps
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * max_decel_mps2 * ds[i]))
    if v0_mps is None:
        return v
    cur = max(v0_mps, 0.0)
    for i in range(len(v)):  # forward: accelerating out of earlier points
        if i > 0:
            cur = math.sqrt(cur * cur + 2.0 * max_accel_mps2 * ds[i - 1])
        # a start above the envelope keeps its speed here: the governor brakes it down
        cur = min(cur, v[i]) if i > 0 or cur <= v[i] else cur
        v[i] = cur
    return v


class SpeedProfiler:
    """Builds :class:`SpeedProfile` objects with ONE reused ruckig instance."""

    def __init__(self, limits: ProfileLimits | None = None) -> None:
        self.limits = limits if limits is not None else ProfileLimits()
        self._ruckig = Ruckig(1)
        self._inp = InputParameter(1)
        self._traj = Trajectory(1)
        self._traj_aux = Trajectory(1)  # for feasibility checks that must not clobber _traj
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

    def _calc_velocity(
        self, v0: float, a0: float, v_target: float, out: Trajectory | None = None
    ) -> Trajectory:
        """Velocity interface from (v0, a0) to v_target with a = 0, into ``out`` (default: the
        scratch trajectory used by feasibility checks)."""
        inp = self._inp
        inp.control_interface = ControlInterface.Velocity
        inp.current_position = [0.0]
        inp.current_velocity = [v0]
        inp.current_acceleration = [a0]
        inp.target_velocity = [v_target]
        inp.target_acceleration = [0.0]
        inp.max_velocity = [max(v0, v_target, 1e-3)]
        traj = self._traj_aux if out is None else out
        result = self._ruckig.calculate(inp, traj)
        if result not in (Result.Working, Result.Finished):
            raise RuckigError(f"ruckig velocity interface returned {result}")
        return traj

    def _calc_position(
        self, v0: float, a0: float, distance: float, v_max: float, out: Trajectory
    ) -> Trajectory:
        """Position interface: from (0, v0, a0) to rest at ``distance``, speed <= v_max."""
        inp = self._inp
        inp.control_interface = ControlInterface.Position
        inp.current_position = [0.0]
        inp.current_velocity = [v0]
        inp.current_acceleration = [a0]
        inp.target_position = [distance]
        inp.target_velocity = [0.0]
        inp.target_acceleration = [0.0]
        inp.max_velocity = [v_max]
        result = self._ruckig.calculate(inp, out)
        if result not in (Result.Working, Result.Finished):
            raise RuckigError(f"ruckig position interface returned {result}")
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
            traj = self._calc_velocity(max(v0_mps, 0.0), a0_mps2, target, Trajectory(1))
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
                self._calc_velocity(v0, a0, 0.0, traj)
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
        return _CurveGovernor(self, s, cap, env, dt_s, max_steps).run(max(v0_mps, 0.0), a0_mps2)


class _CurveGovernor:
    """Time-stepping braking-feasibility governor behind :meth:`SpeedProfiler.curve`."""

    def __init__(
        self,
        profiler: SpeedProfiler,
        s: np.ndarray,
        cap: np.ndarray,
        env: np.ndarray,
        dt_s: float,
        max_steps: int,
    ) -> None:
        self.p = profiler
        self.s = s
        self.cap = cap
        self.env = env
        self.dt = dt_s
        self.max_steps = max_steps
        lim = profiler.limits
        self.t_jerk = max(lim.max_accel_mps2, lim.max_decel_mps2) / lim.max_jerk_mps3
        self.n_brake_samples = 40

    def _excess_along(self, traj: Trajectory, s0: float, v_peak: float) -> float:
        """Largest speed above the caps [m/s] along ``traj`` started at arc length ``s0``
        (or an upper bound of it that is <= 0 when the trajectory is clearly below them);
        ``v_peak`` [m/s] bounds the trajectory's speed."""
        (s_end,), _, _ = traj.at_time(traj.duration)
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + s_end, side="right"))
        # cheap bound first: the fastest speed of the trajectory against the lowest cap on the
        # cell range it covers (caps are linear between nodes, so the end cells count too)
        lo_cell = max(i0 - 1, 0)
        cap_min = float(np.min(self.cap[lo_cell : min(max(i1, i0 + 1) + 1, len(self.cap))]))
        bound = v_peak - cap_min
        if bound <= 0.0:
            return bound
        t = np.linspace(0.0, traj.duration, self.n_brake_samples)
        prof = SpeedProfile(
            ProfileKind.CURVE, ProfileStatus.OK, tuple(_trajectory_phases(traj, 0.0, s0, 1))
        )
        smp = prof.sample_at(t)
        excess = float(np.max(smp.v_mps - np.interp(smp.s_m, self.s, self.cap)))
        i0 = int(np.searchsorted(self.s, s0, side="left"))
        i1 = int(np.searchsorted(self.s, smp.s_m[-1], side="right"))
        if i1 > i0:  # the grid nodes inside, so narrow cap dips are not stepped over
            v_at = np.interp(self.s[i0:i1], smp.s_m, smp.v_mps)
            excess = max(excess, float(np.max(v_at - self.cap[i0:i1])))
        return excess

    def _witness(self, s0: float, v0: float, a0: float) -> tuple[float, float]:
        """Is there a full-limit braking manoeuvre from (s0, v0, a0) that stays under the caps?

        Returns (excess [m/s], v_c [m/s]): the smallest cap excess of two witnesses, braking to
        ``v_c`` (the lowest cap within the stopping distance) and cruising, or braking to a
        stop. Braking is the pointwise-slowest motion, so a positive excess of both means the
        state is unsafe (up to the jerk lag of a non-stop witness); <= 0 means it is safe.
        """
        p = self.p
        stop = p._calc_velocity(v0, a0, 0.0)
        d_stop = float(stop.at_time(stop.duration)[0][0])
        v_peak = self._v_peak(v0, a0)
        excess_stop = self._excess_along(stop, s0, v_peak)
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + d_stop, side="right"))
        v_c = float(np.min(self.cap[i0 : max(i1, i0 + 1)]))
        if excess_stop > 1e-6 or v_c <= 1e-9:
            return excess_stop, v_c
        to_cap = p._calc_velocity(v0, a0, min(v_c, v0))
        return min(excess_stop, max(self._excess_along(to_cap, s0, v_peak), -1.0)), v_c

    def _v_peak(self, v0: float, a0: float) -> float:
        """Highest speed [m/s] of a braking trajectory from (v0, a0): it still rises while
        the jerk takes a positive acceleration away."""
        return v0 + max(a0, 0.0) ** 2 / (2.0 * self.p.limits.max_jerk_mps3)

    def _binding_cap(self, s0: float, v0: float, a0: float) -> float:
        """The lowest cap [m/s] within the full-limit stopping distance from (s0, v0, a0)."""
        stop = self.p._calc_velocity(v0, a0, 0.0)
        d_stop = float(stop.at_time(stop.duration)[0][0])
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + d_stop, side="right"))
        return float(np.min(self.cap[i0 : max(i1, i0 + 1)]))

    def _safe(self, s0: float, v0: float, a0: float) -> bool:
        """The test used for accepting a step: the brake-to-cap witness alone.

        Accepting a step only when braking to the binding cap works (not merely braking to a
        stop) keeps the car from arriving at a curve still braking hard, which with a jerk
        limit would undershoot the cap."""
        v_c = self._binding_cap(s0, v0, a0)
        to_cap = self.p._calc_velocity(v0, a0, min(v_c, v0))
        return self._excess_along(to_cap, s0, self._v_peak(v0, a0)) <= 1e-6

    def _target(self, s0: float, v0: float) -> float:
        """Envelope speed over the jerk lag ahead: the speed to steer towards."""
        look = v0 * self.t_jerk + 1.0
        i0 = int(np.searchsorted(self.s, s0, side="left"))
        i1 = int(np.searchsorted(self.s, s0 + look, side="right"))
        i0 = min(i0, len(self.s) - 1)
        return float(np.min(self.env[i0 : max(i1, i0 + 1)]))

    def run(self, v0: float, a0: float) -> SpeedProfile:
        p = self.p
        s_end = float(self.s[-1])
        s, v, a, t = float(self.s[0]), v0, a0, 0.0
        phases: list[Phase] = []
        status = ProfileStatus.OK
        message = ""
        max_excess = max(0.0, self._witness(s, v, a)[0])
        if max_excess > 1e-6:
            status = ProfileStatus.CAP_EXCEEDED
            message = f"start state exceeds the curvature caps by {max_excess:.3f} m/s"
        v_goal = 0.0
        for _ in range(self.max_steps):
            if s >= s_end:
                break
            chosen = None
            v_tgt = self._target(s, v)
            v_c = self._binding_cap(s, v, a)
            # preference order: towards the envelope, hold, brake to the binding cap, stop
            for v_goal in (v_tgt, min(v, v_tgt), min(v_c, v_tgt), 0.0):
                traj = p._calc_velocity(v, a, max(v_goal, 0.0), p._traj)
                (s1,), (v1,), (a1,) = traj.at_time(self.dt)
                if v_goal == 0.0 or self._safe(s + s1, v1, a1):
                    chosen = traj
                    break
            assert chosen is not None
            new = _trajectory_phases(chosen, t, s, 1, until_s=self.dt)
            s1, v1, a1 = new[-1].state(new[-1].duration_s)
            if v1 <= 1e-9 and v_goal == 0.0 and s1 < s_end and v_tgt <= 1e-9:
                status = ProfileStatus.STEP_LIMIT
                message = "stopped before the path end"
                phases.extend(new)
                break
            phases.extend(new)
            excess = v1 - float(np.interp(s1, self.s, self.cap))
            max_excess = max(max_excess, excess)
            t = new[-1].t0_s + new[-1].duration_s
            s, v, a = s1, v1, a1
        else:
            status = ProfileStatus.STEP_LIMIT
            message = f"path end not reached after {self.max_steps} steps"
        if s > s_end and phases:
            # cut the last phase where it passes the path end
            last = phases[-1]
            tau = _solve_phase_time(last, s_end)
            phases[-1] = Phase(last.t0_s, tau, last.s0_m, last.v0_mps, last.a0_mps2, last.j_mps3)
        if not phases:
            phases.append(Phase(0.0, 0.0, s, v, a, 0.0))
        if status is ProfileStatus.OK and max_excess > 1e-3:
            status = ProfileStatus.CAP_EXCEEDED
            message = f"curvature caps exceeded by up to {max_excess:.3f} m/s"
        return SpeedProfile(
            ProfileKind.CURVE,
            status,
            tuple(phases),
            message,
            target_s_m=s_end,
            max_cap_excess_mps=max(max_excess, 0.0),
        )


def _check_finite(**values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value} must be finite")


def _hold_profile(kind: ProfileKind, v0: float, message: str, direction: int = 1) -> SpeedProfile:
    """A zero-length profile carrying a ruckig error."""
    return SpeedProfile(
        kind,
        ProfileStatus.RUCKIG_ERROR,
        (Phase(0.0, 0.0, 0.0, max(v0, 0.0), 0.0, 0.0, direction),),
        message,
    )
