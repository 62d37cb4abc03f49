"""Reference paths against closed-form geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import wrap_angle_rad
from ssti_plan.path import PathError, ReferencePath, hermite_turn, smoothstep5


def circle_points(r: float, n: int, arc: float = math.pi) -> np.ndarray:
    a = np.linspace(0.0, arc, n)
    return np.column_stack([r * np.sin(a), r - r * np.cos(a)])  # starts at origin heading +x


def test_straight_line_length_heading_curvature() -> None:
    p = ReferencePath.from_points(np.array([[0.0, 0.0], [10.0, 0.0], [30.0, 0.0]]), ds_m=0.5)
    assert p.length_m == pytest.approx(30.0, rel=1e-9)
    assert np.allclose(p.yaw_rad, 0.0, atol=1e-12)
    assert np.allclose(p.kappa_1pm, 0.0, atol=1e-9)
    assert np.allclose(np.diff(p.s_m), 0.5, atol=1e-9)


def test_circle_arc_length_and_curvature_from_sparse_points() -> None:
    r = 20.0
    p = ReferencePath.from_points(circle_points(r, 13), ds_m=0.25)
    assert p.length_m == pytest.approx(math.pi * r, rel=2e-3)
    mid = slice(len(p.s_m) // 10, 9 * len(p.s_m) // 10)
    assert np.allclose(p.kappa_1pm[mid], 1.0 / r, rtol=0.03)
    assert p.yaw_rad[-1] == pytest.approx(math.pi, abs=0.02)


def test_project_sign_and_station() -> None:
    p = ReferencePath.from_points(np.array([[0.0, 0.0], [100.0, 0.0]]))
    pr = p.project(40.0, 1.5)
    assert pr.s_m == pytest.approx(40.0)
    assert pr.lateral_m == pytest.approx(1.5)
    assert p.project(40.0, -2.0, hint_s_m=38.0).lateral_m == pytest.approx(-2.0)
    # clamped before the start
    assert p.project(-5.0, 0.0).s_m == pytest.approx(0.0)


def test_sample_interpolates_and_clamps() -> None:
    p = ReferencePath.from_points(np.array([[0.0, 0.0], [10.0, 10.0]]), ds_m=1.0)
    x, y, yaw, k = p.sample(math.sqrt(2) * 5)
    assert (x, y) == pytest.approx((5.0, 5.0))
    assert yaw == pytest.approx(math.pi / 4)
    assert p.sample(1e9)[:2] == pytest.approx((10.0, 10.0))


def test_concat_is_continuous() -> None:
    a = ReferencePath.from_points(np.array([[0.0, 0.0], [10.0, 0.0]]))
    b = ReferencePath.from_points(np.array([[10.0, 0.0], [10.0, 10.0]]))
    c = a.concat(b)
    assert c.length_m == pytest.approx(20.0)
    assert np.all(np.diff(c.s_m) > 0)


def test_hermite_turn_endpoints_and_headings() -> None:
    pts = hermite_turn((0.0, 0.0), 0.0, (10.0, 10.0), math.pi / 2, n=50)
    assert pts[0] == pytest.approx([0.0, 0.0])
    assert pts[-1] == pytest.approx([10.0, 10.0])
    d0, d1 = pts[1] - pts[0], pts[-1] - pts[-2]
    assert math.atan2(d0[1], d0[0]) == pytest.approx(0.0, abs=0.05)
    assert math.atan2(d1[1], d1[0]) == pytest.approx(math.pi / 2, abs=0.05)


def test_smoothstep_and_wrap() -> None:
    u = np.linspace(0, 1, 101)
    w = smoothstep5(u)
    assert w[0] == 0.0 and w[-1] == 1.0 and np.all(np.diff(w) >= 0)
    assert wrap_angle_rad(3 * math.pi) == pytest.approx(-math.pi)


def test_bad_points_are_path_errors() -> None:
    with pytest.raises(PathError, match="two distinct"):
        ReferencePath.from_points(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(PathError, match="NaN"):
        ReferencePath.from_points(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    with pytest.raises(PathError, match="N x 2"):
        ReferencePath.from_points(np.zeros((3, 3)))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-500, 500), st.floats(-500, 500)), min_size=2, max_size=12))
def test_projection_of_path_samples_is_on_path(raw: list[tuple[float, float]]) -> None:
    pts = np.array(raw)
    try:
        p = ReferencePath.from_points(pts, ds_m=1.0)
    except PathError:
        return
    assert np.all(np.isfinite(p.kappa_1pm)) and np.all(np.diff(p.s_m) > 0)
    for i in range(0, len(p.s_m), max(len(p.s_m) // 7, 1)):
        pr = p.project(float(p.x_m[i]), float(p.y_m[i]), hint_s_m=float(p.s_m[i]))
        assert abs(pr.lateral_m) < 1e-6


def test_knot_stations_and_slice() -> None:
    r = 20.0
    pts = circle_points(r, 9, arc=math.pi / 2)
    p, knots = ReferencePath.through(np.vstack([pts[:3], pts[2:]]), ds_m=0.25)  # one repeat
    assert len(knots) == 10
    assert knots[2] == knots[3]
    assert knots[-1] == pytest.approx(p.length_m)
    # knot k of a circle at angle k * (pi/2)/8 lies at arc length r * angle
    assert knots[5] == pytest.approx(r * 4 * (math.pi / 2) / 8, rel=2e-3)
    part = p.slice(knots[3], knots[6])
    assert part.s_m[0] == 0.0
    assert part.length_m == pytest.approx(knots[6] - knots[3])
    assert (part.x_m[0], part.y_m[0]) == pytest.approx(tuple(pts[2]), abs=1e-3)
    with pytest.raises(PathError, match="empty slice"):
        p.slice(3.0, 3.0)


def test_filleted_corner_has_no_overshoot_and_bounded_curvature() -> None:
    # a long straight, a sharp corner, a short leg, another corner (like UCFE lane 1.1)
    pts = np.array([[0.0, 41.0], [0.0, 0.0], [8.0, -5.7], [15.7, -5.7], [60.0, -5.5]])
    p, knots = ReferencePath.filleted(pts, max_radius_m=60.0, ds_m=0.25)
    assert np.all(np.diff(knots) > 0) and knots[-1] == pytest.approx(p.length_m)
    # never leaves the polyline's bounding box (a spline through these points bulges out)
    assert p.x_m.min() >= -0.05 and p.y_m.min() >= -5.7 - 0.05
    # corner radii limited by half the short leg: curvature stays below 1 / (a few metres)
    assert np.abs(p.kappa_1pm).max() < 1.0 / 3.0
    # straight along the first leg, heading south
    assert p.sample(10.0)[2] == pytest.approx(-math.pi / 2, abs=1e-6)
    arc = ReferencePath.filleted(circle_points(20.0, 40), max_radius_m=60.0, ds_m=0.25)[0]
    assert arc.length_m == pytest.approx(math.pi * 20.0, rel=3e-3)
