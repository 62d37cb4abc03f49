"""Turn-path lengths against closed-form answers and bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ssti_plan.routing.turns import dubins_length, lane_change_geometry

R = 6.0


@pytest.mark.parametrize(
    ("pose", "expected"),
    [
        ((10.0, 0.0, 0.0), 10.0),  # straight ahead
        ((R, R, math.pi / 2), math.pi * R / 2),  # quarter circle left
        ((R, -R, -math.pi / 2), math.pi * R / 2),  # quarter circle right
        ((0.0, 2 * R, math.pi), math.pi * R),  # semicircle (U-turn at 2R)
        ((R + 5.0, R, math.pi / 2), 5.0 + math.pi * R / 2),  # straight then quarter
        ((0.0, 0.0, 0.0), 0.0),
    ],
)
def test_dubins_known_answers(pose: tuple[float, float, float], expected: float) -> None:
    assert dubins_length(0.0, 0.0, 0.0, *pose, R) == pytest.approx(expected, abs=1e-9)


def test_dubins_turn_in_place_needs_a_full_loop_or_more() -> None:
    # reversing the heading at the same point: at least the 2*pi*R circle minus nothing
    assert dubins_length(0, 0, 0, 0, 0, math.pi, R) >= math.pi * R


def test_dubins_rejects_bad_radius() -> None:
    with pytest.raises(ValueError, match="radius_m"):
        dubins_length(0, 0, 0, 1, 1, 0, 0.0)


angles = st.floats(-math.pi, math.pi)
coords = st.floats(-50.0, 50.0)


@settings(max_examples=300, deadline=None)
@given(coords, coords, angles, angles, angles)
@example(-1e-9, 1e-9, 0.0, 0.0, 0.0)  # hypothesis: a goal a nanometre away is the start (0 m)
def test_dubins_bounds_and_symmetry(x: float, y: float, h0: float, h1: float, rot: float) -> None:
    d = dubins_length(0.0, 0.0, h0, x, y, h1, R)
    assert d >= math.hypot(x, y) - 1e-6  # poses within a micrometre coincide
    # a CSC path with full circles is always available: at most 2 circles + chord + 2 circles
    assert d <= math.hypot(x, y) + 4.0 * math.pi * R + 1e-9
    # invariant under a rotation of the whole problem
    c, s = math.cos(rot), math.sin(rot)
    d2 = dubins_length(0.0, 0.0, h0 + rot, c * x - s * y, s * x + c * y, h1 + rot, R)
    assert d2 == pytest.approx(d, rel=1e-6, abs=1e-6)
    # mirror image (y -> -y, headings negated) has the same length
    assert dubins_length(0.0, 0.0, -h0, x, -y, -h1, R) == pytest.approx(d, rel=1e-6, abs=1e-6)


def test_lane_change_is_the_quintic_at_the_turn_radius() -> None:
    """The route's minimal lane change is the quintic whose peak curvature is 1 / R (the
    drive plan's and the NMPC's model): checked on a sampled polyline of the quintic, an
    independent numerical curvature, and against the two-arc bound it replaced."""
    w = 3.5
    g = lane_change_geometry(w, R)
    L = g.longitudinal_m
    assert L == pytest.approx(math.sqrt(10.0 / math.sqrt(3.0) * w * R))
    s = np.linspace(0.0, L, 20001)
    tau = s / L
    d = w * tau**3 * (10 - 15 * tau + 6 * tau**2)
    d1, d2 = np.gradient(d, s), np.gradient(np.gradient(d, s), s)
    kappa = np.abs(d2) / (1.0 + d1 * d1) ** 1.5
    assert float(np.abs(d2[50:-50]).max()) == pytest.approx(1.0 / R, rel=0.01)  # d'' peaks at 1/R
    assert 0.85 / R < float(kappa[50:-50].max()) <= 1.0 / R  # so the curvature stays within
    assert g.angle_rad == pytest.approx(math.atan(float(np.abs(d1).max())), rel=1e-3)
    assert g.arc_length_m == pytest.approx(float(np.sum(np.hypot(np.diff(s), np.diff(d)))),
                                           rel=1e-6)
    theta = math.acos(1 - w / (2 * R))  # two arcs at R: shorter, but not a drivable quintic
    assert L > 2 * R * math.sin(theta)
    # spread over 20 m of road: the blend is that quintic stretched, longer than the chord
    assert g.path_length_m(20.0) > math.hypot(20.0, w)
    assert g.path_length_m(5.0) == pytest.approx(g.arc_length_m)  # never shorter than L


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 30.0), st.floats(3.0, 20.0))
def test_lane_change_length_grows_with_offset(w: float, r: float) -> None:
    a, b = lane_change_geometry(w, r), lane_change_geometry(w * 1.1, r)
    assert b.longitudinal_m >= a.longitudinal_m - 1e-9
    assert a.arc_length_m >= math.hypot(a.longitudinal_m, w) - 1e-9  # no path beats the chord
