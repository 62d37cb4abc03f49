"""The lane graph on a map with known geometry: edge kinds, lengths, the cost model, caching."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from rndf import WaypointId as W
from ssti_plan.routing import EdgeKind, RoutingParams, build_lane_graph, lane_graph
from ssti_plan.routing.turns import lane_change_geometry


def _edge(g, a: str, b: str) -> int:
    return g.edge(W.parse(a), W.parse(b))


def test_nodes_are_waypoints_perimeter_and_spot_points(tiny_net) -> None:
    g = lane_graph(tiny_net)
    assert g.n_nodes == 47 + 4 + 2
    assert W.parse("4.0.3") in g.index and W.parse("4.1.2") in g.index


def test_along_edges_are_centreline_pieces(tiny_net) -> None:
    g = lane_graph(tiny_net)
    e = _edge(g, "1.2.1", "1.2.2")
    assert g.kind[e] == EdgeKind.ALONG and g.length_m[e] == pytest.approx(20.0)
    e = _edge(g, "3.1.1", "3.1.2")
    assert g.length_m[e] == pytest.approx(math.hypot(115.0, 30.0))
    with pytest.raises(KeyError, match="no edge"):
        _edge(g, "1.2.2", "1.2.1")  # lanes are one-way


def test_lane_change_edges_reach_the_first_point_beyond_the_minimal_distance(tiny_net) -> None:
    params = RoutingParams(min_turn_radius_m=6.0, lane_change_penalty_m=7.0)
    g = build_lane_graph(tiny_net, params)
    geo = lane_change_geometry(3.5, 6.0)
    assert 8.0 < geo.longitudinal_m < 20.0  # so the target is the next waypoint, 20 m on
    e = _edge(g, "1.2.3", "1.1.4")
    assert g.kind[e] == EdgeKind.LANE_CHANGE
    assert g.longitudinal_m[e] == pytest.approx(20.0)
    assert g.lateral_m[e] == pytest.approx(3.5)  # 1.1 lies to the left: positive
    assert g.length_m[e] == pytest.approx(geo.path_length_m(20.0))
    assert math.hypot(20.0, 3.5) < g.length_m[e] < 20.0 + 3.5
    assert g.cost[e] == pytest.approx(g.length_m[e] + 7.0)
    # a bigger radius makes the minimal distance longer than one waypoint spacing
    g2 = build_lane_graph(tiny_net, RoutingParams(min_turn_radius_m=30.0))
    assert lane_change_geometry(3.5, 30.0).longitudinal_m > 20.0
    e2 = _edge(g2, "1.2.3", "1.1.5")
    assert g2.longitudinal_m[e2] == pytest.approx(40.0)
    with pytest.raises(KeyError):
        _edge(g2, "1.2.3", "1.1.4")
    # no lane changes between the opposing lanes of segment 2
    assert not any(g.kind[k] == EdgeKind.LANE_CHANGE and g.ids[g.src[k]].a == 2
                   for k in range(g.n_edges))


def test_every_lane_change_respects_the_minimal_distance(ucfe_net) -> None:
    g = lane_graph(ucfe_net)
    lc = np.flatnonzero(g.kind == EdgeKind.LANE_CHANGE)
    assert len(lc) > 0
    for e in lc:
        need = lane_change_geometry(float(g.lateral_m[e]), g.params.min_turn_radius_m)
        assert g.longitudinal_m[e] >= need.longitudinal_m - 1e-9
        assert g.length_m[e] >= math.dist(g.xy[g.src[e]], g.xy[g.dst[e]]) - 1e-9
        a, b = g.ids[g.src[e]], g.ids[g.dst[e]]
        rel = g.lanes.relation(a.lane_id)
        assert b.lane_id in rel.same_direction and b.lane_id != a.lane_id


def test_exits_turns_and_u_turns(tiny_net) -> None:
    p = RoutingParams(turn_penalty_m=11.0, u_turn_penalty_m=40.0)
    g = build_lane_graph(tiny_net, p)
    straight = _edge(g, "1.2.11", "2.1.1")
    assert g.kind[straight] == EdgeKind.EXIT
    assert g.length_m[straight] == pytest.approx(30.0)  # Dubins of a straight line
    assert g.penalty_m[straight] == 0.0
    u = _edge(g, "2.1.11", "2.2.1")
    assert g.kind[u] == EdgeKind.U_TURN and g.penalty_m[u] == 40.0
    # a U-turn over 4 m at R = 6 m is longer than a semicircle of radius 2 m... and than pi*R
    assert g.length_m[u] > math.pi * 6.0
    gentle = _edge(g, "2.2.11", "3.1.1")  # 15 degrees: below the straight tolerance
    assert g.kind[gentle] == EdgeKind.EXIT and g.penalty_m[gentle] == 0.0
    turn = _edge(g, "3.1.3", "1.2.1")  # about 166 degrees
    assert g.kind[turn] == EdgeKind.EXIT and g.penalty_m[turn] == 11.0
    # only the RNDF's U-turn: none invented at the other dead end of lane 2.2
    assert int((g.kind == EdgeKind.U_TURN).sum()) == 1


def test_zone_edges(tiny_net) -> None:
    g = build_lane_graph(tiny_net, RoutingParams(zone_factor=1.5))
    e = _edge(g, "4.0.1", "4.0.3")
    assert g.kind[e] == EdgeKind.ZONE
    assert g.length_m[e] == pytest.approx(1.5 * math.hypot(40.0, 40.0))
    e = _edge(g, "4.0.2", "4.1.1")
    assert g.length_m[e] == pytest.approx(1.5 * math.hypot(20.0, 10.0))
    assert g.length_m[_edge(g, "4.1.1", "4.1.2")] == pytest.approx(6.0)
    assert g.length_m[_edge(g, "4.1.2", "4.1.1")] == pytest.approx(6.0)  # reverse out


def test_edges_are_unique_and_costs_dominate_straight_lines(ucfe_net) -> None:
    g = lane_graph(ucfe_net)
    keys = g.src * g.n_nodes + g.dst
    assert len(np.unique(keys)) == g.n_edges
    straight = np.hypot(*(g.xy[g.dst] - g.xy[g.src]).T)
    assert np.all(g.cost >= straight - 1e-9)  # what makes the A* heuristic admissible


def test_time_objective_divides_by_the_speed_limit(tiny_net) -> None:
    g = build_lane_graph(tiny_net, RoutingParams(objective="time"), {1: 10.0})
    e = _edge(g, "1.2.1", "1.2.2")
    assert g.cost[e] == pytest.approx(2.0)
    e = _edge(g, "2.1.1", "2.1.2")
    assert g.cost[e] == pytest.approx(20.0 / RoutingParams().default_speed_mps)


def test_graph_is_cached_per_map_and_params(tiny_net) -> None:
    a = lane_graph(tiny_net)
    assert lane_graph(tiny_net) is a
    assert lane_graph(tiny_net, RoutingParams(turn_penalty_m=0.0)) is not a
    from tinymap import tiny_text

    other = rndf.parse_rndf(tiny_text(), filename="t2.rndf")  # an equal but distinct map
    assert lane_graph(other) is not a


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"zone_factor": 0.9}, "zone_factor"), ({"turn_penalty_m": -1.0}, "turn_penalty_m"),
     ({"min_turn_radius_m": 0.0}, "min_turn_radius_m"), ({"objective": "fast"}, "objective")],
)
def test_params_are_validated(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        RoutingParams(**kwargs)


def test_exit_to_unknown_waypoint_is_skipped_with_a_warning(tiny_net) -> None:
    # the parser already drops such exits; a network built in code can still hold one
    from dataclasses import replace

    seg = tiny_net.segment(1)
    lane = seg.lane(1)
    bad = replace(lane, exits=(*lane.exits, rndf.Exit(W.parse("1.1.11"), W.parse("2.1.99"))))
    seg2 = replace(seg, lanes=(bad, seg.lane(2)))
    net = replace(tiny_net, segments=(seg2, *tiny_net.segments[1:]))
    g = build_lane_graph(net)
    assert any("2.1.99" in w for w in g.warnings)
    assert g.n_edges == lane_graph(tiny_net).n_edges
