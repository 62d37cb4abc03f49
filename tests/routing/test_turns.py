"""Turn-path lengths against closed-form answers and bounds."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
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
def test_dubins_bounds_and_symmetry(x: float, y: float, h0: float, h1: float, rot: float) -> None:
    d = dubins_length(0.0, 0.0, h0, x, y, h1, R)
    assert d >= math.hypot(x, y) - 1e-9
    # a CSC path with full circles is always available: at most 2 circles + chord + 2 circles
    assert d <= math.hypot(x, y) + 4.0 * math.pi * R + 1e-9
    # invariant under a rotation of the whole problem
    c, s = math.cos(rot), math.sin(rot)
    d2 = dubins_length(0.0, 0.0, h0 + rot, c * x - s * y, s * x + c * y, h1 + rot, R)
    assert d2 == pytest.approx(d, rel=1e-6, abs=1e-6)
    # mirror image (y -> -y, headings negated) has the same length
    assert dubins_length(0.0, 0.0, -h0, x, -y, -h1, R) == pytest.approx(d, rel=1e-6, abs=1e-6)


def test_lane_change_two_arcs_closed_form() -> None:
    w = 3.5
    g = lane_change_geometry(w, R)
    theta = math.acos(1 - w / (2 * R))
    assert g.angle_rad == pytest.approx(theta)
    assert g.longitudinal_m == pytest.approx(2 * R * math.sin(theta))
    assert g.arc_length_m == pytest.approx(2 * R * theta)
    # the two arcs really cover the lateral offset: 2 R (1 - cos theta)
    assert 2 * R * (1 - math.cos(g.angle_rad)) == pytest.approx(w)
    assert g.path_length_m(20.0) == pytest.approx(20.0 - g.longitudinal_m + g.arc_length_m)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.1, 30.0), st.floats(3.0, 20.0))
def test_lane_change_length_grows_with_offset(w: float, r: float) -> None:
    a, b = lane_change_geometry(w, r), lane_change_geometry(w * 1.1, r)
    assert b.longitudinal_m >= a.longitudinal_m - 1e-9
    assert a.arc_length_m >= math.hypot(a.longitudinal_m, w) - 1e-9  # arcs beat no chord
