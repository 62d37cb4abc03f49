"""Blockages placed as map-frame boxes, and the independent reachability answer the blockage
cases are judged against.

``place_blocks`` puts each blockage at an offset along a lane from a waypoint, moved by the
seed; a closure covers every lane of the segment abreast the point. ``reference_reachable``
answers "can the mission be completed around these blockages?" from the raw RNDF with
networkx, without the planner's routing: the expected outcome of a blocked scenario
(``completed`` or ``unreachable``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from rndf import network_geometry
from ssti_plan.cim import CimParams


@dataclass(frozen=True)
class Block:
    """One blockage: ``kind`` "closure" (a barrier across every lane of the segment abreast
    the point) or "lane" (one barrier in the lane); at ``offset_m`` along the lane from
    waypoint ``at`` (the seed adds up to +-``jitter_m``); ``lateral_m`` left of the lane centre
    (lane blocks only); ``length_m`` along the lane; ``width_m`` across it (default: the lane's
    width + 0.3 m for a closure, 3.0 m for a lane block)."""

    at: str
    offset_m: float
    kind: Literal["closure", "lane"] = "closure"
    jitter_m: float = 5.0
    lateral_m: float = 0.0
    length_m: float = 1.0
    width_m: float | None = None


def _barrier(bid: str, x: float, y: float, yaw: float, length: float, width: float
             ) -> dict[str, Any]:
    return {"kind": "static", "id": bid, "x_m": round(x, 3), "y_m": round(y, 3),
            "yaw_rad": round(yaw, 5), "length_m": round(length, 3), "width_m": round(width, 3)}


def place_blocks(blocks: Sequence[Block], rng: np.random.Generator, paths: Any, net: Any,
                 default_width_m: float, prefix: str) -> list[dict[str, Any]]:
    """The blockages as scenario ``traffic`` entries (map-frame boxes, ids ``{prefix}_b{k}``
    and, for a closure, ``_{lane}`` per lane). ValueError naming a bad waypoint."""
    from rndf import SegmentId, WaypointId

    geo = network_geometry(net, default_width_m)
    out: list[dict[str, Any]] = []
    for k, b in enumerate(blocks):
        wid = WaypointId.parse(b.at)
        try:
            path, s0 = paths.waypoint_station(wid)
        except Exception as exc:
            raise ValueError(f"{prefix}: block {k} at {b.at}: not a lane waypoint") from exc
        s = float(np.clip(s0 + b.offset_m + rng.uniform(-b.jitter_m, b.jitter_m),
                          0.5, path.length_m - 0.5))
        x, y, yaw, _ = path.sample(s)
        if b.kind == "lane":
            lat = b.lateral_m + rng.uniform(-0.3, 0.3)
            nx, ny = -math.sin(yaw), math.cos(yaw)
            out.append(_barrier(f"{prefix}_b{k}", x + lat * nx, y + lat * ny, yaw,
                                b.length_m, b.width_m or 3.0))
            continue
        for lane in net.segment(SegmentId(wid.a)).lanes:
            lp, _ = paths.lane_path(lane.id)
            lx, ly, lyaw, _ = lp.sample(lp.project(x, y).s_m)
            if math.hypot(lx - x, ly - y) > 30.0:  # not abreast (another part of the road)
                continue
            w = min(b.width_m or geo.lane(lane.id).width_m + 0.3, 5.0)
            out.append(_barrier(f"{prefix}_b{k}_{lane.id}", lx, ly, lyaw, b.length_m, w))
    return out


#: a lane change lands on a lane at most this many lane widths beside (Victorville 2.1's end
#: lies 13 m from the start of 2.2, its same-direction neighbour where the loop began: the
#: reference changed lanes across that, campaign seed 3138)
ADJACENT_WIDTHS = 2.5


def reference_reachable(start: str, mission: Sequence[int], traffic: Sequence[dict[str, Any]],
                        net: Any, default_width_m: float,
                        route_lanes: frozenset[Any] = frozenset(),
                        car_diagonal_m: float = math.hypot(4.8, 1.9) + 0.5) -> bool:
    """An independent answer to "can the mission be completed around these blockages?",
    from the raw RNDF (networkx, none of the planner's routing): waypoints joined along lanes,
    by exits (not one whose straight line passes within 1.3 m of a barrier), by lane changes
    to same-direction neighbours (a change takes 12 m and lands where the other lane lies
    within ``ADJACENT_WIDTHS`` lane widths), and through zones (every perimeter point and spot of a zone joined to every other); each lane is cut
    where a static box stands on it; a turnaround is an edge from the waypoint before a cut
    on a lane of the first route (``route_lanes``: where the car meets the blockage) to the
    next waypoint of an opposing lane of the same segment abreast the barrier, where the road
    (kerb to kerb) is at least ``car_diagonal_m`` wide (default: the default car's diagonal
    and 0.25 m each side; no turn fits a narrower road). True when every checkpoint can be
    reached in order from ``start``."""
    g = _reference_graph(traffic, net, default_width_m, route_lanes, car_diagonal_m)
    return _reference_length_m(g, net, start, mission) is not None


def _reference_graph(traffic: Sequence[dict[str, Any]], net: Any, default_width_m: float,
                     route_lanes: frozenset[Any] = frozenset(),
                     car_diagonal_m: float = math.hypot(4.8, 1.9) + 0.5) -> Any:
    """``reference_reachable``'s graph (see there)."""
    import networkx as nx
    from shapely.geometry import LineString, Point

    geo = network_geometry(net, default_width_m)
    g = nx.DiGraph()
    lanes = [la for la in net.lanes() if len(la.waypoints) >= 2]
    lines = {la.id: LineString(geo.centerline(la.id)) for la in lanes}
    ids = {la.id: [str(w.id) for w in la.waypoints] for la in lanes}
    cut: dict[Any, list[float]] = {}  # lane -> stations of the barriers on it
    turns: list[tuple[str, str]] = []
    boxes = [_box_polygon(t) for t in traffic if t.get("kind") == "static" and "x_m" in t]
    for t in traffic:
        if t.get("kind") != "static" or "x_m" not in t:
            continue
        pt = Point(t["x_m"], t["y_m"])
        half = max(t["length_m"], t["width_m"]) / 2
        for la in lanes:
            line = lines[la.id]
            if line.distance(pt) > geo.lane(la.id).width_m / 2 + half * 0.5:
                continue
            s_b = line.project(pt)
            cut.setdefault(la.id, []).append(s_b)
            st = geo.lane(la.id).stations_m
            k = int(np.clip(np.searchsorted(st, s_b) - 1, 0, len(st) - 2))
            nb = geo.neighbors(la.id)
            for opp in nb.opposing if la.id in route_lanes else ():
                o_line = lines.get(opp)
                if o_line is None or o_line.distance(pt) > 15.0:
                    continue
                # the car must fit across the road: kerb to kerb at least its diagonal (the
                # lanes' distance where the barrier stands, not their mean offset)
                here = line.interpolate(s_b)
                road_w = (o_line.distance(here) + 0.5 * geo.lane(la.id).width_m
                          + 0.5 * geo.lane(opp).width_m)
                if road_w < car_diagonal_m:
                    continue
                o_st = geo.lane(opp).stations_m
                j = int(np.searchsorted(o_st, o_line.project(pt)))
                if j < len(o_st):
                    turns.append((ids[la.id][k], ids[opp][j]))

    def free(lane: Any, s0: float, s1: float) -> bool:
        return not any(s0 - 0.5 <= b <= s1 + 0.5 for b in cut.get(lane, ()))

    change_m = CimParams().min_lane_change_m  # the shortest lane change (the one model)
    for la in lanes:
        wp = ids[la.id]
        st = geo.lane(la.id).stations_m
        g.add_nodes_from(wp)
        for k in range(len(wp) - 1):
            if free(la.id, st[k], st[k + 1]):
                g.add_edge(wp[k], wp[k + 1])
        for e in la.exits:
            if not _through(net, e.from_id, e.to_id, boxes):
                g.add_edge(str(e.from_id), str(e.to_id))
        for other in geo.neighbors(la.id).same_direction:
            if other not in lines:
                continue
            o_line, o_st = lines[other], geo.lane(other).stations_m
            for k in range(len(wp)):
                # a change may start anywhere along the piece after waypoint k (every 3 m),
                # takes change_m, and joins the other lane at its next waypoint after landing
                stop = st[k + 1] if k + 1 < len(wp) else st[k]
                for s0 in np.arange(st[k], stop + 1e-9, 3.0):
                    s_end = min(s0 + change_m, st[-1])
                    if not free(la.id, st[k], s_end):
                        break  # a barrier ahead on this lane: later starts are cut too
                    land = lines[la.id].interpolate(s_end)
                    if o_line.distance(land) > ADJACENT_WIDTHS * geo.lane(la.id).width_m:
                        continue  # the other lane is not beside here (a loop's far side)
                    s_o = o_line.project(land)
                    j = int(np.searchsorted(o_st, s_o))
                    if j < len(o_st) and free(other, s_o, o_st[j]):
                        g.add_edge(wp[k], ids[other][j])
    g.add_edges_from(turns)
    for z in net.zones:
        pts = [str(p.id) for p in z.perimeter.points] + [
            str(w.id) for sp in z.spots for w in sp.waypoints]
        g.add_edges_from((a, b) for a in pts for b in pts if a != b)
        for e in z.perimeter.exits:
            g.add_edge(str(e.from_id), str(e.to_id))
    return g


def reference_route_m(start: str, mission: Sequence[int], traffic: Sequence[dict[str, Any]],
                      net: Any, default_width_m: float,
                      route_lanes: frozenset[Any] = frozenset()) -> float | None:
    """The length of the reference's way through the mission around the blockages [m]
    (``reference_reachable``'s graph, edges weighted by the straight distance between their
    points; None when there is none): how long a detour the car has to drive."""
    return _reference_length_m(_reference_graph(traffic, net, default_width_m, route_lanes),
                               net, start, mission)


def _reference_length_m(g: Any, net: Any, start: str, mission: Sequence[int]) -> float | None:
    import networkx as nx

    from rndf import WaypointId

    def dist(a: str, b: str, _: Any) -> float:
        pa, pb = net.waypoint(WaypointId.parse(a)), net.waypoint(WaypointId.parse(b))
        return math.hypot(pa.x_m - pb.x_m, pa.y_m - pb.y_m)

    here, total = start, 0.0
    for cp in mission:
        goal = str(net.checkpoint(cp))
        if here != goal:
            if not (g.has_node(here) and g.has_node(goal)):
                return None
            try:
                total += nx.shortest_path_length(g, here, goal, weight=dist)
            except nx.NetworkXNoPath:
                return None
        here = goal
    return total


def _box_polygon(t: dict[str, Any]) -> Any:
    from shapely.geometry import Polygon

    c, s = math.cos(t.get("yaw_rad", 0.0)), math.sin(t.get("yaw_rad", 0.0))
    hl, hw = 0.5 * t["length_m"], 0.5 * t["width_m"]
    return Polygon([(t["x_m"] + c * a - s * b, t["y_m"] + s * a + c * b)
                    for a, b in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))])


def _through(net: Any, u: Any, v: Any, boxes: Sequence[Any], clearance_m: float = 1.3
             ) -> bool:
    """Whether an exit's straight line passes within ``clearance_m`` (half the car and a
    margin) of a barrier (a closure standing in the intersection also blocks its turns)."""
    if not boxes:
        return False
    from shapely.geometry import LineString

    a, b = net.waypoint(u), net.waypoint(v)
    line = LineString([(a.x_m, a.y_m), (b.x_m, b.y_m)])
    return any(line.distance(p) < clearance_m for p in boxes)
