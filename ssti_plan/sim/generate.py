"""Seeded scenario generation on the real maps (issue 16).

``generate(seed)`` draws a map, a kind and a short local episode (a route of 120-700 m, a
minute or two of simulated time): a random start waypoint and goal checkpoint, then traffic
by kind - one blocked lane, a closure across every lane of a segment (the DARPA road block),
a barrier just after an exit or just before the goal checkpoint, a parked car, a slow mover,
a car that stops and goes, oncoming traffic, a speeder from behind. The same seed gives the
same scenario document (a plain scenario file: ``ssti-plan run`` runs it alone) and, the
simulator being deterministic, the same run.json.

Blockages are placed by ``ssti_plan.sim.reachability.place_blocks``, and a blocked scenario's
expected outcome is ``reference_reachable``'s answer there; the maps are those of
``ssti_plan.sim.maps``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rndf import network_geometry
from ssti_plan.sim.maps import MAPS, available_maps, map_source
from ssti_plan.sim.reachability import Block, place_blocks, reference_route_m

KINDS: tuple[str, ...] = ("mission", "lane_block", "closure", "exit_block",
                          "checkpoint_block", "parked", "slow_mover", "stop_and_go",
                          "oncoming", "speeder", "surprise")
BLOCKING_KINDS = frozenset({"lane_block", "closure", "exit_block", "checkpoint_block", "parked",
                            "surprise"})

#: the surprise kind's debris appears this far beyond the distance an emergency stop at the
#: lane's speed limit needs (8 m/s^2 after 0.3 s, plus the car's front): 0 - 15 m [m]
SURPRISE_SLACK_M = (0.0, 15.0)


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Generated:
    """One generated scenario: its seed, map name, kind, the scenario document (a dict that
    ``yaml.safe_dump`` writes as a scenario file) and, for a blocking kind, the outcome the
    independent reachability answer expects (None for the others: ``completed``)."""

    seed: int
    map: str
    kind: str
    doc: dict[str, Any]
    expect: str

    @property
    def name(self) -> str:
        return str(self.doc["name"])


@dataclass(frozen=True)
class _MapContext:
    net: Any
    routes: Any
    paths: Any
    width_m: float
    checkpoints: tuple[int, ...]
    lane_wps: tuple[Any, ...]  # lane waypoints that are not the last of their lane
    cp_xy: dict[int, tuple[float, float]]  # checkpoint -> position [m]


@functools.lru_cache(maxsize=8)
def _context(spec: str) -> _MapContext:
    from ssti_plan.config import adapters, default_config
    from ssti_plan.drive_plan import DrivePlanner
    from ssti_plan.routing import RoutePlanner
    from ssti_plan.sim.simulator import load_map

    src = map_source(spec)
    if src is None:
        raise FileNotFoundError(f"map {spec}: ../shared absent (set SSTI_SHARED_DATA)")
    cfg = default_config()
    net = load_map(src)
    routes = RoutePlanner(net, adapters.routing_params(cfg))
    paths = DrivePlanner(net, None, adapters.vehicle_params(cfg),
                         default_lane_width_m=cfg.map.default_lane_width_m)
    cps = tuple(sorted(c.checkpoint_id for c in net.checkpoints()))
    # a lane's first waypoint that no exit leads to is a dead end's: the car's rear overhang
    # would stand beyond the road there (Stanford 5.2.1, 6.2.1: 1.9 m2 off it at t = 0)
    entered = {e.to_id for e in net.exits()}
    wps = tuple(w.id for la in net.lanes() if len(la.waypoints) >= 2
                for k, w in enumerate(la.waypoints[:-1]) if k > 0 or w.id in entered)
    xy = {c: (net.waypoint(net.checkpoint(c)).x_m, net.waypoint(net.checkpoint(c)).y_m)
          for c in cps}
    return _MapContext(net, routes, paths, cfg.map.default_lane_width_m, cps, wps, xy)


class GenerateError(RuntimeError):
    """No valid episode found for a seed (names the seed, map and kind)."""


def generate(seed: int, maps: Sequence[str] | None = None,
             kinds: Sequence[str] | None = None, tries: int = 40) -> Generated:
    """The scenario of ``seed`` (see the module docstring). ``maps`` / ``kinds`` restrict the
    draw (default: every available map, every kind)."""
    rng = np.random.default_rng([seed, 16])
    names = available_maps(maps)
    if not names:
        raise GenerateError(f"seed {seed}: none of the maps "
                            f"{list(MAPS) if maps is None else list(maps)} is available")
    mname = names[int(rng.integers(len(names)))]
    kind_list = list(kinds or KINDS)
    unknown = [k for k in kind_list if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown scenario kind(s) {unknown}; known: {', '.join(KINDS)}")
    kind = kind_list[int(rng.integers(len(kind_list)))]
    order = [mname] + [m for m in names if m != mname]
    for mname in order:  # a map without the kind's kind of road: the next one
        ctx = _context(MAPS[mname])
        starts = _starts(ctx, kind)
        if starts:
            break
    else:
        raise GenerateError(f"seed {seed}: no map of {names} has a road for {kind}")
    for _ in range(tries):
        ep = _episode(ctx, rng, starts)
        if ep is None:
            continue
        start, cp, route, plan = ep
        traffic = _traffic(kind, ctx, rng, route, plan, start, cp, f"g{seed}")
        if traffic is None:
            continue
        expect = "completed"
        length = plan.length_m
        if kind in BLOCKING_KINDS:
            lanes = _route_lanes(route, ctx.net)
            way = reference_route_m(start, (cp,), traffic, ctx.net, ctx.width_m, lanes)
            seen = _discovery_start(plan, traffic)
            if way is not None and seen is not None and seen != start \
                    and reference_route_m(seen, (cp,), traffic, ctx.net, ctx.width_m,
                                          lanes) is None:
                # the way around leaves the route before the car can see the blockage: from
                # where it does (DISCOVERY_M before it, with the CIM's back-up room) there is
                # none (a block on a one-way one-lane street: the car in it, no turn, no
                # lane beside; the reference from the start went round the block)
                way = None
            expect = "completed" if way is not None else "unreachable"
            if way is not None and way > DETOUR_FACTOR * length:
                # the way around is a drive of its own (UCFE: 4.9 km around a 280 m
                # episode), not the local episode of a minute or two the campaign is made of
                continue
        doc: dict[str, Any] = {
            "name": f"gen-{seed}-{mname}-{kind}",
            "description": f"generated (ssti_plan.sim.generate, seed {seed}): {kind} on "
                           f"{mname}, {length:.0f} m from {start} to checkpoint {cp}; "
                           f"expected {expect}",
            "map": map_source(MAPS[mname]),
            "mission": [int(cp)],
            "start": {"waypoint": start},
            "end": {"time_limit_s": _time_limit_s(kind, length, _lead_speed_mps(traffic))},
            "seed": int(seed),
        }
        if traffic:
            doc["traffic"] = traffic
        return Generated(seed, mname, kind, doc, expect)
    raise GenerateError(f"seed {seed}: no valid {kind} episode on {mname} in {tries} tries")


#: the car is taken to see a blockage, and to be committed to its route, this far before it
#: along the route (the CIM stops 8-10 m short and may back up 15 m; an exit further back
#: is behind it): the reference's way around is looked for from the route's last waypoint
#: at least this far before the first blockage [m]
DISCOVERY_M = 25.0


def _discovery_start(plan: Any, traffic: Sequence[dict[str, Any]]) -> str | None:
    """The route waypoint from which the car can still take the reference's way around
    the blockages (see ``DISCOVERY_M``); None when the plan has no static box on it."""
    run = plan.runs[0]
    path = run.path
    proj = [path.project(t["x_m"], t["y_m"]) for t in traffic
            if t.get("kind") == "static" and "x_m" in t]
    stations = [pr.s_m for pr in proj if abs(pr.lateral_m) < 6.0]
    if not stations:
        return None
    limit = min(stations) - DISCOVERY_M
    best = None
    for wid, s in run.nodes:
        if s <= limit and wid.b != 0:
            best = str(wid)
    return best


#: a blocking episode is generated only when the reference's way around the blockage is at
#: most this many times the route (the time limit allows three times the route)
DETOUR_FACTOR = 2.5


def _time_limit_s(kind: str, length_m: float, lead_mps: float | None = None) -> float:
    """The episode's time limit [s]: the route at 2.5 m/s plus 80 s (90-300 s); a blocking
    kind has room for the wait, the turnaround and a detour three times the route (at most
    600 s); behind a slow car that cannot be passed, the route at 80 % of its speed plus
    80 s (at most 600 s: a car at 1.8 m/s kept the ego behind it past a 300 s limit)."""
    if kind in BLOCKING_KINDS:
        return float(round(min(max(150.0, 3.0 * length_m / 2.5 + 120.0), 600.0)))
    base = min(max(90.0, length_m / 2.5 + 80.0), 300.0)
    if lead_mps is not None and lead_mps > 0.0:
        base = max(base, min(length_m / (0.8 * lead_mps) + 80.0, 600.0))
    return float(round(base))


def _lead_speed_mps(traffic: Sequence[dict[str, Any]]) -> float | None:
    """The slowest constant speed of a mover ahead (the slow_mover kind's), None otherwise."""
    speeds = [float(t["speed"][0]["v_mps"]) for t in traffic
              if t.get("kind") == "mover" and len(t.get("speed", ())) == 1
              and str(t.get("id", "")).endswith("_m")]
    return min(speeds) if speeds else None


def _route_lanes(route: Any, net: Any) -> frozenset[Any]:
    from rndf import LaneId

    return frozenset(LaneId(n.a, n.b) for leg in route.legs for n in leg.nodes
                     if net.has_lane(LaneId(n.a, n.b)))


def _starts(ctx: _MapContext, kind: str) -> tuple[Any, ...]:
    """Start waypoints that suit the kind: beside a same-direction lane for a speeder and a
    surprise, on a two-way road for oncoming traffic, anywhere else."""
    if kind not in ("speeder", "oncoming", "surprise"):
        return ctx.lane_wps
    geo = network_geometry(ctx.net, ctx.width_m)
    from rndf import LaneId

    def fits(w: Any) -> bool:
        nb = geo.neighbors(LaneId(w.a, w.b))
        return bool(nb.same_direction if kind in ("speeder", "surprise") else nb.opposing)

    return tuple(w for w in ctx.lane_wps if fits(w))


def _episode(ctx: _MapContext, rng: np.random.Generator, starts: Sequence[Any]
             ) -> tuple[str, int, Any, Any] | None:
    """A start waypoint and a goal checkpoint 120-700 m of driving apart (None: try again)."""
    from ssti_plan.routing import NoRoute

    if not starts or not ctx.checkpoints:
        return None
    start = starts[int(rng.integers(len(starts)))]
    w0 = ctx.net.waypoint(start)
    near = [c for c in ctx.checkpoints
            if 60.0 <= math.hypot(*(np.subtract(ctx.cp_xy[c], (w0.x_m, w0.y_m)))) <= 500.0]
    if not near:
        return None
    cp = near[int(rng.integers(len(near)))]
    if ctx.net.checkpoint(cp) == start:
        return None
    try:
        route = ctx.routes.mission([cp], start=start)
        plan = ctx.paths.plan(route)
    except (NoRoute, ValueError, KeyError):
        return None
    except Exception:  # a drive plan the map's geometry does not allow (PlanError)
        return None
    if not 120.0 <= plan.length_m <= 700.0 or len(plan.runs) != 1:
        return None
    return str(start), int(cp), route, plan


def _along(plan: Any, s_m: float) -> tuple[float, float, float]:
    path = plan.runs[0].path
    x, y, yaw, _ = path.sample(float(np.clip(s_m, 0.0, path.length_m)))
    return float(x), float(y), float(yaw)


def _lane_at(ctx: _MapContext, x: float, y: float, yaw: float) -> tuple[Any, str, float] | None:
    """The lane under a point of the route heading its way: (lane id, the waypoint at or
    before the point, offset from it along the lane [m])."""
    try:
        loc = ctx.routes.locator.locate(x, y, yaw)
    except Exception:
        return None
    if abs(loc.lateral_m) > 1.0:
        return None  # in an intersection or a zone
    path, s_prev = ctx.paths.waypoint_station(loc.prev_id)
    return loc.lane, str(loc.prev_id), float(path.project(x, y).s_m - s_prev)


def _route_waypoints(route: Any) -> list[str]:
    return [str(n) for leg in route.legs for n in leg.nodes if n.b != 0]


def _traffic(kind: str, ctx: _MapContext, rng: np.random.Generator, route: Any, plan: Any,
             start: str, cp: int, prefix: str) -> list[dict[str, Any]] | None:
    """The kind's traffic for the episode (None: the episode does not suit the kind)."""
    length = plan.length_m
    if kind == "mission":
        return []
    if kind in ("lane_block", "closure", "parked", "surprise"):
        s = rng.uniform(45.0, max(50.0, min(0.6 * length, 250.0)))
        here = _lane_at(ctx, *_along(plan, s))
        if here is None:
            return None
        _, wp, off = here
        if kind == "surprise":
            # debris (1.0 x 1.5 m) in the lane that is seen only once the car comes within
            # reach of an emergency stop: the planner's braking cannot make it, the safety
            # monitor's can (a mover's load, a box off a truck, behind an occlusion). Only
            # where a same-direction lane goes on beside it: the reference's way around is
            # planned from the start, which a car that sees the debris 15 m ahead on a
            # one-lane road cannot take any more (seed 9005, DARPA 7.1)
            from rndf import LaneId

            lane_id = LaneId(*map(int, wp.split(".")[:2]))
            if not network_geometry(ctx.net, ctx.width_m).neighbors(lane_id).same_direction:
                return None
            v = ctx.paths.speed_limit(int(wp.split(".")[0]))
            need = v * v / (2.0 * 8.0) + 0.3 * v + 3.8 + 2.0
            debris = place_blocks([Block(wp, off, "lane", 3.0, length_m=1.0, width_m=1.5)],
                                  rng, ctx.paths, ctx.net, ctx.width_m, prefix)
            for d in debris:
                d["appear_within_m"] = round(need + float(rng.uniform(*SURPRISE_SLACK_M)), 2)
            return debris
        if kind == "parked":
            w = ctx.net.lane(".".join(wp.split(".")[:2])).width_m or ctx.width_m
            block = Block(wp, off, "lane", 3.0, lateral_m=-(0.5 * w - 1.1), length_m=4.5,
                          width_m=1.8)
        elif kind == "lane_block":
            block = Block(wp, off, "lane", 3.0, length_m=1.0, width_m=3.0)
        else:
            block = Block(wp, off, "closure", 3.0)
        return place_blocks([block], rng, ctx.paths, ctx.net, ctx.width_m, prefix)
    if kind == "exit_block":
        marks = [m for m in plan.runs[0].marks if m.kind == "turn" and m.end_s_m > 30.0]
        if not marks:
            return None
        m = marks[int(rng.integers(len(marks)))]
        here = _lane_at(ctx, *_along(plan, m.end_s_m + rng.uniform(4.0, 12.0)))
        if here is None:
            return None
        return place_blocks([Block(here[1], here[2], "lane", 1.0, width_m=3.0)], rng,
                            ctx.paths, ctx.net, ctx.width_m, prefix)
    if kind == "checkpoint_block":
        here = _lane_at(ctx, *_along(plan, length - rng.uniform(8.0, 20.0)))
        if here is None or length < 60.0:
            return None
        return place_blocks([Block(here[1], here[2], "closure", 1.0)], rng, ctx.paths,
                            ctx.net, ctx.width_m, prefix)
    wps = _route_waypoints(route)
    if kind in ("slow_mover", "stop_and_go"):
        if len(wps) < 4:
            return None
        j = int(rng.integers(1, max(2, len(wps) // 3)))
        if kind == "slow_mover":
            speed = [{"t_s": 0.0, "v_mps": round(float(rng.uniform(1.5, 4.0)), 2)}]
        else:
            v = round(float(rng.uniform(4.0, 7.0)), 2)
            t1 = round(float(rng.uniform(8.0, 20.0)), 1)
            speed = [{"t_s": 0.0, "v_mps": v}, {"t_s": t1, "v_mps": v},
                     {"t_s": t1 + 3.0, "v_mps": 0.0}, {"t_s": t1 + 13.0, "v_mps": 0.0},
                     {"t_s": t1 + 16.0, "v_mps": v}]
        return [{"kind": "mover", "id": f"{prefix}_m", "start": wps[j],
                 "start_offset_m": round(float(rng.uniform(0.0, 10.0)), 2),
                 "via": [wps[-1]], "speed": speed, "at_end": "leave"}]
    if kind == "oncoming":
        return _oncoming(ctx, rng, route, prefix)
    if kind == "speeder":
        return _speeder(ctx, rng, start, route, prefix)
    raise ValueError(f"unknown scenario kind {kind!r}")


def _oncoming(ctx: _MapContext, rng: np.random.Generator, route: Any, prefix: str
              ) -> list[dict[str, Any]] | None:
    """A car in an opposing lane of a route segment, driving toward the ego."""
    geo = network_geometry(ctx.net, ctx.width_m)
    lanes = sorted(_route_lanes(route, ctx.net))
    # (not a lane the route itself drives: after a U-turn the route's later lane is the
    # opposing lane of its first one, and a car there comes from behind the ego in its own
    # lane, a non-reacting car that rear-ends it: campaign seed 3161)
    opts = [o for la in lanes for o in geo.neighbors(la).opposing
            if o not in lanes and _passable(ctx, la, o)]
    if not opts:
        return None
    opp = opts[int(rng.integers(len(opts)))]
    wps = ctx.net.lane(str(opp)).waypoints
    if len(wps) < 2:
        return None
    v = round(float(rng.uniform(5.0, 10.0)), 2)
    return [{"kind": "mover", "id": f"{prefix}_o", "start": str(wps[0].id),
             "via": [str(wps[-1].id)], "speed": [{"t_s": 0.0, "v_mps": v}], "at_end": "leave"}]


#: an oncoming car passes the ego when their lanes' centrelines are this far apart [m]
#: (half of each car, 1.9 m and 1.8 m wide, and the 0.3 m safety margin between them;
#: Victorville's narrow two-way roads are 2.2-2.6 m apart)
PASS_APART_M = 2.2


def _passable(ctx: _MapContext, lane: Any, opposing: Any) -> bool:
    """Whether a car driving the whole of lane ``opposing`` passes beside lane ``lane``: its
    path stays ``PASS_APART_M`` from ``lane``'s everywhere (UT Austin's 4.1 and 4.2 share
    one centreline near their ends: an oncoming car there is head-on traffic in the ego's
    lane, which a scripted car that never reacts drives into)."""
    import shapely

    try:
        a = ctx.paths.lane_path(lane)[0]
        b = ctx.paths.lane_path(opposing)[0]
    except (KeyError, ValueError):
        return False
    line = shapely.LineString(np.column_stack([a.x_m, a.y_m]))
    d = shapely.distance(shapely.points(np.column_stack([b.x_m, b.y_m])), line)
    return bool(np.min(d) >= PASS_APART_M)


def _speeder(ctx: _MapContext, rng: np.random.Generator, start: str, route: Any, prefix: str
             ) -> list[dict[str, Any]] | None:
    """A fast car coming up from behind in a same-direction lane beside the ego's (scripted
    traffic does not brake, so one in the ego's own lane would only test who is rear-ended):
    the gap acceptance of the route's lane changes and passes. None when the start lane has
    no same-direction neighbour."""
    from rndf import LaneId

    geo = network_geometry(ctx.net, ctx.width_m)
    lane = LaneId(*map(int, start.split(".")[:2]))
    side = [o for o in geo.neighbors(lane).same_direction if ctx.net.has_lane(o)]
    if not side:
        return None
    other = side[int(rng.integers(len(side)))]
    me = ctx.net.waypoint(start)
    wps = ctx.net.lane(str(other)).waypoints
    if len(wps) < 2:
        return None
    # the neighbour's waypoint nearest the ego's start, then one or two back
    k = min(range(len(wps)), key=lambda i: math.hypot(wps[i].x_m - me.x_m, wps[i].y_m - me.y_m))
    back = max(k - int(rng.integers(1, 3)), 0)
    v = round(float(rng.uniform(11.0, 15.0)), 2)
    return [{"kind": "mover", "id": f"{prefix}_s", "start": str(wps[back].id),
             "via": [str(wps[-1].id)], "speed": [{"t_s": 0.0, "v_mps": v}], "at_end": "leave"}]
