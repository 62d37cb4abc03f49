"""LanePolyline.project_many: the k-d tree search for long lanes (no (K, M) arrays) gives
exactly the dense all-pairs answer, ties and empty pieces included."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import ssti_plan.routing.lanes as lanes_mod
from rndf import LaneId, WaypointId
from ssti_plan.routing.lanes import LanePolyline


def _poly(xy: np.ndarray) -> LanePolyline:
    ids = tuple(WaypointId(1, 1, i + 1) for i in range(len(xy)))
    return LanePolyline(LaneId(1, 1), ids, xy, 3.6)


def _both(poly: LanePolyline, pts: np.ndarray) -> tuple[tuple, tuple]:
    saved = lanes_mod._DENSE_PAIRS
    try:
        lanes_mod._DENSE_PAIRS = 10**12
        dense = poly.project_many(pts)
        lanes_mod._DENSE_PAIRS = 0
        tree = poly.project_many(pts)
    finally:
        lanes_mod._DENSE_PAIRS = saved
    return dense, tree


@settings(max_examples=120, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(2, 300),
       scale=st.sampled_from([0.01, 1.0, 30.0, 500.0]), empty=st.booleans(),
       grid=st.booleans())
def test_tree_search_equals_dense(seed, m, scale, empty, grid) -> None:
    rng = np.random.default_rng(seed)
    steps = rng.normal(size=(m - 1, 2)) * rng.choice([0.1, 1.0, 10.0, 100.0], size=(m - 1, 1))
    if grid:  # integer coordinates: many exact ties between pieces
        steps = np.round(steps)
    if empty:
        steps[rng.integers(0, m - 1)] = 0.0
    xy = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    pts = xy[rng.integers(0, m, size=200)] + rng.normal(size=(200, 2)) * scale
    if grid:
        pts = np.round(pts)
    dense, tree = _both(_poly(xy), pts)
    for a, b in zip(dense, tree, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_long_lane_projects_without_quadratic_memory() -> None:
    """3,000 waypoints, 3,000 points: the dense form would hold 9e6-element arrays."""
    xy = np.column_stack([np.arange(3000) * 2.0, np.sin(np.arange(3000) / 50.0) * 20.0])
    poly = _poly(xy)
    pts = xy + np.array([0.3, -0.7])
    s, lat, k, dist, clamped = poly.project_many(pts)
    assert len(s) == 3000 and np.all(dist < 1.0) and not clamped[1:-1].any()
    dense, tree = _both(poly, pts[::10])
    for a, b in zip(dense, tree, strict=True):
        np.testing.assert_array_equal(a, b)
