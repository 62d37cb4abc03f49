"""4.-5. Tracking, comfort (longitudinal and lateral acceleration and jerk) and plant physics
(gear changes while moving, accelerations and speeds beyond the limits)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssti_plan.sim.metrics.results import (
    _COL,
    LIMIT_TOL,
    MOVING_MPS,
    ComfortMetrics,
    FloatArray,
    Limits,
    PhysicsMetrics,
    TrackingMetrics,
)
from ssti_plan.sim.metrics.signal import _maxabs, _rms


def tracking_metrics(trace: FloatArray) -> TrackingMetrics:
    e = trace[:, _COL["lat_err"]] if trace.shape[1] > _COL["lat_err"] else np.zeros(len(trace))
    return TrackingMetrics(_maxabs(e), _rms(e))


@dataclass(frozen=True)
class _ComfortTerms:
    a: FloatArray  # dv/dt on the intervals (n - 1)
    j: FloatArray  # its jerk between consecutive intervals (n - 2), centred on samples 1..n-2
    alat: FloatArray  # v^2 kappa per sample (NaN where kappa is)
    jl: FloatArray  # d alat / dt on the intervals (n - 1)
    mov_a: np.ndarray
    mov_j: np.ndarray
    ok: np.ndarray
    okj: np.ndarray


def _comfort_terms(trace: FloatArray, kappa: FloatArray) -> _ComfortTerms:
    t, v = trace[:, _COL["t"]], trace[:, _COL["v"]]
    dt = np.diff(t)
    a = np.diff(v) / dt  # on intervals
    tm = 0.5 * (t[1:] + t[:-1])
    j = np.diff(a) / np.diff(tm)
    mov_a = (np.abs(v[1:]) > MOVING_MPS) | (np.abs(v[:-1]) > MOVING_MPS)
    mov_j = mov_a[1:] | mov_a[:-1]
    alat = v * v * kappa
    ok = np.isfinite(alat)
    jl = np.diff(alat) / dt
    okj = ok[1:] & ok[:-1]
    return _ComfortTerms(a, j, alat, jl, mov_a, mov_j, ok, okj)


def comfort_samples(trace: FloatArray, kappa: FloatArray) -> dict[str, FloatArray]:
    """The comfort terms per sample (NaN where undefined): long_accel (the interval ending at
    the sample), long_jerk (centred on it), lat_accel, lat_jerk (the interval ending at it)."""
    n = len(trace)
    out = {k: np.full(n, np.nan) for k in ("long_accel", "long_jerk", "lat_accel", "lat_jerk")}
    if n < 3:
        return out
    c = _comfort_terms(trace, kappa)
    out["long_accel"][1:] = c.a
    out["long_jerk"][1:-1] = c.j
    out["lat_accel"][:] = c.alat
    out["lat_jerk"][1:] = np.where(c.okj, c.jl, np.nan)
    return out


def comfort_metrics(trace: FloatArray, kappa: FloatArray) -> ComfortMetrics:
    """a_long = dv/dt and its jerk by finite differences over the samples; a_lat = v^2 kappa
    (driven-path curvature) and its jerk where kappa is defined at both samples."""
    if len(trace) < 3:
        return ComfortMetrics(*([0.0] * 8))
    c = _comfort_terms(trace, kappa)
    return ComfortMetrics(
        max_long_accel_mps2=_maxabs(c.a), rms_long_accel_mps2=_rms(c.a[c.mov_a]),
        max_long_jerk_mps3=_maxabs(c.j), rms_long_jerk_mps3=_rms(c.j[c.mov_j]),
        max_lat_accel_mps2=_maxabs(c.alat[c.ok]), rms_lat_accel_mps2=_rms(c.alat[c.ok]),
        max_lat_jerk_mps3=_maxabs(c.jl[c.okj]), rms_lat_jerk_mps3=_rms(c.jl[c.okj]))


# -- 5. plant physics ------------------------------------------------------------------------


def physics_metrics(trace: FloatArray, lim: Limits) -> PhysicsMetrics:
    t, v, acc, gear = (trace[:, _COL[k]] for k in ("t", "v", "accel", "gear"))
    moving = np.abs(v) > MOVING_MPS
    shift = gear[1:] != gear[:-1]
    shifts = int(np.count_nonzero(shift & (moving[1:] | moving[:-1])))
    lo, hi = -lim.max_brake_mps2 - LIMIT_TOL, lim.max_accel_mps2 + LIMIT_TOL
    acc_bad = int(np.count_nonzero((acc < lo) | (acc > hi)))
    dsp = np.diff(np.abs(v)) / np.diff(t) if len(t) > 1 else np.zeros(0)
    dsp_bad = int(np.count_nonzero((dsp < lo) | (dsp > hi)))
    vf = float(max(v.max(initial=0.0), 0.0))
    vr = float(max(-v.min(initial=0.0), 0.0)) + 0.0  # no -0.0
    over = int(np.count_nonzero((v > lim.max_speed_mps + LIMIT_TOL)
                                | (-v > lim.max_reverse_speed_mps + LIMIT_TOL)))
    return PhysicsMetrics(shifts, acc_bad, dsp_bad, vf, vr, over)
