"""The Multi-Lane Route: queries with known answers on the tiny map, pointer invariants on every
real map over random routes (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shared_maps import shared_map

import rndf
from rndf import LaneId
from ssti_plan.mlr import MultiLaneRoute, heading_gap_rad
from ssti_plan.routing import (
    NO_EXCLUSION,
    EdgeKind,
    Exclusion,
    NoRoute,
    RndfSegments,
    RoutePlanner,
)


def _mlr(planner: RoutePlanner, a: str, b: str, exclude: Exclusion = NO_EXCLUSION):
    route = planner.route(a, b, exclude)
    return route, MultiLaneRoute.build(planner.graph, route)


def test_rndf_segments_lists_route_passing_and_opposing_lanes(tiny_planner) -> None:
    route = tiny_planner.route("1.1.1", "2.2.3")
    segs = RndfSegments.from_route(tiny_planner.graph, route)
    assert segs.route_lanes == (LaneId(1, 1), LaneId(2, 1), LaneId(2, 2))
    assert segs.passing_lanes == (LaneId(1, 2),)
    assert segs.opposing_lanes == ()  # 2.2 is driven on (after the U-turn), so it is a route lane
    assert [v.area for v in segs.visits] == [1, 2, 2]  # the U-turn starts a new visit
    assert segs.visits[1].opposing == (LaneId(2, 2),)
    assert segs.to_json() == ["1.1", "2.1", "2.2", "1.2"]


def test_same_direction_lanes_and_remaining_distance(tiny_planner) -> None:
    _, m = _mlr(tiny_planner, "1.1.1", "2.1.3")
    first = m.route_order[0]
    assert m[first].lane == LaneId(1, 1)
    lr = m.same_direction(first)
    assert [m[i].lane for i in lr] == [LaneId(1, 1), LaneId(1, 2)]  # 1.1 is the left lane
    assert m[lr[1]].role == "passing" and m[first].right == lr[1] and m[lr[1]].left == first
    assert m.lane_changes_to_exit(first).count == 0
    assert m.remaining_distance_m(first, 0.0) == pytest.approx(200.0)
    assert m.remaining_distance_m(first, 150.0) == pytest.approx(50.0)
    assert m.remaining_distance_m(first, 250.0) == 0.0
    # the neighbour's distance to abreast the exit point
    assert m.remaining_distance_m(lr[1], 30.0) == pytest.approx(170.0)
    assert m.opposing_lanes(first).lanes == () and m.opposing_lanes(first).lateral_m is None


def test_lane_changes_needed_to_reach_the_exit_lane(tiny_planner) -> None:
    _, m = _mlr(tiny_planner, "1.1.1", "1.2.11")
    first = m.route_order[0]
    need = m.lane_changes_to_exit(first)
    assert (need.count, need.side) == (1, "right")
    assert m[need.exit_lane].lane == LaneId(1, 2)
    assert m.lane_changes_to_exit(need.exit_lane).count == 0
    second = m[first].next
    assert second is not None and m[second].lane == LaneId(1, 2) and m[second].prev == first


def test_opposing_lanes_and_the_furthest_lateral_distance(tiny_planner) -> None:
    _, m = _mlr(tiny_planner, "2.1.1", "2.1.8")
    r = m.route_order[0]
    opp = m.opposing_lanes(r, s_m=50.0)
    assert [m[i].lane for i in opp.lanes] == [LaneId(2, 2)]
    assert opp.furthest == opp.lanes[-1] and opp.lateral_m == pytest.approx(4.0)
    o = opp.lanes[0]
    assert m[o].role == "opposing" and m[o].opposing == (r,)
    assert heading_gap_rad(m[r], m[o], 50.0) == pytest.approx(math.pi)
    # the opposing stretch runs the other way: stations along 2.2 from 430 m westwards
    assert m[o].s_start_m == pytest.approx(200.0) and m[o].s_end_m == pytest.approx(60.0)
    with pytest.raises(ValueError, match="opposing"):
        m.lane_changes_to_exit(o)


def test_locate_a_point(tiny_planner) -> None:
    _, m = _mlr(tiny_planner, "1.1.1", "2.1.8")
    loc = m.locate(100.0, 3.3)
    assert loc.lane == LaneId(1, 1) and loc.inside
    assert loc.s_m == pytest.approx(100.0) and loc.lateral_m == pytest.approx(-0.2)
    loc = m.locate(100.0, 0.5)
    assert loc.lane == LaneId(1, 2) and loc.lateral_m == pytest.approx(0.5)
    loc = m.locate(300.0, 4.5)  # on the westbound opposing lane, north of its centre = right
    assert loc.lane == LaneId(2, 2) and m[loc.index].role == "opposing"
    assert loc.s_m == pytest.approx(130.0) and loc.lateral_m == pytest.approx(-0.5)
    far = m.locate(100.0, 40.0)
    assert not far.inside


def test_zone_crossing_is_a_route_lane_segment(tiny_planner) -> None:
    _, m = _mlr(tiny_planner, "3.1.1", "4.1.2")
    last = m[m.route_order[-1]]
    assert last.lane is None and last.zone == 4 and last.role == "route"
    assert m.remaining_distance_m(last.index, 0.0) == pytest.approx(last.polyline.length_m)


# ---- invariants on every real map ---------------------------------------------------------
def _real_maps() -> list:
    return [
        pytest.param(lambda: rndf.load_builtin("darpa_sample"), id="darpa_sample"),
        pytest.param(lambda: rndf.load_builtin("ucfe"), id="ucfe"),
        pytest.param(lambda: shared_map("darpa_nqe_rndf.rndf"), id="nqe"),
        pytest.param(lambda: shared_map("cornell_victorville_1.2.rndf"), id="victorville"),
    ]


_PLANNERS: dict[str, RoutePlanner] = {}


def _laterals_beside(a, b) -> np.ndarray:
    """Signed offsets [m] of ``a``'s waypoints (in its stretch) in ``b``'s frame, where ``b``
    runs beside them."""
    lo, hi = sorted((a.s_start_m, a.s_end_m))
    st_ = a.polyline.stations
    ss = np.concatenate(([lo, hi], st_[(st_ >= lo) & (st_ <= hi)]))
    out = []
    for s in ss:
        x, y = a.polyline.point_at(float(s))
        pr = b.polyline.project(x, y)
        if not pr.clamped and 0.3 < abs(pr.lateral_m) <= 30.0:
            out.append(pr.lateral_m)
    return np.asarray(out)


def _gaps_beside(a, b) -> np.ndarray:
    """Heading gaps [rad] between lane segment ``a`` (at its stations within its stretch) and
    lane ``b`` where ``b`` runs beside it (projection inside ``b``, within 30 m); also
    between the waypoints, where an opposing lane round a bend is seen."""
    lo, hi = sorted((a.s_start_m, a.s_end_m))
    st_ = a.polyline.stations
    ss = np.concatenate(([lo, hi], st_[(st_ >= lo) & (st_ <= hi)], np.arange(lo, hi, 2.0)))
    out = []
    for s in ss:
        x, y = a.polyline.point_at(float(s))
        pr = b.polyline.project(x, y)
        if not pr.clamped and abs(pr.lateral_m) <= 30.0:
            out.append(heading_gap_rad(a, b, float(s)))
    return np.asarray(out)


def check_invariants(m: MultiLaneRoute, route, graph) -> None:
    lanes = m.lanes
    for ml in lanes:
        assert ml.index == lanes.index(ml)
        if ml.left is not None:
            assert lanes[ml.left].right == ml.index and lanes[ml.left].group == ml.group
            lat = _laterals_beside(ml, lanes[ml.left])
            # I am to the right of my left neighbour, in its own direction of travel
            assert lat.size == 0 or np.median(lat) < 0.0, (ml.lane, lanes[ml.left].lane)
        if ml.right is not None:
            assert lanes[ml.right].left == ml.index and lanes[ml.right].group == ml.group
        if ml.next is not None:
            assert lanes[ml.next].prev == ml.index
        if ml.prev is not None:
            assert lanes[ml.prev].next == ml.index
        for o in ml.opposing:
            other = lanes[o]
            assert ml.index in other.opposing and other.group == ml.group
            assert (other.role == "opposing") != (ml.role == "opposing")
            if ml.role == "route":
                # where the route's stretch runs beside the opposing lane, it heads the other way
                gaps = _gaps_beside(ml, other)
                assert gaps.size and np.median(gaps) > math.radians(120.0), (ml.lane, other.lane)
        if ml.role != "opposing" and ml.lane is not None:
            order = m.same_direction(ml.index)
            assert ml.index in order
            assert all(lanes[j].role != "opposing" for j in order)
    # the route entries chain in route order and cover the route's lanes
    order = m.route_order
    assert lanes[order[0]].prev is None and lanes[order[-1]].next is None
    for a, b in zip(order, order[1:], strict=False):
        assert lanes[a].next == b
    segs = m.segments
    # lane changes still needed from each route lane segment: at most the route's remaining
    # lane changes in that road segment, with the same parity (each change is one lane over)
    for k, i in enumerate(order):
        if lanes[i].lane is None:
            continue
        need = m.lane_changes_to_exit(i)
        used = 0
        for a, b in zip(order[k:], order[k + 1:], strict=False):
            if lanes[b].visit != lanes[i].visit:
                break
            if lanes[a].lane != lanes[b].lane and lanes[b].lane in {
                    lanes[j].lane for j in m.same_direction(a)}:
                used += 1
        assert need.count <= used and (used - need.count) % 2 == 0
        assert lanes[need.exit_lane].visit == lanes[i].visit
        nxt = lanes[need.exit_lane].next
        assert nxt is None or lanes[nxt].visit != lanes[i].visit
        assert m.remaining_distance_m(i, lanes[i].s_start_m) >= 0.0
    assert {lanes[i].lane for i in order if lanes[i].lane} == set(segs.route_lanes)
    del route, graph


@pytest.mark.parametrize("load", _real_maps())
def test_mlr_pointer_invariants_over_random_routes(load, request) -> None:
    key = request.node.callspec.id
    if key not in _PLANNERS:
        _PLANNERS[key] = RoutePlanner(load())
    planner = _PLANNERS[key]
    g = planner.graph

    @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.integers(0, g.n_nodes - 1), st.integers(0, g.n_nodes - 1))
    def run(s: int, t: int) -> None:
        try:
            route = planner.route(g.ids[s], g.ids[t])
        except NoRoute:
            return
        m = MultiLaneRoute.build(g, route)
        check_invariants(m, route, g)
        # the lane changes of the route are exactly the group changes within a visit
        lc = route.kinds.count(EdgeKind.LANE_CHANGE)
        assert lc == sum(
            1 for a, b in zip(m.route_order, m.route_order[1:], strict=False)
            if m[a].visit == m[b].visit and m[a].lane != m[b].lane
            and m[b].lane in {m[j].lane for j in m.same_direction(a)}
        )

    run()


def test_a_route_lane_change_span_lies_in_the_mlr(sample_planner) -> None:
    """DARPA sample 6.2.5 -> 6.1.6: the route's lane change spans 60 m of road (6.1's
    waypoints are far apart). Both lanes' stretches of the group before the change go on to
    where the next group's begin, so a point on 6.1 in that span is inside the MLR (it lay in
    no group: debris there was invisible to the CIM)."""
    route = sample_planner.route("6.2.1", "5.1.1")
    assert (rndf.WaypointId.parse("6.2.5"), rndf.WaypointId.parse("6.1.6")) in \
        set(zip(route.nodes, route.nodes[1:], strict=False))
    mlr = MultiLaneRoute.build(sample_planner.graph, route)
    before = {str(m.lane): m for m in mlr.lanes if m.group == 0}
    after = {str(m.lane): m for m in mlr.lanes if m.group == 1}
    for lane in ("6.1", "6.2"):
        assert before[lane].s_end_m == pytest.approx(after[lane].s_start_m)
    # on 6.1 halfway through the change's span, 26 m past where 6.1's stretch used to end
    # (abreast 6.2.5)
    s_mid = 0.5 * (before["6.1"].s_start_m + after["6.1"].s_start_m) + 70.0
    s_mid = min(s_mid, after["6.1"].s_start_m - 5.0)
    x, y = before["6.1"].polyline.point_at(s_mid)
    loc = mlr.locate(float(x), float(y), group=0)
    assert loc.inside and str(mlr[loc.index].lane) == "6.1"


@pytest.mark.parametrize("behind_m", [20.0, 60.0, 95.0])
def test_a_route_from_a_pose_reaches_back_to_the_car(sample_planner, behind_m) -> None:
    """A route from a pose starts at the lane point ahead of the car; on the DARPA sample's
    1.1, 1.1.3 and 1.1.4 lie 100 m apart. Built with ``start_xy``, the first group's
    stretches reach back to abreast the car, so the CIM finds it there (without, a car
    between them was in no group and the CIM saw nothing until it got to 1.1.4)."""
    from ssti_plan.routing import Pose

    poly = sample_planner.graph.lanes.polyline(LaneId(1, 1))
    s4 = float(poly.stations[poly.index_of(rndf.WaypointId.parse("1.1.4"))])
    x, y = (float(c) for c in poly.point_at(s4 - behind_m))
    yaw = poly.heading_at(s4 - behind_m)
    route = sample_planner.mission([1], start=Pose(x, y, yaw))
    assert route.nodes[0] == rndf.WaypointId.parse("1.1.4")
    first = MultiLaneRoute.build(sample_planner.graph, route).locate(x, y, group=0)
    assert not first.inside  # before the route's first lane point
    mlr = MultiLaneRoute.build(sample_planner.graph, route, start_xy=(x, y))
    loc = mlr.locate(x, y, group=0)
    assert loc.inside and str(mlr[loc.index].lane) == "1.1"
    assert loc.s_m == pytest.approx(s4 - behind_m, abs=0.5)
    # the lane beside reaches back as far, in its own stations
    beside = next(m for m in mlr.lanes if m.group == 0 and str(m.lane) == "1.2")
    bx, by = (float(c) for c in beside.polyline.point_at(beside.s_start_m))
    assert math.hypot(bx - x, by - y) < 1.5 * beside.width_m


def test_an_opposing_lane_round_a_bend_between_sparse_waypoints() -> None:
    """NQE segment 1 bends 90 degrees at 1.2.2 / 1.1.4. Between 1.2.1 and 1.2.2 lane 1.1
    (1.1.4-1.1.6) runs beside 1.2 the other way, but at both waypoints it projects outside
    itself or across the corner: the MLR's first stretch of 1.2 had no opposing lane, and a
    closure at the corner ended "no opposing lane to turn into" (campaign seed 3146)."""
    net = shared_map("darpa_nqe_rndf.rndf")
    planner = RoutePlanner(net)
    _, m = _mlr(planner, "41.2.5", "1.1.5")
    first_12 = next(ml for ml in m.lanes if ml.lane == LaneId(1, 2) and ml.role == "route")
    opp = m.opposing_lanes(first_12.index, first_12.s_start_m + 20.0)
    assert [m[j].lane for j in opp.lanes] == [LaneId(1, 1)]
    assert opp.lateral_m == pytest.approx(4.4, abs=0.5)
    o = m[opp.furthest]
    # the opposing stretch covers the piece beside 1.2.1-1.2.2 (1.1 from 1.1.6 back to 1.1.4)
    assert o.s_start_m - o.s_end_m > 30.0
    x, y = first_12.polyline.point_at(first_12.s_start_m + 20.0)
    s_o = o.polyline.project(x, y).s_m
    assert o.s_end_m <= s_o <= o.s_start_m
