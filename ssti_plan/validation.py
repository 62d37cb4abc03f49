"""Checks at the Python API boundary: one typed error naming the field, for every bad value.

The planner's inner code assumes finite SI numbers in physical ranges; a NaN pose, a speed of
1e308 or a bool where a number belongs would otherwise surface deep inside (a GEOS exception,
an OverflowError, a solver that never converges). :func:`number` and friends reject such values
where they enter, with the field's name and the accepted range, as a :class:`FieldError`, which
``ssti_plan.api.PlannerError`` derives from.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np

#: physical bounds of the values a caller hands the planner (SI units)
MAX_SPEED_MPS = 100.0
MAX_ACCEL_MPS2 = 100.0
MAX_DISTANCE_M = 1.0e6
MAX_COORD_M = 1.0e7
MAX_ANGLE_RAD = 1.0e6
MAX_SIZE_M = 200.0
MAX_DT_S = 10.0
MAX_TIME_S = 1.0e9


class FieldError(ValueError):
    """A bad value; ``field`` names the argument (dotted path for nested values)."""

    def __init__(self, message: str, field: str = "") -> None:
        super().__init__(message)
        self.field = field


def number(value: Any, field: str, *, lo: float = -math.inf, hi: float = math.inf,
           lo_open: bool = False, error: type[FieldError] = FieldError) -> float:
    """``value`` as a float when it is a real number (not a bool), finite and in
    ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); else ``error`` naming ``field``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise error(f"{field} must be a number, got {type(value).__name__} {value!r}", field)
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range
        raise error(f"{field} must be finite, got {value!r}", field) from None
    if not math.isfinite(v):
        raise error(f"{field} must be finite, got {v!r}", field)
    below = v <= lo if lo_open else v < lo
    if below or v > hi:
        left = "(" if lo_open else "["
        raise error(f"{field} must be in {left}{lo:g}, {hi:g}], got {v:g}", field)
    return v


def integer(value: Any, field: str, *, lo: int, hi: int,
            error: type[FieldError] = FieldError) -> int:
    """``value`` as an int (not a bool) in ``[lo, hi]``; else ``error`` naming ``field``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise error(f"{field} must be an integer, got {type(value).__name__} {value!r}", field)
    if not lo <= value <= hi:
        raise error(f"{field} must be in [{lo}, {hi}], got {value}", field)
    return int(value)


def optional(value: Any, field: str, **bounds: Any) -> float | None:
    """:func:`number`, with None passed through."""
    return None if value is None else number(value, field, **bounds)


def one_of(value: Any, field: str, allowed: Iterable[str],
           error: type[FieldError] = FieldError) -> str:
    choices = tuple(allowed)
    if not isinstance(value, str) or value not in choices:
        raise error(f"{field} must be one of {', '.join(choices)}, got {value!r}", field)
    return value


def instance(value: Any, field: str, cls: type, error: type[FieldError] = FieldError) -> Any:
    if not isinstance(value, cls):
        raise error(f"{field} must be {cls.__name__}, got {type(value).__name__}", field)
    return value


def sequence(value: Any, field: str, error: type[FieldError] = FieldError,
             max_len: int = 100_000) -> tuple[Any, ...]:
    """A list, tuple, range or 1-D array (not a string or mapping) of at most ``max_len``
    items, as a tuple."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if not isinstance(value, list | tuple | range):
        raise error(f"{field} must be a list, got {type(value).__name__}", field)
    if len(value) > max_len:
        raise error(f"{field} has {len(value)} items; at most {max_len} are accepted", field)
    return tuple(value)


def first_non_finite(obj: Any, prefix: str = "") -> str | None:
    """The dotted key of the first NaN or infinite float inside nested dicts, lists and
    tuples (``start.x_m``, ``traffic.0.speed.1.v_mps``), or None."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else prefix or "value"
    items: Any = obj.items() if isinstance(obj, dict) else (
        enumerate(obj) if isinstance(obj, list | tuple) else ())
    for key, value in items:
        bad = first_non_finite(value, f"{prefix}.{key}" if prefix else str(key))
        if bad is not None:
            return bad
    return None
