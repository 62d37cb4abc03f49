"""Lanelet2 import: the model against Lanelet2's own map, traffic rules and routing graph."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

from tests.interop.data import requires_lanelet2

pytestmark = requires_lanelet2

#: the lane-change cost both routers use [m]: Lanelet2's RoutingCostDistance and our penalty
LANE_CHANGE_COST_M = 5.0
#: Lanelet2's minLaneChangeDistance in the reference: our lane change needs the one
#: lane-change model's shortest, sqrt(5.774 w R_min) (about 10-11 m of the target lane ahead
#: at the 6 m turn radius), which Lanelet2 cannot express per lanelet pair
MIN_LANE_CHANGE_M = 12.0
PAIRS = 100


@pytest.fixture(scope="module")
def imported(mapping_example: Path):
    from ssti_plan.interop.lanelet2_map import load_lanelet2

    return load_lanelet2(mapping_example)


@pytest.fixture(scope="module")
def reference(mapping_example: Path):
    """Lanelet2's own map, rules and routing graphs (default costs, and the comparison's)."""
    import lanelet2
    from lanelet2.routing import RoutingCostDistance, RoutingGraph

    from ssti_plan.interop.lanelet2_map import default_origin

    lat, lon = default_origin(mapping_example)
    proj = lanelet2.projection.UtmProjector(lanelet2.io.Origin(lat, lon))
    lmap = lanelet2.io.load(str(mapping_example), proj)
    rules = lanelet2.traffic_rules.create("de", "vehicle")
    default = RoutingGraph(lmap, rules)
    costed = RoutingGraph(lmap, rules,
                          [RoutingCostDistance(LANE_CHANGE_COST_M, MIN_LANE_CHANGE_M)])
    nodes = {}
    for ll in lmap.laneletLayer:
        if rules.canPass(ll):
            nodes[str(ll.id)] = ll
        if not rules.isOneWay(ll) and rules.canPass(ll.invert()):
            nodes[f"{ll.id}~"] = ll.invert()
    return lanelet2, lmap, rules, default, costed, nodes


def test_origin_is_the_bounding_box_midpoint(mapping_example: Path) -> None:
    import xml.etree.ElementTree as ET

    from ssti_plan.interop.lanelet2_map import default_origin

    lat = [float(n.get("lat")) for n in ET.parse(mapping_example).getroot().iter("node")]
    lon = [float(n.get("lon")) for n in ET.parse(mapping_example).getroot().iter("node")]
    assert default_origin(mapping_example) == pytest.approx(
        ((min(lat) + max(lat)) / 2, (min(lon) + max(lon)) / 2), abs=1e-6)


def test_one_lane_per_drivable_lanelet_direction(imported, reference) -> None:
    _, lmap, _, _, _, nodes = reference
    assert imported.counts["lanelets"] == len(lmap.laneletLayer) == 371
    assert set(imported.lane_of) == set(nodes)
    assert sum(1 for _ in imported.network.lanes()) == len(nodes)


def test_lanes_keep_the_lanelet_centreline_and_bounds(imported, reference) -> None:
    lanelet2, _, _, _, _, nodes = reference
    for key, ll in nodes.items():
        lane = imported.network.lane(imported.lane_of[key])
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
        centre = np.array([(p.x, p.y) for p in ll.centerline])
        assert xy[0] == pytest.approx(centre[0], abs=1e-9)
        assert xy[-1] == pytest.approx(centre[-1], abs=1e-9)
        length = float(np.hypot(*np.diff(xy, axis=0).T).sum())
        assert length == pytest.approx(lanelet2.geometry.length2d(ll), rel=1e-3, abs=0.02)
        b = imported.bounds[lane.id]
        assert b.left_m == pytest.approx(np.array([(p.x, p.y) for p in ll.leftBound]))
        assert b.right_m == pytest.approx(np.array([(p.x, p.y) for p in ll.rightBound]))
        assert lane.width_m is not None and 1.0 < lane.width_m < 20.0  # one is a 14.8 m fan


def test_exits_are_lanelet2_successors(imported, reference) -> None:
    from ssti_plan.interop.lanelet2_map import key_of

    _, _, _, default, _, nodes = reference
    for key, ll in nodes.items():
        lane = imported.network.lane(imported.lane_of[key])
        ours = {imported.lanelet_of[e.to_id.lane_id] for e in lane.exits}
        theirs = {key_of(f) for f in default.following(ll, False)} & set(nodes)
        assert ours == theirs, key


def test_lane_changes_are_the_ones_lanelet2_allows(imported, reference) -> None:
    from ssti_plan.interop.lanelet2_map import key_of
    from ssti_plan.routing import EdgeKind, RoutePlanner

    _, _, _, default, _, nodes = reference
    allowed = set()
    for key, ll in nodes.items():
        for other in (default.left(ll), default.right(ll)):
            if other is not None and key_of(other) in nodes:
                allowed.add((key, key_of(other)))
    assert len(allowed) == 113
    graph = RoutePlanner(imported.network).graph
    used = {(imported.lanelet_of[graph.ids[a].lane_id], imported.lanelet_of[graph.ids[b].lane_id])
            for a, b, k in zip(graph.src, graph.dst, graph.kind, strict=True)
            if k == EdgeKind.LANE_CHANGE}
    assert used <= allowed
    # a solid line between same-direction lanelets exists on this map and is never crossed
    solid = [(k, key_of(o)) for k, ll in nodes.items()
             for o in (default.adjacentLeft(ll), default.adjacentRight(ll)) if o is not None]
    assert solid
    assert not (set(solid) & used)


def test_traffic_lights_are_stops(imported, reference) -> None:
    _, _, _, _, _, nodes = reference
    with_light = {k for k, ll in nodes.items() if ll.trafficLights()}
    stopped = {imported.lanelet_of[w.lane_id] for w in imported.stop_reasons}
    assert with_light and with_light <= stopped
    assert set(imported.stop_reasons.values()) == {"traffic_light"}


def test_speed_limits_are_lanelet2_traffic_rules(imported, reference) -> None:
    _, _, rules, _, _, nodes = reference
    for key, ll in nodes.items():
        seg = imported.lane_of[key].segment
        assert imported.speed_limits_mps[seg] <= rules.speedLimit(ll).speedLimitMPS + 1e-9


def test_parking_areas_are_zones(imported, reference) -> None:
    _, lmap, _, _, _, _ = reference
    parking = [a for a in lmap.areaLayer if a.attributes["subtype"] == "parking"]
    assert len(imported.network.zones) == len(parking) == 19
    for z in imported.network.zones:
        assert len(z.perimeter.points) >= 3


def _sequence_cost(reference, seq: tuple[str, ...]) -> float | None:
    """Lanelet2's cost of a lanelet sequence in the comparison's cost model (None when a step
    is neither a successor nor an allowed lane change there)."""
    lanelet2, _, _, _, costed, nodes = reference
    rel_t = lanelet2.routing.RelationType
    total = 0.0
    for a, b in zip(seq, seq[1:], strict=False):
        rel = costed.routingRelation(nodes[a], nodes[b])
        if rel == rel_t.Successor:
            total += 0.5 * (lanelet2.geometry.length2d(nodes[a])
                            + lanelet2.geometry.length2d(nodes[b]))
        elif rel in (rel_t.Left, rel_t.Right):
            total += LANE_CHANGE_COST_M
        else:
            return None
    return total


def _route(planner, imported, a: str, b: str):
    from ssti_plan.routing import NoRoute

    src = imported.network.lane(imported.lane_of[a]).waypoints[0].id
    dst = imported.network.lane(imported.lane_of[b]).waypoints[-1].id
    try:
        return planner.route(src, dst)
    except NoRoute:
        return None


@pytest.fixture(scope="module")
def comparison(imported, reference):
    """Our routes and Lanelet2's shortest paths between 100 seeded lanelet pairs that Lanelet2
    connects (in the comparison's cost model), and 100 it cannot connect at all."""
    from ssti_plan.interop.lanelet2_map import key_of
    from ssti_plan.routing import RoutePlanner, RoutingParams

    _, _, _, default, costed, nodes = reference
    planner = RoutePlanner(imported.network, RoutingParams(
        turn_penalty_m=0.0, lane_change_penalty_m=LANE_CHANGE_COST_M))
    rng = random.Random(18)
    keys = sorted(nodes)
    connected, apart = [], []
    while len(connected) < PAIRS or len(apart) < PAIRS:
        a, b = rng.sample(keys, 2)
        if default.shortestPath(nodes[a], nodes[b]) is None:
            if len(apart) < PAIRS:   # not even with every lane change Lanelet2 allows
                apart.append((a, b, _route(planner, imported, a, b)))
            continue
        path = costed.shortestPath(nodes[a], nodes[b])
        if path is not None and len(connected) < PAIRS:
            route = _route(planner, imported, a, b)
            connected.append((a, b, tuple(key_of(x) for x in path), route))
    return connected, apart


def test_pairs_lanelet2_cannot_connect_have_no_route(comparison) -> None:
    _, apart = comparison
    assert len(apart) == PAIRS
    assert [(a, b) for a, b, r in apart if r is not None] == []


def test_every_route_is_a_path_lanelet2_allows(comparison, imported, reference) -> None:
    connected, _ = comparison
    routed = [(a, b, imported.lanelets_of_route(r.nodes)) for a, b, _, r in connected if r]
    assert len(routed) >= 95
    for a, b, seq in routed:
        assert seq[0] == a and seq[-1] == b
        assert _sequence_cost(reference, seq) is not None, seq


def test_routes_agree_with_lanelet2_shortest_path(comparison, imported, reference) -> None:
    """Same lanelet sequence, or one of the same Lanelet2 cost, on at least 90 of 100 pairs
    (measured 92 with the quintic lane-change model, 98 with the two-arc 8.5 m one it
    replaced: docs/interop.md); a successor-only route is as long as its lanelets."""
    lanelet2, _, _, _, _, nodes = reference
    connected, _ = comparison
    agree = 0
    for _, _, theirs, route in connected:
        if route is None:
            continue
        ours = imported.lanelets_of_route(route.nodes)
        if ours == theirs or math.isclose(_sequence_cost(reference, ours),
                                          _sequence_cost(reference, theirs), abs_tol=1e-6):
            agree += 1
        if ours == theirs and not route.lane_changes:
            length = sum(lanelet2.geometry.length2d(nodes[k]) for k in ours)
            assert route.length_m == pytest.approx(length, rel=1e-3, abs=0.05)
    assert agree >= 90, f"{agree} of {PAIRS} routes agree with Lanelet2"
