"""1. Curvature: the driven path's three-point (Menger) curvature against 1/R_min, and the
steering saturation."""

from __future__ import annotations

import numpy as np

from ssti_plan.sim.metrics.results import (
    _COL,
    CURVATURE_HALF_CHORD_M,
    CURVATURE_TOL,
    MIN_SPEED_MPS,
    STEER_SATURATION_FRAC,
    CurvatureMetrics,
    FloatArray,
    Limits,
)
from ssti_plan.sim.metrics.signal import _dt


def path_curvature(t: FloatArray, x: FloatArray, y: FloatArray, v: FloatArray,
                   half_chord_m: float = CURVATURE_HALF_CHORD_M) -> FloatArray:
    """Signed curvature [1/m] of the driven path at each sample: the circle through the trace
    points ``half_chord_m`` behind and ahead along the path (Menger curvature 4 area / (a b c)),
    NaN where the sample is slower than MIN_SPEED_MPS or the window crosses a stop or a cusp
    (the sign of v changes) or the trace's ends. Positive turns left in the direction of
    travel."""
    n = len(t)
    out = np.full(n, np.nan)
    if n < 3:
        return out
    step = np.hypot(np.diff(x), np.diff(y))
    s = np.concatenate(([0.0], np.cumsum(step)))
    sign = np.sign(v)
    # a run: consecutive samples of one direction of travel (a stop or a cusp starts a new one)
    run = np.cumsum(np.concatenate(([1], (sign[1:] != sign[:-1]) | (sign[1:] == 0))))
    a = np.searchsorted(s, s - half_chord_m, side="right") - 1
    b = np.searchsorted(s, s + half_chord_m, side="left")
    ok = (a >= 0) & (b < n) & (np.abs(v) >= MIN_SPEED_MPS)
    a, b = np.clip(a, 0, n - 1), np.clip(b, 0, n - 1)
    ok &= (run[a] == run) & (run[b] == run) & (sign != 0)
    ax, ay = x[a] - x, y[a] - y
    bx, by = x[b] - x, y[b] - y
    cross = ax * by - ay * bx  # twice the signed area of (a, i, b), negative for a left turn
    la, lb = np.hypot(ax, ay), np.hypot(bx, by)
    lab = np.hypot(bx - ax, by - ay)
    den = la * lb * lab
    ok &= den > 0
    k = np.where(ok, -2.0 * cross / np.where(den > 0, den, 1.0), np.nan)
    # in reverse the travel direction is backwards: the same geometric turn
    return k


def curvature_metrics(trace: FloatArray, lim: Limits, kappa: FloatArray | None = None
                      ) -> CurvatureMetrics:
    t, v, steer = trace[:, _COL["t"]], trace[:, _COL["v"]], trace[:, _COL["steer"]]
    if kappa is None:
        kappa = path_curvature(t, trace[:, _COL["x"]], trace[:, _COL["y"]], v)
    dt = _dt(t)
    ak = np.abs(kappa)
    valid = np.isfinite(ak)
    kmax = float(ak[valid].max()) if valid.any() else 0.0
    over = valid & (np.where(valid, ak, 0.0) * lim.min_turn_radius_m > 1.0 + CURVATURE_TOL)
    sat = np.abs(steer) >= (1.0 - STEER_SATURATION_FRAC) * lim.max_steer_rad
    return CurvatureMetrics(
        max_curvature_1pm=kmax, max_ratio=kmax * lim.min_turn_radius_m,
        time_over_s=float(dt[over].sum()), steer_saturated_s=float(dt[sat].sum()))
