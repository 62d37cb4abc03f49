"""Dubins paths: the shortest forward paths between two poses with curvature <= 1/R.

Used where the map leaves the geometry free (inside zones: perimeter to spot, spot back out to
the perimeter exit), so that every planned path respects the minimum turn radius by
construction. The six words (LSL, RSR, LSR, RSL, RLR, LRL) in the normalised formulation of
Shkel & Lumelsky (2001): with ``d = D / R`` and the start/end headings measured from the chord.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TWO_PI = 2.0 * math.pi
_EPS = 1e-9


def _mod2pi(a: float) -> float:
    r = a - TWO_PI * math.floor(a / TWO_PI)
    return 0.0 if r > TWO_PI - _EPS else r


@dataclass(frozen=True)
class DubinsPath:
    """A Dubins path: word (e.g. ``"LSR"``), the three normalised segment lengths, the radius
    and the start pose."""

    word: str
    t: float
    p: float
    q: float
    radius_m: float
    x0_m: float
    y0_m: float
    h0_rad: float

    @property
    def length_m(self) -> float:
        return (self.t + self.p + self.q) * self.radius_m

    @property
    def turning_rad(self) -> float:
        """Total heading change along the arcs, both directions counted [rad] (a path that
        loops around turns by much more than the heading difference of its ends)."""
        return sum(a for kind, a in zip(self.word, (self.t, self.p, self.q), strict=True)
                   if kind != "S")

    def sample(self, ds_m: float = 0.5) -> NDArray[np.float64]:
        """Points (N x 3: x, y, heading) every ``ds_m`` along the path, both ends included."""
        n = max(int(math.ceil(self.length_m / ds_m)), 1)
        out = np.empty((n + 1, 3))
        segs = list(zip(self.word, (self.t, self.p, self.q), strict=True))
        for k, s in enumerate(np.linspace(0.0, self.length_m, n + 1)):
            out[k] = self._at(s / self.radius_m, segs)
        return out

    def _at(self, u: float, segs: list[tuple[str, float]]) -> tuple[float, float, float]:
        x, y, h = 0.0, 0.0, self.h0_rad
        for kind, length in segs:
            step = min(u, length)
            if kind == "S":
                x += step * math.cos(h)
                y += step * math.sin(h)
            elif kind == "L":
                x += math.sin(h + step) - math.sin(h)
                y += -math.cos(h + step) + math.cos(h)
                h += step
            else:
                x += -math.sin(h - step) + math.sin(h)
                y += math.cos(h - step) - math.cos(h)
                h -= step
            u -= step
            if u <= 0.0:
                break
        r = self.radius_m
        return self.x0_m + r * x, self.y0_m + r * y, h


def _words(d: float, a: float, b: float) -> list[tuple[str, float, float, float]]:
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    cab = math.cos(a - b)
    out = []
    # LSL and RSR always exist; p^2 = 2 + d^2 - 2 cos(a-b) +- 2 d (sin a - sin b) is the
    # squared norm below, computed as a norm so that tiny hops do not cancel to zero
    tmp = math.atan2(cb - ca, d + sa - sb)
    out.append(("LSL", _mod2pi(tmp - a), math.hypot(d + sa - sb, cb - ca), _mod2pi(b - tmp)))
    tmp = math.atan2(ca - cb, d - sa + sb)
    out.append(("RSR", _mod2pi(a - tmp), math.hypot(d - sa + sb, ca - cb), _mod2pi(tmp - b)))
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod2pi(tmp - a), p, _mod2pi(tmp - b)))
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)
    if p2 >= -_EPS:
        p = math.sqrt(max(p2, 0.0))
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod2pi(a - tmp), p, _mod2pi(b - tmp)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = TWO_PI - math.acos(max(-1.0, min(1.0, c)))  # the middle arc: [pi, 2 pi]
        t = _mod2pi(a - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out.append(("RLR", t, p, _mod2pi(a - b - t + p)))
    c = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(c) <= 1.0 + _EPS:
        p = TWO_PI - math.acos(max(-1.0, min(1.0, c)))  # the middle arc: [pi, 2 pi]
        t = _mod2pi(-a - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out.append(("LRL", t, p, _mod2pi(b - a - t + p)))
    return out


def dubins_path(x0_m: float, y0_m: float, h0_rad: float, x1_m: float, y1_m: float,
                h1_rad: float, radius_m: float) -> DubinsPath:
    """The shortest Dubins path from pose 0 to pose 1 at turn radius ``radius_m``."""
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    dx, dy = x1_m - x0_m, y1_m - y0_m
    d = math.hypot(dx, dy) / radius_m
    th = math.atan2(dy, dx) if d > 0.0 else 0.0
    a, b = _mod2pi(h0_rad - th), _mod2pi(h1_rad - th)
    word, t, p, q = min(_words(d, a, b), key=lambda w: w[1] + w[2] + w[3])
    return DubinsPath(word, t, p, q, radius_m, x0_m, y0_m, h0_rad)


def dubins_paths(x0_m: float, y0_m: float, h0_rad: float, x1_m: float, y1_m: float,
                 h1_rad: float, radius_m: float) -> list[DubinsPath]:
    """Every feasible Dubins word from pose 0 to pose 1, shortest first (for choosing the
    shortest that also stays inside a region)."""
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be positive, got {radius_m}")
    dx, dy = x1_m - x0_m, y1_m - y0_m
    d = math.hypot(dx, dy) / radius_m
    th = math.atan2(dy, dx) if d > 0.0 else 0.0
    a, b = _mod2pi(h0_rad - th), _mod2pi(h1_rad - th)
    words = sorted(_words(d, a, b), key=lambda w: w[1] + w[2] + w[3])
    return [DubinsPath(w, t, p, q, radius_m, x0_m, y0_m, h0_rad) for w, t, p, q in words]


def dubins_length(x0_m: float, y0_m: float, h0_rad: float, x1_m: float, y1_m: float,
                  h1_rad: float, radius_m: float) -> float:
    """Length [m] of the shortest Dubins path."""
    return dubins_path(x0_m, y0_m, h0_rad, x1_m, y1_m, h1_rad, radius_m).length_m
