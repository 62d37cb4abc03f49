"""Lane-change length from speed and comfort limits (the CIM's "is there room?" question).

The lateral motion is modelled as a quintic (minimum-jerk) profile of the lateral offset
h over a duration T at constant speed v: d(t) = h (10 tau^3 - 15 tau^4 + 6 tau^5),
tau = t / T. Its peak lateral acceleration is (10 / sqrt(3)) h / T^2 and its peak lateral
jerk 60 h / T^3, so the shortest duration meeting limits (a, j) is
``T = max(sqrt(5.774 h / a), cbrt(60 h / j))`` and the length is ``v T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from maneuvers.vehicle import VehicleParams

QUINTIC_PEAK_ACCEL = 10.0 / math.sqrt(3.0)
"""Peak |d''| of the unit quintic over unit time."""
QUINTIC_PEAK_JERK = 60.0
"""Peak |d'''| of the unit quintic over unit time (at the start and the end)."""


@dataclass(frozen=True)
class LaneChangeComfort:
    """Comfort limits of a lane change.

    lat_accel_mps2: peak lateral acceleration [m/s^2].
    lat_jerk_mps3: peak lateral jerk [m/s^3].
    min_duration_s: never plan a lane change shorter than this [s].
    """

    lat_accel_mps2: float = 1.0
    lat_jerk_mps3: float = 1.0
    min_duration_s: float = 3.0

    def __post_init__(self) -> None:
        for name in ("lat_accel_mps2", "lat_jerk_mps3", "min_duration_s"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"LaneChangeComfort.{name} must be finite and > 0, got {v!r}")


@dataclass(frozen=True)
class LaneChangeLength:
    """Lane-change lengths along the lane [m] and durations [s] at one speed."""

    comfortable_m: float
    minimal_m: float
    comfortable_duration_s: float
    minimal_duration_s: float


def _duration(h: float, a: float, j: float) -> float:
    return max(math.sqrt(QUINTIC_PEAK_ACCEL * h / a), (QUINTIC_PEAK_JERK * h / j) ** (1.0 / 3.0))


def shortest_lane_change_m(lateral_offset_m: float, min_turn_radius_m: float) -> float:
    """The shortest lane change at any speed [m]: the quintic over ``|lateral_offset_m|``
    whose peak path curvature is 1 / R_min, ``sqrt(5.774 h R_min)`` (what a car that slows
    down can still drive; route management's minimal lane-change distance)."""
    return math.sqrt(QUINTIC_PEAK_ACCEL * abs(float(lateral_offset_m)) * min_turn_radius_m)


def minimal_lane_change_m(speed_mps: float, lateral_offset_m: float, min_turn_radius_m: float,
                          max_lat_accel_mps2: float, max_steer_rate_radps: float,
                          wheelbase_m: float) -> float:
    """The shortest lane change the vehicle can drive at ``speed_mps`` [m] (see
    :func:`lane_change_length`, ``minimal_m``), from the vehicle's numbers alone."""
    h = abs(float(lateral_offset_m))
    v = max(float(speed_mps), 1e-6)
    a_m = min(max_lat_accel_mps2, v * v / min_turn_radius_m)
    j_m = v * v * max_steer_rate_radps / wheelbase_m
    return max(v * _duration(h, a_m, j_m), shortest_lane_change_m(h, min_turn_radius_m))


_UNIT_TABLE_MAX = 4.0
_UNIT_TABLE: tuple[object, object] | None = None


def _unit_length(ratio: float, samples: int = 64) -> float:
    """``int_0^1 sqrt(1 + (30 r tau^2 (1 - tau)^2)^2) dtau`` (Gauss-Legendre)."""
    import numpy as np

    x, w = np.polynomial.legendre.leggauss(samples)
    tau = 0.5 * (x + 1.0)
    slope = ratio * 30.0 * tau**2 * (1.0 - tau) ** 2
    return float(0.5 * np.sum(w * np.sqrt(1.0 + slope * slope)))


def quintic_path_length_m(lateral_offset_m: float, along_m: float) -> float:
    """Arc length [m] of the quintic lane change over ``|lateral_offset_m|`` spread over
    ``along_m`` of road: ``along * F(h / along)`` with F the unit quintic's length factor,
    tabulated once (2001 Gauss-Legendre integrals up to h / along = 4, then interpolated:
    route management calls this for every lane-change edge)."""
    global _UNIT_TABLE
    import numpy as np

    h, L = abs(float(lateral_offset_m)), float(along_m)
    if L <= 0.0:
        return h
    r = h / L
    if r > _UNIT_TABLE_MAX:
        return L * _unit_length(r)
    if _UNIT_TABLE is None:
        grid = np.linspace(0.0, _UNIT_TABLE_MAX, 2001)
        x, w = np.polynomial.legendre.leggauss(64)
        tau = 0.5 * (x + 1.0)
        slope = grid[:, None] * (30.0 * tau**2 * (1.0 - tau) ** 2)[None, :]
        _UNIT_TABLE = (grid, 0.5 * (np.sqrt(1.0 + slope * slope) @ w))
    grid, vals = _UNIT_TABLE
    return L * float(np.interp(r, grid, vals))  # type: ignore[arg-type]


def lane_change_length(
    speed_mps: float,
    lateral_offset_m: float,
    vehicle: VehicleParams,
    comfort: LaneChangeComfort | None = None,
) -> LaneChangeLength:
    """Comfortable and minimal feasible lane-change lengths at ``speed_mps``.

    Comfortable: the quintic meeting ``comfort`` (longer at speed, at least
    ``comfort.min_duration_s``). Minimal: the quintic meeting the vehicle's limits, i.e. the
    lateral-acceleration limit and the turn-radius limit v^2 / R_min, and the lateral jerk the
    steer-rate limit allows, v^2 * max_steer_rate / wheelbase. At very low speed the minimal
    length tends to the geometric bound sqrt(5.774 h R_min) (peak path curvature of the
    quintic = 1 / R_min). Neither is ever below that geometric bound.
    """
    comfort = comfort or LaneChangeComfort()
    if not math.isfinite(speed_mps) or speed_mps < 0:
        raise ValueError(f"speed_mps must be finite and >= 0, got {speed_mps!r}")
    h = abs(float(lateral_offset_m))
    if not math.isfinite(h) or h == 0.0:
        raise ValueError(f"lateral_offset_m must be finite and non-zero, got {lateral_offset_m!r}")
    v = max(speed_mps, 1e-6)
    t_c = max(_duration(h, comfort.lat_accel_mps2, comfort.lat_jerk_mps3), comfort.min_duration_s)
    minimal = minimal_lane_change_m(v, h, vehicle.min_turn_radius_m, vehicle.max_lat_accel_mps2,
                                    vehicle.max_steer_rate_radps, vehicle.wheelbase_m)
    comfortable = max(v * t_c, minimal)
    return LaneChangeLength(
        comfortable_m=comfortable,
        minimal_m=minimal,
        comfortable_duration_s=comfortable / v,
        minimal_duration_s=minimal / v,
    )


def quintic_offset(s_m, s_start_m: float, length_m: float, d_start_m: float, d_end_m: float):
    """Lateral offset of the quintic lane change at arc length(s) ``s_m`` (numpy broadcast)."""
    import numpy as np

    tau = np.clip((np.asarray(s_m, dtype=float) - s_start_m) / max(length_m, 1e-9), 0.0, 1.0)
    return d_start_m + (d_end_m - d_start_m) * tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
