"""Routing benchmarks: one leg on the sample, final-event and Victorville maps, a whole MDF
mission, a reroute, and the scale study on synthetic city grids (10^3 to 10^6 waypoints).

Side by side in the same run, on the same random pairs (from the largest strongly connected
component): the planner (contracted graph, ``scipy`` engine, the default), the planner with the
``networkx`` (bidirectional Dijkstra) and ``astar`` engines on the contracted graph, and the plain
baselines on the full lane graph: networkx Dijkstra, networkx A* (Euclidean heuristic:
admissible since every edge costs at least its straight-line length) and scipy csgraph Dijkstra.
Each case checks its answers against scipy on the full graph before timing.
"""

from __future__ import annotations

import json
import math
import os
import random
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

import rndf
from benchmarks.harness import RESULTS_DIR, Case
from ssti_plan.routing import Exclusion, LaneGraph, RoutePlanner, contracted

SHARED = Path(os.environ.get("SSTI_SHARED_DATA")
              or Path(__file__).resolve().parents[2] / "shared" / "data" / "rndf")
VICTORVILLE = SHARED / "cornell_victorville_1.2.rndf"


_BUILD_S: dict[tuple[str, str], float] = {}


def _planner(name: str, engine: str = "scipy") -> RoutePlanner:
    return _planner_cached(name, engine)  # one cache key per (name, engine)


@cache
def _planner_cached(name: str, engine: str) -> RoutePlanner:
    net = _network(name)
    t0 = time.perf_counter()
    p = RoutePlanner(net, engine=engine)  # type: ignore[arg-type]
    # graph + contraction + matrices (the lane graph itself is shared between engines)
    _BUILD_S.setdefault((name, engine), time.perf_counter() - t0)
    return p


@cache
def _network(name: str) -> rndf.RoadNetwork:
    if name == "victorville":
        net = rndf.load(VICTORVILLE)
    elif name.startswith("city:"):
        net = _city(int(name.split(":")[1]))[0]
    else:
        net = rndf.load_builtin(name)
    assert isinstance(net, rndf.RoadNetwork)
    return net


@cache
def _pairs(name: str, n: int = 2000, seed: int = 7) -> list[tuple[int, int]]:
    """Random (s, t) node pairs inside the largest strongly connected component."""
    from scipy.sparse.csgraph import connected_components

    g = _planner(name).graph
    _, labels = connected_components(g.csr, directed=True, connection="strong")
    big = np.flatnonzero(labels == np.bincount(labels).argmax())
    rng = random.Random(seed)
    return [(int(rng.choice(big)), int(rng.choice(big))) for _ in range(n)]


def _full_scipy(g: LaneGraph, s: int, t: int) -> float:
    from scipy.sparse.csgraph import dijkstra

    return float(dijkstra(g.csr, indices=s)[t])


def _check(name: str, engine: str = "scipy", k: int = 20) -> Callable[[], None]:
    def check() -> None:
        p = _planner(name, engine)
        g = p.graph
        for s, t in _pairs(name)[:k]:
            got = p.route(g.ids[s], g.ids[t]).legs[0].cost
            ref = _full_scipy(g, s, t)
            assert math.isclose(got, ref, rel_tol=1e-9, abs_tol=1e-6), (name, engine, s, t)
    return check


def _measure_planner(name: str, engine: str) -> Callable[[int], list[float]]:
    def measure(n: int) -> list[float]:
        p = _planner(name, engine)
        ids = p.graph.ids
        out = []
        for s, t in _pairs(name)[:n]:
            t0 = time.perf_counter()
            p.route(ids[s], ids[t])
            out.append(time.perf_counter() - t0)
        return out
    return measure


def _measure_baseline(name: str, kind: str) -> Callable[[int], list[float]]:
    def measure(n: int) -> list[float]:
        import networkx as nx
        from scipy.sparse.csgraph import dijkstra

        g = _planner(name).graph
        G = g.nx
        ids = g.ids
        xy = g.xy
        csr = g.csr
        out = []
        for s, t in _pairs(name)[:n]:
            a, b = ids[s], ids[t]
            t0 = time.perf_counter()
            if kind == "nx_dijkstra":
                nx.dijkstra_path(G, a, b, weight="weight")
            elif kind == "nx_astar":
                bx, by = xy[t]

                def h(u, _v, bx=bx, by=by):
                    x, y = G.nodes[u]["xy"]
                    return math.hypot(x - bx, y - by)

                nx.astar_path(G, a, b, heuristic=h, weight="weight")
            else:
                _, pred = dijkstra(csr, indices=s, return_predecessors=True)
                path = [t]
                while path[-1] != s:
                    path.append(int(pred[path[-1]]))
            out.append(time.perf_counter() - t0)
        return out
    return measure


def _leg_cases(label: str, name: str, goal_s: float, repeats: int) -> list[Case]:
    base = f"route_leg_{label}"
    info = lambda: {"nodes": _planner(name).graph.n_nodes,  # noqa: E731
                    "edges": _planner(name).graph.n_edges,
                    "decision_nodes": contracted(_planner(name).graph).n_nodes}
    cases = [
        Case(base, measure=_measure_planner(name, "scipy"), baseline=f"{base}_nx_dijkstra_full",
             repeats=repeats, quick_repeats=5, check=_check(name), goal_s=goal_s, extra=info,
             description=f"planner, contracted graph, scipy engine ({label})"),
        Case(f"{base}_networkx", measure=_measure_planner(name, "networkx"),
             baseline=f"{base}_nx_dijkstra_full", repeats=repeats, quick_repeats=5,
             check=_check(name, "networkx"), description="planner, contracted, networkx bidir."),
        Case(f"{base}_astar", measure=_measure_planner(name, "astar"),
             baseline=f"{base}_nx_dijkstra_full", repeats=repeats, quick_repeats=5,
             check=_check(name, "astar"), description="planner, contracted, networkx A*"),
    ]
    for kind, desc in (("nx_dijkstra", "networkx Dijkstra, full graph"),
                       ("nx_astar", "networkx A* (Euclidean), full graph"),
                       ("scipy", "scipy csgraph Dijkstra + path, full graph")):
        cases.append(Case(f"{base}_{kind}_full", measure=_measure_baseline(name, kind),
                          repeats=repeats, quick_repeats=5, description=desc))
    return cases


def _mission_case() -> Case:
    def run() -> object:
        p = _mission_planner()
        return p.mission()

    def check() -> None:
        r = run()
        mdf = _mission_planner().mission_spec
        assert mdf is not None and len(r.legs) == len(mdf.checkpoints) - 1

    return Case("route_mission_ucfe", fn=run, repeats=30, check=check,
                extra=lambda: {"legs": len(run().legs), "length_m": round(run().length_m, 1)},
                description="whole UC final-event MDF B26-1 (39 legs)")


@cache
def _mission_planner() -> RoutePlanner:
    return RoutePlanner(_network("ucfe"), mission=rndf.load_builtin("ucfe_mdf_1"))


@cache
def _reroute_request() -> tuple[rndf.WaypointId, rndf.WaypointId, Exclusion]:
    """A leg of the final-event mission and an exclusion blocking the middle of its path."""
    p = _mission_planner()
    leg = max(p.mission().legs, key=lambda lg: len(lg.nodes))
    mid = leg.nodes[len(leg.nodes) // 2]
    return leg.from_id, leg.to_id, Exclusion.of(mid)


def _reroute_case() -> Case:
    def run() -> object:
        a, b, ex = _reroute_request()
        return _mission_planner().reroute(a, b, ex)

    def check() -> None:
        a, b, ex = _reroute_request()
        r = run()
        assert not set(r.nodes) & ex.node_ids()

    return Case("route_reroute_ucfe", fn=run, repeats=100, check=check,
                description="reroute of the longest final-event leg, its middle waypoint excluded")


# ---- the scale study ------------------------------------------------------------------------
SCALE_SIZES = (1_000, 10_000, 100_000, 1_000_000)
QUICK_SCALE_SIZES = (1_000, 10_000)
_SCALE: dict[int, dict] = {}


@cache
def _city(target: int) -> tuple[rndf.RoadNetwork, dict]:
    from benchmarks.citygen import city_for_waypoints, generate

    spec = city_for_waypoints(target)
    t0 = time.perf_counter()
    text, _ = generate(spec)
    t1 = time.perf_counter()
    net = rndf.parse_rndf(text, filename=f"city_{target}.rndf")
    t2 = time.perf_counter()
    assert isinstance(net, rndf.RoadNetwork)
    return net, {"generate_s": t1 - t0, "parse_s": t2 - t1, "grid": f"{spec.nx}x{spec.ny}",
                 "rndf_bytes": len(text)}


def _scale_case(target: int, quick: bool) -> Case:
    name = f"city:{target}"

    def measure(n: int) -> list[float]:
        _, meta = _city(target)
        p = _planner(name)
        build_s = _BUILD_S[(name, "scipy")]
        xs = _measure_planner(name, "scipy")(n)
        nx_s = None
        if target <= 100_000:
            nx_s = float(np.median(_measure_planner(name, "networkx")(min(n, 20))))
        g = p.graph
        _SCALE[target] = {
            "waypoints": g.n_nodes, "edges": g.n_edges, "decision_nodes": contracted(g).n_nodes,
            "build_s": build_s, "median_s": float(np.median(xs)),
            "p99_s": float(np.percentile(xs, 99)), "median_networkx_s": nx_s, **meta,
        }
        return xs

    def extra() -> dict:
        rec = dict(_SCALE.get(target, {}))
        _plot_scale(quick)
        return rec

    return Case(f"route_city_{target:.0e}".replace("+0", "").replace("+", ""), measure=measure,
                repeats=100 if target < 1_000_000 else 40, quick_repeats=5,
                check=_check(name, k=5), extra=extra, goal_s=0.2 if target >= 1_000_000 else None,
                description=f"synthetic city grid, about {target} waypoints (parse+build untimed)")


def _plot_scale(quick: bool) -> None:
    if not _SCALE:
        return
    stem = "routing_scale_quick" if quick else "routing_scale"
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sizes = sorted(_SCALE)
    w = [_SCALE[s]["waypoints"] for s in sizes]
    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    ax.loglog(w, [_SCALE[s]["median_s"] * 1e3 for s in sizes], "o-", label="planner median")
    ax.loglog(w, [_SCALE[s]["p99_s"] * 1e3 for s in sizes], "s--", label="planner p99")
    nxs = [(ww, _SCALE[s]["median_networkx_s"]) for ww, s in zip(w, sizes, strict=True)
           if _SCALE[s]["median_networkx_s"] is not None]
    if nxs:
        ax.loglog([a for a, _ in nxs], [b * 1e3 for _, b in nxs], "^:",
                  label="networkx engine median")
    ax.axhline(200.0, color="red", lw=0.8, label="goal at 10^6: 200 ms")
    ax.set_xlabel("waypoints (nodes of the lane graph)")
    ax.set_ylabel("query time per leg [ms]")
    ax.set_title("Route query time vs map size (synthetic city grids)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(RESULTS_DIR / f"{stem}.png", dpi=120, bbox_inches="tight")
    (RESULTS_DIR / f"{stem}.json").write_text(
        json.dumps({str(k): v for k, v in _SCALE.items()}, indent=2) + "\n", encoding="utf-8")


def cases(quick: bool) -> list[Case]:
    repeats = 200
    out = _leg_cases("sample", "darpa_sample", 1e-3, repeats)
    out += _leg_cases("ucfe", "ucfe", 1e-3, repeats)
    if VICTORVILLE.is_file():
        out += _leg_cases("victorville", "victorville", 5e-3, repeats)
    out += [_mission_case(), _reroute_case()]
    for size in QUICK_SCALE_SIZES if quick else SCALE_SIZES:
        out.append(_scale_case(size, quick))
    return out
