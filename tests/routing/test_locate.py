"""Locating a pose on the lanes (STRtree, between waypoints, heading filter)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rndf import LaneId
from ssti_plan.routing import LocateError, LocateParams, Locator, lane_graph


def test_between_waypoints_and_heading(tiny_net) -> None:
    loc = Locator(lane_graph(tiny_net).lanes)
    a = loc.locate(47.0, 3.0, 0.0)  # between 1.1.3 (x=40) and 1.1.4 (x=60), 0.5 m right of 1.1
    assert a.lane == LaneId(1, 1) and a.piece == 2
    assert a.s_m == pytest.approx(47.0) and a.lateral_m == pytest.approx(-0.5)
    assert str(a.prev_id) == "1.1.3" and str(a.next_id) == "1.1.4"
    assert a.to_next_m == pytest.approx(13.0)
    # the same point facing west: no westbound lane on segment 1 nearby; 2.2 ends at x = 230
    with pytest.raises(LocateError, match="heading"):
        Locator(lane_graph(tiny_net).lanes, LocateParams(max_radius_m=30.0)).locate(47.0, 3.0,
                                                                                  math.pi)
    # without a yaw the nearest lane wins
    assert loc.locate(47.0, 2.0).lane == LaneId(1, 1)
    assert loc.locate(47.0, 1.0).lane == LaneId(1, 2)


def test_opposing_lanes_are_told_apart_by_heading(tiny_net) -> None:
    loc = Locator(lane_graph(tiny_net).lanes)
    assert loc.locate(300.0, 2.1, 0.0).lane == LaneId(2, 1)  # nearer to 2.2, but eastbound
    assert loc.locate(300.0, 1.9, math.pi).lane == LaneId(2, 2)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_random_poses_near_lanes(ucfe_net, data) -> None:
    g = lane_graph(ucfe_net)
    loc = Locator(g.lanes)
    lanes = [p for p in g.lanes.polylines.values() if len(p) >= 2 and p.length_m > 1.0]
    poly = data.draw(st.sampled_from(lanes))
    s = data.draw(st.floats(0.0, poly.length_m))
    lat = data.draw(st.floats(-0.8, 0.8))
    dyaw = data.draw(st.floats(-0.3, 0.3))
    x, y = poly.point_at(s)
    h = poly.heading_at(s)
    px, py = x - lat * math.sin(h), y + lat * math.cos(h)
    got = loc.locate(px, py, h + dyaw)
    # never further than the lane we started from, and its heading agrees
    assert got.distance_m <= abs(lat) + 1e-6
    assert got.heading_error_rad <= loc.params.heading_tolerance_rad + 1e-9
    if got.lane == poly.lane_id:
        ref = poly.project(px, py)
        assert got.s_m == pytest.approx(ref.s_m, abs=1e-6)
    assert np.isfinite(got.s_m) and got.to_next_m >= 0.0
