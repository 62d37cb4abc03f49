"""Dubins paths against closed forms and the routing package's independent length."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.dubins import dubins_path


def test_straight_ahead_is_the_chord() -> None:
    p = dubins_path(0, 0, 0, 10, 0, 0, 5.0)
    assert p.length_m == pytest.approx(10.0)
    assert p.word in ("LSL", "RSR")


def test_u_turn_at_2r_is_half_circle() -> None:
    r = 6.0
    p = dubins_path(0, 0, 0, 0, 2 * r, math.pi, r)
    assert p.length_m == pytest.approx(math.pi * r, rel=1e-9)
    end = p.sample(0.1)[-1]
    assert end[:2] == pytest.approx([0.0, 2 * r], abs=1e-9)


@settings(max_examples=80, deadline=None)
@given(
    x=st.floats(-40, 40), y=st.floats(-40, 40),
    h0=st.floats(-math.pi, math.pi), h1=st.floats(-math.pi, math.pi),
    r=st.floats(2.0, 12.0),
)
def test_sampled_path_ends_at_goal_and_respects_radius(x, y, h0, h1, r) -> None:
    p = dubins_path(0.0, 0.0, h0, x, y, h1, r)
    pts = p.sample(0.05)
    assert pts[-1, 0] == pytest.approx(x, abs=1e-6)
    assert pts[-1, 1] == pytest.approx(y, abs=1e-6)
    assert math.cos(pts[-1, 2] - h1) == pytest.approx(1.0, abs=1e-9)
    # discrete curvature: heading change per arc length never above 1/r
    dh = np.abs(np.diff(pts[:, 2]))
    step = p.length_m / (len(pts) - 1)
    if step > 0:
        assert np.all(dh / step <= 1.0 / r + 1e-6)
    # never shorter than the chord; the arc length of the samples is the path's length
    assert p.length_m >= math.hypot(x, y) - 1e-9
    assert float(np.sum(np.hypot(*np.diff(pts[:, :2], axis=0).T))) == pytest.approx(
        p.length_m, rel=1e-3, abs=1e-3)


def test_bad_radius() -> None:
    with pytest.raises(ValueError, match="radius_m"):
        dubins_path(0, 0, 0, 1, 1, 0, 0.0)


def test_turning_counts_every_arc_and_flags_a_loop() -> None:
    """``turning_rad`` is the sum of the arc angles: a quarter-circle left turn turns pi/2;
    reaching a point just behind-left of the start takes a loop turning far more than the
    heading change of the ends (what the drive plan refuses for an exit)."""
    import math

    from ssti_plan.dubins import dubins_path

    r = 6.0
    quarter = dubins_path(0.0, 0.0, 0.0, r, r, math.pi / 2, r)
    assert quarter.turning_rad == pytest.approx(math.pi / 2, abs=1e-6)
    assert quarter.length_m == pytest.approx(math.pi / 2 * r, abs=1e-6)
    straight = dubins_path(0.0, 0.0, 0.0, 20.0, 0.0, 0.0, r)
    assert straight.turning_rad == pytest.approx(0.0, abs=1e-9)
    loop = dubins_path(0.0, 0.0, 0.0, -2.0, 3.0, math.pi / 2, r)
    assert loop.turning_rad > math.pi / 2 + math.pi / 3
