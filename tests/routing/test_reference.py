"""Route costs equal an independent shortest-path implementation (scipy.sparse.csgraph on the
same edge list) for 1,000 random pairs per map, for every engine."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from shared_maps import shared_map

import rndf
from ssti_plan.routing import ENGINES, NoRoute, RoutePlanner
from ssti_plan.routing.contract import Unreachable, contracted

N_PAIRS = 1000


def _maps() -> list:
    out = [pytest.param(lambda: rndf.load_builtin("darpa_sample"), id="darpa_sample"),
           pytest.param(lambda: rndf.load_builtin("ucfe"), id="ucfe")]
    out.append(pytest.param(lambda: shared_map("darpa_nqe_rndf.rndf"), id="nqe"))
    return out


def _reference_csr(g) -> sp.csr_matrix:
    """CSR of the edge list with parallel edges min-reduced by hand: a csr built directly from
    duplicate (i, j) entries would *add* them."""
    best: dict[tuple[int, int], float] = {}
    for a, b, c in zip(g.src.tolist(), g.dst.tolist(), g.cost.tolist(), strict=True):
        if (a, b) not in best or c < best[(a, b)]:
            best[(a, b)] = c
    rows, cols = zip(*best.keys(), strict=True)
    return sp.csr_matrix((list(best.values()), (rows, cols)), shape=(g.n_nodes, g.n_nodes))


@pytest.mark.parametrize("load", _maps())
def test_random_pairs_match_scipy(load) -> None:
    net = load()
    planners = {e: RoutePlanner(net, engine=e) for e in ENGINES}
    g = planners["scipy"].graph
    ref = _reference_csr(g)
    rng = random.Random(20071103)
    pairs = [(rng.randrange(g.n_nodes), rng.randrange(g.n_nodes)) for _ in range(N_PAIRS)]
    sources = sorted({s for s, _ in pairs})
    dist = dijkstra(ref, directed=True, indices=sources)
    row = {s: k for k, s in enumerate(sources)}
    lookup = g.edge_lookup()
    reachable = 0
    for i, (s, t) in enumerate(pairs):
        expect = float(dist[row[s], t])
        engine = ENGINES[i % len(ENGINES)]
        try:
            leg = planners[engine].route(g.ids[s], g.ids[t]).legs[0]
        except NoRoute as exc:
            assert not np.isfinite(expect), f"{engine}: {g.ids[s]}->{g.ids[t]}: {exc}"
            continue
        reachable += 1
        assert leg.cost == pytest.approx(expect, rel=1e-9, abs=1e-6), (engine, s, t)
        idx = [g.index[n] for n in leg.nodes]
        assert idx[0] == s and idx[-1] == t
        steps = [lookup[(u, v)] for u, v in zip(idx, idx[1:], strict=False)]  # all are edges
        assert sum(g.cost[e] for e in steps) == pytest.approx(expect, rel=1e-9, abs=1e-6)
        assert leg.length_m == pytest.approx(sum(g.length_m[e] for e in steps))
    assert reachable > N_PAIRS // 3  # the maps are mostly strongly connected


@pytest.mark.parametrize("load", _maps()[:2])
def test_two_sided_scipy_search_matches_scipy(load) -> None:
    """The radius-limited search from both ends (used on big maps) is exact, also with
    excluded nodes; forced on here for maps small enough to check many pairs."""
    net = load()
    g = RoutePlanner(net).graph
    c = contracted(g)
    rng = random.Random(5)
    ref = _reference_csr(g)
    for k in range(300):
        s, t = rng.randrange(g.n_nodes), rng.randrange(g.n_nodes)
        excl = {rng.randrange(g.n_nodes) for _ in range(k % 4)} - {s, t}
        if excl:
            keep = ~np.isin(g.src, list(excl)) & ~np.isin(g.dst, list(excl))
            m = sp.csr_matrix((g.cost[keep], (g.src[keep], g.dst[keep])), shape=ref.shape)
        else:
            m = ref
        expect = float(dijkstra(m, indices=s)[t])
        try:
            got = c.shortest(s, t, excl, engine="scipy", two_sided=True)
        except Unreachable:
            assert not np.isfinite(expect)
            continue
        assert got.cost == pytest.approx(expect, rel=1e-9, abs=1e-6)
        assert not set(got.nodes) & excl
        lookup = g.edge_lookup()
        assert all((u, v) in lookup for u, v in zip(got.nodes, got.nodes[1:], strict=False))


def test_time_objective_matches_scipy_and_prefers_fast_roads() -> None:
    from ssti_plan.routing import RoutingParams

    net = rndf.load_builtin("ucfe")
    mdf = rndf.load_builtin("ucfe_mdf_1")
    p = RoutePlanner(net, RoutingParams(objective="time"), mission=mdf)
    g = p.graph
    assert g.speed_limits_mps  # the MDF's limits reached the graph
    ref = _reference_csr(g)
    rng = random.Random(11)
    for _ in range(100):
        s, t = rng.randrange(g.n_nodes), rng.randrange(g.n_nodes)
        expect = float(dijkstra(ref, indices=s)[t])
        try:
            leg = p.route(g.ids[s], g.ids[t]).legs[0]
        except NoRoute:
            assert not np.isfinite(expect)
            continue
        assert leg.cost == pytest.approx(expect, rel=1e-9, abs=1e-9)
        # the cost is the travel time plus the penalties (converted to seconds)
        assert leg.cost >= leg.travel_time_s - 1e-9


@pytest.mark.parametrize("load", _maps())
def test_cut_steps_match_scipy_without_those_edges(load) -> None:
    """Excluded steps (``Exclusion.edges``: a closure cutting a lane between two waypoints,
    both staying usable) give the shortest path of the edge list without those edges, for
    every engine; the route never takes a cut step, and it still passes through their ends
    where that is shorter."""
    from ssti_plan.routing import Exclusion

    net = load()
    planners = {e: RoutePlanner(net, engine=e) for e in ENGINES}
    g = planners["scipy"].graph
    rng = random.Random(15)
    edges = list(zip(g.src.tolist(), g.dst.tolist(), strict=True))
    through_ends = 0
    for k in range(150):
        cut = {edges[rng.randrange(len(edges))] for _ in range(1 + k % 3)}
        keep = np.array([(a, b) not in cut for a, b in edges])
        m = sp.csr_matrix((g.cost[keep], (g.src[keep], g.dst[keep])),
                          shape=(g.n_nodes, g.n_nodes))
        # start just before a cut step half of the time: the case the reroute meets
        s = next(iter(cut))[0] if k % 2 else rng.randrange(g.n_nodes)
        t = rng.randrange(g.n_nodes)
        expect = float(dijkstra(m, indices=s)[t])
        engine = ENGINES[k % len(ENGINES)]
        excl = Exclusion(edges=frozenset((g.ids[a], g.ids[b]) for a, b in cut))
        try:
            leg = planners[engine].route(g.ids[s], g.ids[t], exclude=excl).legs[0]
        except NoRoute:
            assert not np.isfinite(expect), (engine, g.ids[s], g.ids[t], excl.names())
            continue
        assert leg.cost == pytest.approx(expect, rel=1e-9, abs=1e-6), (engine, excl.names())
        idx = [g.index[n] for n in leg.nodes]
        steps = set(zip(idx, idx[1:], strict=False))
        assert not steps & cut
        through_ends += bool({u for u, _ in cut} & set(idx[1:-1]) or
                             {v for _, v in cut} & set(idx[1:-1]))
    assert through_ends > 0  # the ends of cut steps stay usable


def test_cut_step_keeps_the_intersection_past_a_closure() -> None:
    """NQE, Washington St: a closure between 10.1.4 and 10.1.5, where 10.1.5 is entered from
    12.1.11 / 12.2.11. Excluding the waypoint 10.1.5 leaves checkpoint 7 (10.1.7) unreachable;
    cutting the step 10.1.4 -> 10.1.5 finds the way round through that intersection."""
    from rndf import WaypointId as W
    from ssti_plan.routing import Exclusion

    p = RoutePlanner(shared_map("darpa_nqe_rndf.rndf"))
    with pytest.raises(NoRoute, match="10.1.5 is excluded"):
        p.mission([7], start="10.1.2", exclude=Exclusion.of("10.1.5"))
    leg = p.mission([7], start="10.1.2",
                    exclude=Exclusion(edges=frozenset({(W(10, 1, 4), W(10, 1, 5))}))).legs[0]
    names = [str(n) for n in leg.nodes]
    assert names[:3] == ["10.1.2", "10.1.3", "10.1.4"] and "12.2.12" in names
    assert names[-3:] == ["10.1.5", "10.1.6", "10.1.7"]
    assert ("10.1.4", "10.1.5") not in set(zip(names, names[1:], strict=False))


def test_a_pose_on_a_cut_step_has_no_route_through_it() -> None:
    """A car standing between the two waypoints of a cut step (in front of the closure) cannot
    drive on to the step's end: no route, even to that very waypoint."""
    from rndf import WaypointId as W
    from ssti_plan.routing import Exclusion, Pose

    net = rndf.load_builtin("ucfe")
    p = RoutePlanner(net)
    a, b = net.waypoint("4.1.1"), net.waypoint("4.1.2")
    pose = Pose(a.x_m + 0.3 * (b.x_m - a.x_m), a.y_m + 0.3 * (b.y_m - a.y_m),
                math.atan2(b.y_m - a.y_m, b.x_m - a.x_m))
    assert p.route(pose, "4.1.2").legs[0].nodes[-1] == W(4, 1, 2)
    with pytest.raises(NoRoute, match="cut step 4.1.1>4.1.2"):
        p.route(pose, "4.1.2", exclude=Exclusion(edges=frozenset({(W(4, 1, 1), W(4, 1, 2))})))
