"""The contracted lane graph: chains of along-lane edges collapsed, decision points as nodes.

Most waypoints have exactly one way in and one way out (the previous and the next waypoint of a
single-lane road). A *decision node* is any node whose in-degree or out-degree differs from 1;
every other node is *interior* to exactly one *chain*: the unique path from a decision node
through interior nodes to the next decision node. Each chain becomes one edge of the contracted
graph whose cost is the chain's summed cost, and its interior nodes are stored so that paths
expand back to every original waypoint. (A loop of interior nodes with no decision node gets
one of its nodes promoted to decision node.)

A query from ``s`` to ``t`` is exact: an interior ``s`` can only leave along its chain, so the
search starts at the chain's end with the remaining cost; an interior ``t`` can only be reached
along its chain, so the search ends at the chain's start and adds the prefix cost; ``s`` before
``t`` on the same chain is the direct stretch (never beaten, costs being >= 0).

Exclusions remove decision nodes and every chain with an excluded interior node; parallel chains
between the same two decision nodes are kept so that a blocked chain falls back to the next one.

Engines: ``networkx`` (bidirectional Dijkstra, the default), ``astar`` (networkx A* with the
Euclidean heuristic scaled by :meth:`LaneGraph.heuristic_scale`, admissible because every edge
cost is >= the straight distance), ``scipy`` (``scipy.sparse.csgraph.dijkstra`` on a CSR matrix
built once).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from ssti_plan.routing.graph import LaneGraph

if TYPE_CHECKING:
    import networkx as nx
    import scipy.sparse as sp


Engine = Literal["networkx", "astar", "scipy"]
BIDIRECTIONAL_MIN_NODES = 20_000
"""The scipy engine searches from both ends at or above this many decision nodes."""
FIRST_RADIUS_FACTOR = 0.75
"""First search radius of the two-sided search, times the straight-line lower bound (exact in
one round when the route is at most twice that bound)."""
ENGINES: tuple[str, ...] = ("networkx", "astar", "scipy")


class Unreachable(Exception):
    """Internal: no path between two node indices (the planner turns it into ``NoRoute``)."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


@dataclass(frozen=True)
class NodePath:
    """A shortest path in node indices of the full graph: ``nodes`` (both ends), ``cost``."""

    nodes: tuple[int, ...]
    cost: float


@dataclass(eq=False)
class ContractedGraph:
    """See the module docstring. Index arrays refer to the full graph's node indices.

    decision: (N,) True for decision nodes; chain_src / chain_dst / chain_cost: (C,);
    chain_offsets: (C+1,) into chain_nodes (interior nodes, in order); node_chain: (N,) chain
    of an interior node (-1 for decision nodes); prefix_cost / suffix_cost: (N,) cost from the
    chain's start to the node and from the node to the chain's end.
    """

    graph: LaneGraph
    decision: np.ndarray
    chain_src: np.ndarray
    chain_dst: np.ndarray
    chain_cost: np.ndarray
    chain_offsets: np.ndarray
    chain_nodes: np.ndarray
    node_chain: np.ndarray
    prefix_cost: np.ndarray
    suffix_cost: np.ndarray
    pair_chains: dict[tuple[int, int], tuple[int, ...]]
    _lazy: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def n_nodes(self) -> int:
        """Decision nodes (the contracted graph's nodes)."""
        return int(self.decision.sum())

    @property
    def n_edges(self) -> int:
        """Distinct (src, dst) pairs of decision nodes joined by a chain."""
        return len(self.pair_chains)

    # ---- building --------------------------------------------------------------------------
    @classmethod
    def build(cls, g: LaneGraph) -> ContractedGraph:
        n = g.n_nodes
        src, dst, cost = g.src, g.dst, g.cost
        indeg = np.bincount(dst, minlength=n)
        outdeg = np.bincount(src, minlength=n)
        decision = (indeg != 1) | (outdeg != 1)
        order = np.argsort(src, kind="stable")
        starts = np.searchsorted(src[order], np.arange(n + 1))
        out_of = order  # out edges of u: out_of[starts[u]:starts[u+1]]
        node_chain = np.full(n, -1, dtype=np.int64)
        prefix = np.zeros(n)
        suffix = np.zeros(n)
        c_src: list[int] = []
        c_dst: list[int] = []
        c_cost: list[float] = []
        c_nodes: list[int] = []
        c_off: list[int] = [0]
        dst_l = dst.tolist()
        cost_l = cost.tolist()
        out_l = out_of.tolist()
        starts_l = starts.tolist()

        def walk(u: int) -> None:
            for k in range(starts_l[u], starts_l[u + 1]):
                e = out_l[k]
                v = dst_l[e]
                acc = cost_l[e]
                interior: list[int] = []
                costs: list[float] = []
                while not decision[v]:
                    interior.append(v)
                    costs.append(acc)
                    e2 = out_l[starts_l[v]]
                    acc += cost_l[e2]
                    v = dst_l[e2]
                cid = len(c_src)
                c_src.append(u)
                c_dst.append(v)
                c_cost.append(acc)
                for node, pc in zip(interior, costs, strict=True):
                    node_chain[node] = cid
                    prefix[node] = pc
                    suffix[node] = acc - pc
                c_nodes.extend(interior)
                c_off.append(len(c_nodes))

        for u in np.flatnonzero(decision).tolist():
            walk(u)
        # loops made only of interior nodes: promote one node per loop
        for u in range(n):
            if not decision[u] and node_chain[u] < 0:
                decision[u] = True
                walk(u)
        pairs: dict[tuple[int, int], list[int]] = {}
        for cid, (a, b) in enumerate(zip(c_src, c_dst, strict=True)):
            pairs.setdefault((a, b), []).append(cid)
        cc = np.asarray(c_cost, dtype=float)
        pair_chains = {k: tuple(sorted(v, key=lambda c: cc[c])) for k, v in pairs.items()}
        # the positions of interior nodes inside their chain
        return cls(
            graph=g, decision=decision, chain_src=np.asarray(c_src, dtype=np.int64),
            chain_dst=np.asarray(c_dst, dtype=np.int64), chain_cost=cc,
            chain_offsets=np.asarray(c_off, dtype=np.int64),
            chain_nodes=np.asarray(c_nodes, dtype=np.int64), node_chain=node_chain,
            prefix_cost=prefix, suffix_cost=suffix, pair_chains=pair_chains,
        )

    # ---- views built once ------------------------------------------------------------------
    @property
    def nx(self) -> nx.DiGraph:
        """The contracted graph in networkx (int nodes = full-graph indices); edge attributes
        ``weight`` (cheapest chain) and ``chains`` (all chains, cheapest first)."""
        g = self._lazy.get("nx")
        if g is None:
            import networkx as nx

            g = nx.DiGraph()
            g.add_nodes_from(np.flatnonzero(self.decision).tolist())
            cc = self.chain_cost
            g.add_edges_from((a, b, {"weight": float(cc[ch[0]]), "chains": ch})
                             for (a, b), ch in self.pair_chains.items())
            self._lazy["nx"] = g
        return g

    @property
    def dense_index(self) -> np.ndarray:
        """(N,) position of each decision node in the CSR matrix (-1 for interior nodes)."""
        d = self._lazy.get("dense")
        if d is None:
            d = np.full(len(self.decision), -1, dtype=np.int64)
            dn = np.flatnonzero(self.decision)
            dn = dn[np.argsort(_morton(self.graph.xy[dn]), kind="stable")]
            d[dn] = np.arange(len(dn))
            self._lazy["dense"] = d
            self._lazy["dense_nodes"] = dn
        return d

    @property
    def dense_nodes(self) -> np.ndarray:
        """The decision nodes in CSR order (inverse of :attr:`dense_index`)."""
        _ = self.dense_index
        return self._lazy["dense_nodes"]

    def csr(self, excluded_chains: np.ndarray | None = None,
            excluded_nodes: Collection[int] = ()) -> sp.csr_matrix:
        """CSR matrix of the cheapest usable chain per decision pair (cached when nothing is
        excluded). Parallel chains are min-reduced here: a CSR built from duplicates would add
        them."""
        if excluded_chains is None and not excluded_nodes:
            m = self._lazy.get("csr")
            if m is None:
                m = self._build_csr(np.ones(len(self.chain_src), dtype=bool))
                self._lazy["csr"] = m
            return m
        ok = np.ones(len(self.chain_src), dtype=bool)
        if excluded_chains is not None:
            ok[excluded_chains] = False
        if excluded_nodes:
            ex = np.fromiter(excluded_nodes, dtype=np.int64)
            ok &= ~np.isin(self.chain_src, ex) & ~np.isin(self.chain_dst, ex)
        return self._build_csr(ok)

    def _build_csr(self, ok: np.ndarray) -> sp.csr_matrix:
        import scipy.sparse as sp

        di = self.dense_index
        m = len(self.dense_nodes)
        a = di[self.chain_src[ok]]
        b = di[self.chain_dst[ok]]
        c = self.chain_cost[ok]
        key = a * max(m, 1) + b
        order = np.lexsort((c, key))
        first = np.ones(len(order), dtype=bool)
        if len(order) > 1:
            first[1:] = key[order][1:] != key[order][:-1]
        sel = order[first]
        return sp.csr_matrix((c[sel], (a[sel], b[sel])), shape=(m, m))

    def chain_interior(self, cid: int) -> np.ndarray:
        return self.chain_nodes[self.chain_offsets[cid]:self.chain_offsets[cid + 1]]

    # ---- queries ---------------------------------------------------------------------------
    def excluded_chains(self, excluded: Collection[int]) -> np.ndarray:
        """Chains that contain an excluded interior node."""
        if not excluded:
            return np.zeros(0, dtype=np.int64)
        ex = np.fromiter(excluded, dtype=np.int64)
        ch = self.node_chain[ex]
        return np.unique(ch[ch >= 0])

    def cut_positions(self, cut: Collection[tuple[int, int]]) -> dict[int, list[int]]:
        """Where the excluded steps ``(u, v)`` lie: chain -> positions of ``u`` along it (-1
        for the chain's source, k for its k-th interior node). A pair that is not a step of
        any chain is ignored (it cannot be driven anyway)."""
        out: dict[int, list[int]] = {}
        by_src = self._lazy.get("by_src")
        if by_src is None:
            by_src = {}
            for c, u in enumerate(self.chain_src.tolist()):
                by_src.setdefault(u, []).append(c)
            self._lazy["by_src"] = by_src
        for u, v in cut:
            c = int(self.node_chain[u])
            if c >= 0:
                inner = self.chain_interior(c)
                k = _pos(inner, u)
                nxt = int(inner[k + 1]) if k + 1 < len(inner) else int(self.chain_dst[c])
                if nxt == v:
                    out.setdefault(c, []).append(k)
                continue
            for c in by_src.get(u, ()):
                inner = self.chain_interior(c)
                first = int(inner[0]) if len(inner) else int(self.chain_dst[c])
                if first == v:
                    out.setdefault(c, []).append(-1)
        return out

    def shortest(
        self, s: int, t: int, excluded: Collection[int] = (), engine: Engine = "networkx",
        two_sided: bool | None = None, cut: Collection[tuple[int, int]] = (),
    ) -> NodePath:
        """Shortest path from node ``s`` to node ``t`` avoiding ``excluded`` nodes and the
        ``cut`` steps (node-index pairs ``(u, v)``: the chain holding the step is unusable
        past it).

        two_sided: for the scipy engine, search from both ends (None: when the graph has at
        least :data:`BIDIRECTIONAL_MIN_NODES` decision nodes).

        Raises :class:`Unreachable` with the reason when there is none. ``s == t`` is the
        empty path (cost 0).
        """
        if engine not in ENGINES:
            raise ValueError(f"unknown routing engine {engine!r}; known: {', '.join(ENGINES)}")
        excl = frozenset(int(x) for x in excluded)
        ids = self.graph.ids
        if s in excl:
            raise Unreachable(f"the start {ids[s]} is excluded")
        if t in excl:
            raise Unreachable(f"the goal {ids[t]} is excluded")
        if s == t:
            return NodePath((s,), 0.0)
        bad_chains = set(self.excluded_chains(excl).tolist())
        cuts = self.cut_positions(cut) if cut else {}
        bad_chains.update(cuts)
        cs = int(self.node_chain[s])
        ct = int(self.node_chain[t])

        def cut_between(c: int, lo: int, hi: int) -> bool:  # a cut step from position lo..hi
            return any(lo <= k <= hi for k in cuts.get(c, ()))

        # s before t on the same chain: the direct stretch is optimal
        if cs >= 0 and cs == ct:
            inner = self.chain_interior(cs)
            ps, pt = _pos(inner, s), _pos(inner, t)
            if ps < pt:
                between = inner[ps:pt + 1]
                blocked = [int(x) for x in between if int(x) in excl]
                if not blocked and cut_between(cs, ps, pt - 1):
                    raise Unreachable(f"a cut step lies on the only way from {ids[s]} to "
                                      f"{ids[t]}")
                if not blocked:
                    return NodePath(tuple(int(x) for x in between),
                                    float(self.prefix_cost[t] - self.prefix_cost[s]))
                raise Unreachable(
                    f"{ids[blocked[0]]} is excluded on the only way from {ids[s]} to {ids[t]}"
                )
        head: list[int] = [s]
        head_cost = 0.0
        a = s
        if cs >= 0:  # leave s along its chain
            inner = self.chain_interior(cs)
            rest = inner[_pos(inner, s) + 1:]
            blocked = [int(x) for x in rest if int(x) in excl]
            end = int(self.chain_dst[cs])
            if blocked or end in excl:
                where = ids[blocked[0]] if blocked else ids[end]
                raise Unreachable(f"{where} is excluded on the only way on from {ids[s]}")
            if cut_between(cs, _pos(inner, s), len(inner)):
                raise Unreachable(f"a cut step lies on the only way on from {ids[s]}")
            head = [s, *rest.tolist(), end]
            head_cost = float(self.suffix_cost[s])
            a = end
        tail: list[int] = [t]
        tail_cost = 0.0
        b = t
        if ct >= 0:  # reach t along its chain
            inner = self.chain_interior(ct)
            before = inner[:_pos(inner, t)]
            blocked = [int(x) for x in before if int(x) in excl]
            begin = int(self.chain_src[ct])
            if blocked or begin in excl:
                where = ids[blocked[0]] if blocked else ids[begin]
                raise Unreachable(f"{where} is excluded on the only way into {ids[t]}")
            if cut_between(ct, -1, _pos(inner, t) - 1):
                raise Unreachable(f"a cut step lies on the only way into {ids[t]}")
            tail = [begin, *before.tolist(), t]
            tail_cost = float(self.prefix_cost[t])
            b = begin
        if a == b:
            mid = [a]
            mid_cost = 0.0
        else:
            mid, mid_cost = self._search(a, b, excl, bad_chains, engine, two_sided)
        nodes = head[:-1] + self._expand(mid, bad_chains) + tail[1:]
        return NodePath(tuple(nodes), head_cost + mid_cost + tail_cost)

    def _search(self, a: int, b: int, excl: frozenset[int], bad: set[int],
                engine: Engine, two_sided: bool | None = None) -> tuple[list[int], float]:
        ids = self.graph.ids
        if engine == "scipy":
            if two_sided is None:
                two_sided = self.n_nodes >= BIDIRECTIONAL_MIN_NODES
            return self._scipy_bidirectional(a, b, excl, bad, one_sided=not two_sided)
        import networkx as nx

        h = self.nx
        weight: Any = "weight"
        if excl or bad:
            cc = self.chain_cost

            def weight(u: int, v: int, d: dict[str, Any]) -> float | None:
                if u in excl or v in excl:
                    return None
                for c in d["chains"]:
                    if c not in bad:
                        return float(cc[c])
                return None
        try:
            if engine == "astar":
                xy = self.graph.xy
                k = self.graph.heuristic_scale()
                bx, by = float(xy[b, 0]), float(xy[b, 1])

                def heur(u: int, _v: int) -> float:
                    return k * math.hypot(float(xy[u, 0]) - bx, float(xy[u, 1]) - by)

                path = nx.astar_path(h, a, b, heuristic=heur, weight=weight)
                return path, self._path_cost(path, bad)
            cost, path = nx.bidirectional_dijkstra(h, a, b, weight=weight)
            return path, float(cost)
        except nx.NetworkXNoPath:
            raise Unreachable(f"no path from {ids[a]} to {ids[b]}") from None

    def _scipy_bidirectional(self, a: int, b: int, excl: frozenset[int], bad: set[int],
                             one_sided: bool = False) -> tuple[list[int], float]:
        """Bidirectional Dijkstra with scipy: a forward search from ``a`` and a backward one
        from ``b`` (on the transposed matrix), both cut at radius ``r``; the best meeting edge
        ``u -> v`` gives ``D = df[u] + c(u, v) + db[v]``, exact whenever ``D <= 2 r`` (the path
        edge that crosses D / 2 has both ends within r). The first radius is 0.75 times the
        straight-line lower bound; a meeting above ``2 r`` gives an upper bound and one exact
        retry with ``r = D / 2``; no meeting doubles ``r``, then falls back to one unlimited
        search (which also proves unreachability). Each search explores about half the area a
        one-sided search would. ``one_sided``: go straight to the unlimited search (cheaper
        on small graphs, where the O(E) meeting scan and the second search dominate)."""
        from scipy.sparse.csgraph import dijkstra

        ids = self.graph.ids
        di = self.dense_index
        dn = self.dense_nodes
        if excl or bad:
            m = self.csr(np.fromiter(bad, dtype=np.int64) if bad else None, excl)
            mt = m.T.tocsr()
            rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
        else:
            m, mt, rows = self.csr(), self._csr_t(), self._csr_rows()
        ia, ib = int(di[a]), int(di[b])
        xy = self.graph.xy
        lower = self.graph.heuristic_scale() * math.hypot(float(xy[b, 0] - xy[a, 0]),
                                                          float(xy[b, 1] - xy[a, 1]))
        r = max(FIRST_RADIUS_FACTOR * lower, 1e-3)
        for attempt in range(3 if one_sided else 0, 4):
            if attempt == 3:  # unlimited one-sided search: exact, and proves unreachability
                dist, pred = dijkstra(m, directed=True, indices=ia, return_predecessors=True)
                if not math.isfinite(dist[ib]):
                    raise Unreachable(f"no path from {ids[a]} to {ids[b]}")
                path = [ib]
                while path[-1] != ia:
                    path.append(int(pred[path[-1]]))
                return [int(dn[k]) for k in reversed(path)], float(dist[ib])
            df, pf = dijkstra(m, directed=True, indices=ia, limit=r, return_predecessors=True)
            db, pb = dijkstra(mt, directed=True, indices=ib, limit=r, return_predecessors=True)
            tot = df[rows] + m.data + db[m.indices]
            j = int(np.argmin(tot)) if len(tot) else -1
            best = float(tot[j]) if j >= 0 else math.inf
            if math.isfinite(best) and best <= 2.0 * r * (1.0 + 1e-12):
                u, v = int(rows[j]), int(m.indices[j])
                fwd = [u]
                while fwd[-1] != ia:
                    fwd.append(int(pf[fwd[-1]]))
                bwd = [v]
                while bwd[-1] != ib:
                    bwd.append(int(pb[bwd[-1]]))
                return [int(dn[k]) for k in (*reversed(fwd), *bwd)], best
            r = best / 2.0 * (1.0 + 1e-9) if math.isfinite(best) else 2.0 * r
        raise AssertionError("unreachable")  # pragma: no cover

    def _csr_t(self):
        mt = self._lazy.get("csr_t")
        if mt is None:
            mt = self.csr().T.tocsr()
            self._lazy["csr_t"] = mt
        return mt

    def _csr_rows(self) -> np.ndarray:
        rows = self._lazy.get("csr_rows")
        if rows is None:
            m = self.csr()
            rows = np.repeat(np.arange(m.shape[0]), np.diff(m.indptr))
            self._lazy["csr_rows"] = rows
        return rows

    def _best_chain(self, u: int, v: int, bad: set[int]) -> int:
        for c in self.pair_chains[(u, v)]:
            if c not in bad:
                return c
        raise Unreachable(f"every chain {self.graph.ids[u]} -> {self.graph.ids[v]} is excluded")

    def _path_cost(self, path: list[int], bad: set[int]) -> float:
        return float(sum(self.chain_cost[self._best_chain(u, v, bad)]
                         for u, v in zip(path, path[1:], strict=False)))

    def _expand(self, path: list[int], bad: set[int]) -> list[int]:
        out = [path[0]]
        for u, v in zip(path, path[1:], strict=False):
            out.extend(self.chain_interior(self._best_chain(u, v, bad)).tolist())
            out.append(v)
        return out


def _morton(xy: np.ndarray, bits: int = 16) -> np.ndarray:
    """Z-order (Morton) codes of (K, 2) positions: nearby points get nearby codes, so the CSR
    rows of nearby decision nodes sit together in memory (fewer cache misses in big
    searches)."""
    if len(xy) == 0:
        return np.zeros(0, dtype=np.uint64)
    lo = xy.min(axis=0)
    span = np.maximum(xy.max(axis=0) - lo, 1e-9)
    q = ((xy - lo) / span * (2**bits - 1)).astype(np.uint64)
    code = np.zeros(len(xy), dtype=np.uint64)
    for b in range(bits):
        bit = np.uint64(1) << np.uint64(b)
        code |= ((q[:, 0] & bit) << np.uint64(b)) | ((q[:, 1] & bit) << np.uint64(b + 1))
    return code


def _pos(inner: np.ndarray, node: int) -> int:
    return int(np.flatnonzero(inner == node)[0])


def contracted(g: LaneGraph) -> ContractedGraph:
    """``g`` with chains of single-in/single-out nodes collapsed, built once and cached on
    ``g`` (:meth:`LaneGraph.cached`)."""
    return g.cached("contracted", lambda: ContractedGraph.build(g))
