"""Small helpers on sampled signals: the time each sample stands for, runs of a flag, RMS and
max-abs, a value held from sparse times onto the trace's."""

from __future__ import annotations

import numpy as np

from ssti_plan.sim.metrics.results import FloatArray


def _dt(t: FloatArray) -> FloatArray:
    """Time each sample stands for [s] (the interval ending at it)."""
    return np.diff(t, prepend=0.0) if len(t) else t


def _episodes(flag: FloatArray) -> tuple[IntPairs, int]:
    """Start and end (exclusive) indices of the runs of True in ``flag``, and their count."""
    f = np.concatenate(([False], np.asarray(flag, bool), [False]))
    d = np.diff(f.astype(np.int8))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return (starts, ends), len(starts)


IntPairs = tuple[np.ndarray, np.ndarray]


def _rms(a: FloatArray) -> float:
    return float(np.sqrt(np.mean(a * a))) if len(a) else 0.0


def _maxabs(a: FloatArray) -> float:
    return float(np.max(np.abs(a))) if len(a) else 0.0

def hold(t: FloatArray, times: FloatArray, values: FloatArray) -> FloatArray:
    """``values`` at ``times`` (sorted) held at each of ``t`` from the latest time at or
    before it, for at most 1.5 of the times' median interval (NaN before the first and past
    that, e.g. when the obstacle log stops)."""
    out = np.full(len(t), np.nan)
    if not len(times):
        return out
    k = np.searchsorted(times, t + 1e-9, side="right") - 1
    step = float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    ok = (k >= 0) & (t - times[np.maximum(k, 0)] <= 1.5 * step + 1e-9)
    out[ok] = values[k[ok]]
    return out
