"""Speed caps along a path without jerk limits: the curvature cap and the forward/backward-pass
envelope that the curve governor steers towards."""

from __future__ import annotations

import math

import numpy as np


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
