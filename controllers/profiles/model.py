"""A speed profile and its vocabulary: limits, status, and the constant-jerk phases ruckig
plans, evaluated at any time, at any distance along the path, or sampled on a grid.

``s`` is the arc length along the path [m] (it grows in reverse gear too), ``v`` the speed
along it [m/s] (never negative), ``direction`` +1 forward, -1 reverse.
"""

from __future__ import annotations

import bisect
import enum
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import numpy as np
from ruckig import Trajectory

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

def _hold_profile(kind: ProfileKind, v0: float, message: str, direction: int = 1) -> SpeedProfile:
    """A zero-length profile carrying a ruckig error."""
    return SpeedProfile(
        kind,
        ProfileStatus.RUCKIG_ERROR,
        (Phase(0.0, 0.0, 0.0, max(v0, 0.0), 0.0, 0.0, direction),),
        message,
    )
