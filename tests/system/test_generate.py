"""The seeded scenario generator (issue 16): the same seed gives the same scenario file, every
kind can be drawn on the embedded maps, and what it writes is a valid scenario whose
blockages lie on the route."""

from __future__ import annotations

import pytest
import yaml

from rndf import network_geometry
from ssti_plan.sim import generate as G
from ssti_plan.sim import reachability as R
from ssti_plan.sim.maps import MAPS
from ssti_plan.sim.scenario import parse_scenario


def test_same_seed_same_file_and_seeds_differ() -> None:
    a, b = G.generate(7), G.generate(7)
    assert yaml.safe_dump(a.doc) == yaml.safe_dump(b.doc)
    docs = {yaml.safe_dump(G.generate(s).doc) for s in range(6)}
    assert len(docs) == 6


@pytest.mark.parametrize("kind", G.KINDS)
def test_every_kind_on_the_embedded_maps(kind) -> None:
    g = G.generate(3, maps=["darpa_sample", "ucfe"], kinds=[kind])
    sc = parse_scenario(yaml.safe_dump(g.doc), g.name)  # a valid scenario file
    assert g.kind == kind and g.map in ("darpa_sample", "ucfe")
    assert sc.start is not None and len(sc.mission) == 1
    assert 90.0 <= sc.end.time_limit_s <= 600.0  # a short local episode
    if kind == "mission":
        assert not sc.traffic
    else:
        assert sc.traffic
    assert g.expect in ("completed", "unreachable")
    if kind not in G.BLOCKING_KINDS:
        assert g.expect == "completed"


def test_blockages_lie_on_the_route_and_the_expectation_is_the_reference() -> None:
    """Each blocking kind puts a box within a lane of the first route, and its expected
    outcome is the independent reachability answer for that placement."""
    from shapely.geometry import LineString, Point

    for seed in range(4):
        for kind in ("lane_block", "closure", "checkpoint_block"):
            g = G.generate(seed, maps=["darpa_sample", "ucfe"], kinds=[kind])
            ctx = G._context(MAPS[g.map])
            route = ctx.routes.mission(g.doc["mission"], start=g.doc["start"]["waypoint"])
            plan = ctx.paths.plan(route)
            line = LineString([(x, y) for r in plan.runs
                               for x, y in zip(r.path.x_m, r.path.y_m, strict=True)])
            near = min(line.distance(Point(t["x_m"], t["y_m"])) for t in g.doc["traffic"])
            assert near < 2.5, (seed, kind, near)
            lanes = G._route_lanes(route, ctx.net)
            reach = R.reference_reachable(g.doc["start"]["waypoint"], g.doc["mission"],
                                          g.doc["traffic"], ctx.net, ctx.width_m, lanes)
            seen = G._discovery_start(plan, g.doc["traffic"])
            if reach and seen is not None:  # and from where the car sees the blockage
                reach = R.reference_reachable(seen, g.doc["mission"], g.doc["traffic"],
                                              ctx.net, ctx.width_m, lanes)
            assert g.expect == ("completed" if reach else "unreachable")


def test_a_way_around_that_leaves_before_the_car_sees_the_block_is_none() -> None:
    """DARPA sample, a car parked in 7.1 (a one-way street with one lane): from the start
    the reference goes round the block by other streets, but where the car sees it (25 m
    before) it is in 7.1, with no lane beside and none to turn into: unreachable, which is
    what the planner reports (the campaign counted it a failure)."""
    g = G.generate(3013, maps=["darpa_sample", "ucfe"],
                   kinds=[k for k in G.KINDS if k != "surprise"])
    assert g.kind == "parked" and g.expect == "unreachable"
    ctx = G._context(MAPS[g.map])
    route = ctx.routes.mission(g.doc["mission"], start=g.doc["start"]["waypoint"])
    lanes = G._route_lanes(route, ctx.net)
    assert R.reference_reachable(g.doc["start"]["waypoint"], g.doc["mission"],
                                 g.doc["traffic"], ctx.net, ctx.width_m, lanes)
    seen = G._discovery_start(ctx.paths.plan(route), g.doc["traffic"])
    assert seen is not None and seen.startswith("7.1.")
    assert not R.reference_reachable(seen, g.doc["mission"], g.doc["traffic"], ctx.net,
                                     ctx.width_m, lanes)


def test_bad_requests() -> None:
    with pytest.raises(ValueError, match="unknown scenario kind"):
        G.generate(1, maps=["darpa_sample"], kinds=["teleport"])
    with pytest.raises(G.GenerateError, match="none of the maps"):
        G.generate(1, maps=[])


def test_a_mover_that_leaves_is_no_obstacle_after_its_path() -> None:
    """``at_end: leave``: the generated movers turn off the map at their path's end instead of
    standing there for ever (a mover ending on the ego's goal spot made a run stuck)."""
    import rndf
    from ssti_plan.config import adapters, default_config
    from ssti_plan.drive_plan import DrivePlanner
    from ssti_plan.routing import RoutePlanner
    from ssti_plan.sim.scenario import Mover
    from ssti_plan.sim.traffic import Traffic

    net = rndf.load_builtin("darpa_sample")
    cfg = default_config()
    routes = RoutePlanner(net, adapters.routing_params(cfg))
    paths = DrivePlanner(net, None, adapters.vehicle_params(cfg))
    spec = dict(start="4.1.2", via=("4.1.3",), speed=({"t_s": 0.0, "v_mps": 10.0},))
    stay = Traffic(net, routes, paths, (Mover(id="stay", **spec),))
    leave = Traffic(net, routes, paths, (Mover(id="leave", at_end="leave", **spec),))
    for tr in (stay, leave):
        for k in range(600):  # 60 s at 10 m/s: far past the 4.1.2 -> 4.1.3 stretch
            tr.step(k * 0.1, 0.1)
    assert [b.id for b in stay.boxes()] == ["stay"] and stay.boxes()[0].vx_mps == 0.0
    assert leave.boxes() == []


def test_oncoming_traffic_only_where_it_can_pass() -> None:
    """An oncoming car is generated only in an opposing lane whose centreline stays
    ``PASS_APART_M`` from the ego's lane: on the DARPA sample every two-way road qualifies;
    UT Austin's 4.1 / 4.2 share one centreline near their ends (a scripted car there drives
    head-on into the ego), Stanford's lanes do not."""
    from ssti_plan.sim import generate as g
    from tests.routing.shared_maps import shared_map

    ctx = g._context(MAPS["darpa_sample"])
    geo = network_geometry(ctx.net, ctx.width_m)
    pairs = [(la.id, o) for la in ctx.net.lanes() for o in geo.neighbors(la.id).opposing]
    assert pairs and all(g._passable(ctx, a, b) for a, b in pairs)
    shared_map("utaustin_prc_large.rndf")  # skips cleanly without the shared corpus
    ut = g._context(MAPS["utaustin_prc"])
    from rndf import LaneId

    assert not g._passable(ut, LaneId(4, 1), LaneId(4, 2))
    assert not g._passable(ut, LaneId(2, 2), LaneId(2, 1))
    assert g._passable(ut, LaneId(1, 1), LaneId(1, 2))
