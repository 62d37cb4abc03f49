"""Vehicle parameters and the rectangular footprint about the rear axle."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

#: physical upper bounds of the parameters (a 1e308 m turn radius overflowed the solvers)
_UPPER = {"length_m": 30.0, "width_m": 5.0, "wheelbase_m": 25.0, "rear_overhang_m": 10.0,
          "min_turn_radius_m": 100.0, "max_steer_rate_radps": 10.0, "max_accel_mps2": 20.0,
          "max_decel_mps2": 20.0, "max_jerk_mps3": 100.0, "max_lat_accel_mps2": 20.0,
          "max_speed_mps": 100.0, "max_reverse_speed_mps": 30.0}


@dataclass(frozen=True)
class VehicleParams:
    """Geometry and dynamic limits of the ego vehicle (SI units).

    The state reference point is the centre of the REAR AXLE; the footprint extends
    ``rear_overhang_m`` behind it and ``length_m - rear_overhang_m`` ahead of it.

    length_m: overall length [m].
    width_m: overall width [m].
    wheelbase_m: rear axle to front axle [m].
    rear_overhang_m: rear axle to the rear bumper [m].
    min_turn_radius_m: minimum turning radius of the rear-axle centre [m].
    max_steer_rate_radps: steering-angle rate limit [rad/s].
    max_accel_mps2: longitudinal acceleration limit [m/s^2].
    max_decel_mps2: comfortable braking limit (positive number) [m/s^2].
    max_jerk_mps3: longitudinal jerk limit [m/s^3].
    max_lat_accel_mps2: lateral-acceleration comfort limit [m/s^2].
    max_speed_mps: forward speed limit [m/s].
    max_reverse_speed_mps: reverse speed limit (positive number) [m/s].
    """

    length_m: float = 4.8
    width_m: float = 1.9
    wheelbase_m: float = 2.8
    rear_overhang_m: float = 1.0
    min_turn_radius_m: float = 6.0
    max_steer_rate_radps: float = 0.7
    max_accel_mps2: float = 2.0
    max_decel_mps2: float = 3.5
    max_jerk_mps3: float = 3.0
    max_lat_accel_mps2: float = 2.5
    max_speed_mps: float = 20.0
    max_reverse_speed_mps: float = 2.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise TypeError(f"VehicleParams.{f.name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"VehicleParams.{f.name} must be finite and > 0, got {value!r}")
            hi = _UPPER.get(f.name)
            if hi is not None and value > hi:
                raise ValueError(f"VehicleParams.{f.name} must be at most {hi:g}, got {value!r} "
                                 "(no road vehicle is that big or that fast)")
        if self.wheelbase_m + self.rear_overhang_m > self.length_m:
            raise ValueError(
                "VehicleParams: wheelbase_m + rear_overhang_m "
                f"({self.wheelbase_m} + {self.rear_overhang_m}) exceeds length_m ({self.length_m})"
            )
        if self.min_turn_radius_m < 0.5 * self.width_m:
            raise ValueError(
                f"VehicleParams.min_turn_radius_m ({self.min_turn_radius_m}) is smaller than half "
                f"the width ({0.5 * self.width_m}): the inner wheel would turn backwards"
            )

    @property
    def max_steer_rad(self) -> float:
        """Steering-angle limit [rad] that realises ``min_turn_radius_m``: atan(L / R_min)."""
        return math.atan(self.wheelbase_m / self.min_turn_radius_m)

    @property
    def max_curvature_1pm(self) -> float:
        """Curvature limit of the rear-axle path [1/m] = 1 / R_min."""
        return 1.0 / self.min_turn_radius_m

    @property
    def front_overhang_m(self) -> float:
        """Front axle to the front bumper [m]."""
        return self.length_m - self.wheelbase_m - self.rear_overhang_m

    @property
    def front_length_m(self) -> float:
        """Rear axle to the front bumper [m]."""
        return self.length_m - self.rear_overhang_m

    def corner_offsets(self, margin_m: float = 0.0) -> np.ndarray:
        """Footprint corners in the body frame about the rear axle, shape (4, 2) [m].

        Order: front-left, front-right, rear-right, rear-left (counter-clockwise from the
        front-left when seen from above with +x forward, +y left). ``margin_m`` inflates
        the rectangle on every side.
        """
        xf = self.front_length_m + margin_m
        xr = -self.rear_overhang_m - margin_m
        hw = 0.5 * self.width_m + margin_m
        return np.array([[xf, hw], [xf, -hw], [xr, -hw], [xr, hw]], dtype=float)

    def disc_cover(self, n_discs: int = 3) -> tuple[np.ndarray, float]:
        """Equal discs covering the footprint: (centre offsets along +x [m], radius [m])."""
        if n_discs < 1:
            raise ValueError(f"n_discs must be >= 1, got {n_discs}")
        half_seg = 0.5 * self.length_m / n_discs
        centres = -self.rear_overhang_m + half_seg * (2.0 * np.arange(n_discs) + 1.0)
        radius = math.hypot(half_seg, 0.5 * self.width_m)
        return centres, radius

    def summary(self) -> dict[str, float]:
        """The geometric fields (the CLI's ``vehicle`` JSON object)."""
        return {
            "length_m": self.length_m,
            "width_m": self.width_m,
            "wheelbase_m": self.wheelbase_m,
            "rear_overhang_m": self.rear_overhang_m,
            "min_turn_radius_m": self.min_turn_radius_m,
        }


def footprint_corners(
    x_m: np.ndarray, y_m: np.ndarray, yaw_rad: np.ndarray, vehicle: VehicleParams,
    margin_m: float = 0.0,
) -> np.ndarray:
    """World coordinates of the footprint corners for poses at the rear axle.

    Returns an array of shape (n, 4, 2) [m] for n poses.
    """
    x = np.atleast_1d(np.asarray(x_m, dtype=float))
    y = np.atleast_1d(np.asarray(y_m, dtype=float))
    yaw = np.atleast_1d(np.asarray(yaw_rad, dtype=float))
    off = vehicle.corner_offsets(margin_m)
    c = np.cos(yaw)[:, None]
    s = np.sin(yaw)[:, None]
    wx = x[:, None] + c * off[None, :, 0] - s * off[None, :, 1]
    wy = y[:, None] + s * off[None, :, 0] + c * off[None, :, 1]
    return np.stack([wx, wy], axis=-1)
