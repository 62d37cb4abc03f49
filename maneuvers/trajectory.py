"""The time-parametrised trajectory every planner in this package returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FORWARD = 1
"""Gear value of a forward-driving sample."""
REVERSE = -1
"""Gear value of a reverse-driving sample."""


@dataclass(frozen=True, eq=False)
class TrajectorySample:
    """One interpolated state at the rear axle (SI units, yaw in radians)."""

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float
    steer_rad: float
    accel_mps2: float
    gear: int


@dataclass(frozen=True, eq=False)
class Trajectory:
    """States of the rear-axle centre sampled at times ``t_s`` (all arrays of length n).

    t_s: sample times [s], strictly increasing.
    x_m, y_m: rear-axle position [m].
    yaw_rad: heading [rad] (continuous, not wrapped).
    v_mps: signed speed [m/s] (negative when reversing).
    steer_rad: front-wheel steering angle [rad].
    accel_mps2: signed longitudinal acceleration dv/dt [m/s^2].
    gear: +1 (forward, ``FORWARD``) or -1 (reverse, ``REVERSE``) per sample; the gear of a
        cusp sample (v = 0) is the gear of the move that ends there.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    v_mps: np.ndarray
    steer_rad: np.ndarray
    accel_mps2: np.ndarray
    gear: np.ndarray

    def __post_init__(self) -> None:
        names = ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "steer_rad", "accel_mps2")
        n = None
        for name in names:
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"Trajectory.{name} must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"Trajectory.{name} has {arr.size} samples, t_s has {n}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        gear = np.asarray(self.gear, dtype=int)
        if gear.shape != (n,):
            raise ValueError(f"Trajectory.gear must have shape ({n},), got {gear.shape}")
        if not np.all((gear == FORWARD) | (gear == REVERSE)):
            raise ValueError("Trajectory.gear values must be +1 (forward) or -1 (reverse)")
        gear.setflags(write=False)
        object.__setattr__(self, "gear", gear)
        if n == 0:
            raise ValueError("Trajectory needs at least one sample")
        if n > 1 and not np.all(np.diff(self.t_s) > 0.0):
            raise ValueError("Trajectory.t_s must be strictly increasing")

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def length_m(self) -> float:
        """Travelled distance of the rear axle [m] (sum of |ds|, reverse moves count)."""
        return float(np.sum(np.hypot(np.diff(self.x_m), np.diff(self.y_m))))

    @property
    def cusps(self) -> np.ndarray:
        """Indices of the cusp samples: the stop (v = 0) that ends a move, after which the
        gear changes."""
        return np.flatnonzero(np.diff(self.gear) != 0)

    @property
    def n_cusps(self) -> int:
        """Number of direction changes."""
        return int(self.cusps.size)

    def lateral_accel_mps2(self, wheelbase_m: float) -> np.ndarray:
        """Lateral acceleration v^2 tan(steer) / wheelbase per sample [m/s^2]."""
        return self.v_mps**2 * np.tan(self.steer_rad) / wheelbase_m

    def sample(self, t_s: float) -> TrajectorySample:
        """Linearly interpolated state at time ``t_s`` (clamped to the time span)."""
        t = float(np.clip(t_s, self.t_s[0], self.t_s[-1]))
        i = int(np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, self.n - 1))

        def f(a: np.ndarray) -> float:
            return float(np.interp(t, self.t_s, a))

        return TrajectorySample(
            t_s=t,
            x_m=f(self.x_m),
            y_m=f(self.y_m),
            yaw_rad=f(self.yaw_rad),
            v_mps=f(self.v_mps),
            steer_rad=f(self.steer_rad),
            accel_mps2=f(self.accel_mps2),
            gear=int(self.gear[i]),
        )

    def to_list(self) -> list[list[float]]:
        """Rows ``[t, x, y, yaw, v, steer]`` (the CLI's trajectory JSON)."""
        cols = (self.t_s, self.x_m, self.y_m, self.yaw_rad, self.v_mps, self.steer_rad)
        return np.column_stack(cols).tolist()

    def shifted(self, dt_s: float) -> Trajectory:
        """The same trajectory with every time shifted by ``dt_s`` [s]."""
        return Trajectory(
            self.t_s + dt_s, self.x_m, self.y_m, self.yaw_rad, self.v_mps,
            self.steer_rad, self.accel_mps2, self.gear,
        )

    @staticmethod
    def concatenate(parts: list[Trajectory]) -> Trajectory:
        """Join trajectories end to start, dropping each duplicated junction sample."""
        if not parts:
            raise ValueError("Trajectory.concatenate needs at least one part")
        keep = [parts[0]]
        for p in parts[1:]:
            prev = keep[-1]
            if abs(p.t_s[0] - prev.t_s[-1]) > 1e-9:
                raise ValueError("Trajectory.concatenate: parts do not join in time")
            keep.append(p)
        cols = {}
        for name in ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "steer_rad", "accel_mps2", "gear"):
            arrs = [getattr(keep[0], name)] + [getattr(p, name)[1:] for p in keep[1:]]
            cols[name] = np.concatenate(arrs)
        return Trajectory(**cols)
