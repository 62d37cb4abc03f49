"""Seeded degenerate-but-valid generated maps (:data:`GENERATORS`): the RNDF and MDF writers
of the generator and one builder per kind."""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from benchmarks.fuzz.inputs import FuzzInput

# ---- generated degenerate-but-valid maps ----------------------------------------------------
M_PER_DEG = 111_320.0


@dataclass
class _Lane:
    pts: list[tuple[float, float]]  # local metres
    ids: list[int] | None = None  # waypoint numbers (default 1..n)
    width_ft: str | None = "12"
    checkpoints: list[tuple[int, int]] = field(default_factory=list)  # (waypoint k, number)
    stops: list[int] = field(default_factory=list)
    exits: list[tuple[int, str]] = field(default_factory=list)  # (waypoint k, to id)


@dataclass
class _Zone:
    perimeter: list[tuple[float, float]]
    exits: list[tuple[int, str]] = field(default_factory=list)
    spots: list[tuple[list[tuple[float, float]], list[tuple[int, int]]]] = field(
        default_factory=list)  # (two points, checkpoints)


class _Geo:
    def __init__(self, rng: random.Random) -> None:
        self.lat0 = rng.uniform(-60.0, 60.0)
        self.lon0 = rng.uniform(-170.0, 170.0)

    def ll(self, x: float, y: float) -> tuple[str, str]:
        lat = self.lat0 + y / M_PER_DEG
        lon = self.lon0 + x / (M_PER_DEG * math.cos(math.radians(self.lat0)))
        return f"{lat:.7f}", f"{lon:.7f}"


def rndf_text(geo: _Geo, segments: list[list[_Lane]], zones: list[_Zone] | None = None,
              name: str = "fuzz") -> str:
    zones = zones or []
    out = [f"RNDF_name\t{name}", f"num_segments\t{len(segments)}", f"num_zones\t{len(zones)}",
           "format_version\t1.0", "creation_date\t01-Jan-07"]
    for s, lanes in enumerate(segments, 1):
        out += [f"segment\t{s}", f"num_lanes\t{len(lanes)}", f"segment_name\tseg{s}"]
        for ln_no, lane in enumerate(lanes, 1):
            ids = lane.ids or list(range(1, len(lane.pts) + 1))
            out += [f"lane\t{s}.{ln_no}", f"num_waypoints\t{len(lane.pts)}"]
            if lane.width_ft is not None:
                out.append(f"lane_width\t{lane.width_ft}")
            out += [f"checkpoint\t{s}.{ln_no}.{k}\t{c}" for k, c in lane.checkpoints]
            out += [f"stop\t{s}.{ln_no}.{k}" for k in lane.stops]
            out += [f"exit\t{s}.{ln_no}.{k}\t{to}" for k, to in lane.exits]
            for k, (x, y) in zip(ids, lane.pts, strict=True):
                lat, lon = geo.ll(x, y)
                out.append(f"{s}.{ln_no}.{k}\t{lat}\t{lon}")
            out.append("end_lane")
        out.append("end_segment")
    for z, zone in enumerate(zones, len(segments) + 1):
        out += [f"zone\t{z}", f"num_spots\t{len(zone.spots)}", f"zone_name\tzone{z}",
                f"perimeter\t{z}.0", f"num_perimeterpoints\t{len(zone.perimeter)}"]
        out += [f"exit\t{z}.0.{k}\t{to}" for k, to in zone.exits]
        for k, (x, y) in enumerate(zone.perimeter, 1):
            lat, lon = geo.ll(x, y)
            out.append(f"{z}.0.{k}\t{lat}\t{lon}")
        out.append("end_perimeter")
        for sp, (pts, cps) in enumerate(zone.spots, 1):
            out += [f"spot\t{z}.{sp}", f"num_waypoints\t{len(pts)}", "spot_width\t12"]
            out += [f"checkpoint\t{z}.{sp}.{k}\t{c}" for k, c in cps]
            for k, (x, y) in enumerate(pts, 1):
                lat, lon = geo.ll(x, y)
                out.append(f"{z}.{sp}.{k}\t{lat}\t{lon}")
            out.append("end_spot")
        out.append("end_zone")
    out.append("end_file")
    return "\n".join(out) + "\n"


def mdf_text(checkpoints: Iterable[int | str], limits: Iterable[tuple[int, str, str]],
             rndf_name: str = "fuzz") -> str:
    cps = list(checkpoints)
    lims = list(limits)
    out = ["MDF_name\tfuzz_mission", f"RNDF\t{rndf_name}", "format_version\t1.0",
           "creation_date\t01-Jan-07", "checkpoints", f"num_checkpoints\t{len(cps)}"]
    out += [str(c) for c in cps]
    out += ["end_checkpoints", "speed_limits", f"num_speed_limits\t{len(lims)}"]
    out += [f"{i}\t{lo}\t{hi}" for i, lo, hi in lims]
    out += ["end_speed_limits", "end_file"]
    return "\n".join(out) + "\n"


def _line(rng: random.Random, n: int, step: float, x0: float = 0.0, y0: float = 0.0,
          heading: float | None = None, wiggle: float = 0.0) -> list[tuple[float, float]]:
    h = rng.uniform(-math.pi, math.pi) if heading is None else heading
    return [(x0 + i * step * math.cos(h) + rng.uniform(-wiggle, wiggle),
             y0 + i * step * math.sin(h) + rng.uniform(-wiggle, wiggle)) for i in range(n)]


def _loop_lane(rng: random.Random, n: int = 12, r: float = 60.0) -> list[tuple[float, float]]:
    return [(r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n))
            for i in range(n)]


def _two_lane_road(rng: random.Random, n: int, step: float) -> list[_Lane]:
    h = rng.uniform(-math.pi, math.pi)
    a = _line(rng, n, step, heading=h)
    nx, ny = -math.sin(h) * 4.0, math.cos(h) * 4.0
    b = [(x + nx, y + ny) for x, y in reversed(a)]
    return [_Lane(a, checkpoints=[(1, 1), (n, 2)], exits=[(n, "1.2.1")]),
            _Lane(b, checkpoints=[(n, 3)], exits=[(n, "1.1.1")])]


def _gen(kind: str, rng: random.Random) -> tuple[str, str | None]:
    """One generated map (and mission) of ``kind``; valid RNDF syntax, degenerate content."""
    geo = _Geo(rng)
    n = rng.randint(3, 12)
    step = rng.uniform(5.0, 40.0)
    mission = mdf_text([1, 2, 3], [(1, "0", "30")])
    if kind == "one_waypoint_lane":
        road = _two_lane_road(rng, n, step)
        lone = _Lane([(rng.uniform(-50, 50), rng.uniform(-50, 50))],
                     checkpoints=[(1, 4)] if rng.random() < 0.5 else [],
                     exits=[(1, "1.1.1")])
        road[0].exits.append((n, "2.1.1"))
        segs = [road, [lone]]
        cps = [1, 4, 2] if lone.checkpoints else [1, 2, 3]
        return rndf_text(geo, segs), mdf_text(cps, [(1, "0", "30"), (2, "0", "20")])
    if kind == "duplicate_consecutive":
        road = _two_lane_road(rng, n, step)
        k = rng.randrange(len(road[0].pts))
        road[0].pts.insert(k, road[0].pts[k])
        road[0].checkpoints = [(1, 1), (len(road[0].pts), 2)]
        road[0].exits = [(len(road[0].pts), "1.2.1")]
        return rndf_text(geo, [road]), mission
    if kind == "all_identical":
        p = (rng.uniform(-10, 10), rng.uniform(-10, 10))
        lanes = [_Lane([p] * n, checkpoints=[(1, 1), (n, 2)], exits=[(n, "1.2.1")]),
                 _Lane([p] * n, checkpoints=[(n, 3)], exits=[(n, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "nonsequential_ids":
        road = _two_lane_road(rng, n, step)
        ids = list(range(1, n + 1))
        style = rng.choice(("shuffle", "gap", "reverse", "start_at_5"))
        if style == "shuffle":
            rng.shuffle(ids)
        elif style == "gap":
            ids = [i if i < n // 2 else i + 3 for i in ids]
        elif style == "reverse":
            ids.reverse()
        else:
            ids = [i + 4 for i in ids]
        road[0].ids = ids
        road[0].checkpoints = [(ids[0], 1), (ids[-1], 2)]
        road[0].exits = [(ids[-1], "1.2.1")]
        road[1].exits = [(n, f"1.1.{ids[0]}")]
        return rndf_text(geo, [road]), mission
    if kind == "perimeter_only":
        per = _loop_lane(rng, rng.randint(3, 8), rng.uniform(20, 80))
        spots = [([(0.0, 0.0), (5.0, 0.0)], [(2, 1)]), ([(0.0, 10.0), (5.0, 10.0)], [(2, 2)])]
        zone = _Zone(per, spots=spots if rng.random() < 0.7 else [])
        if not zone.spots:  # no checkpoints at all: a route between two perimeter points
            return rndf_text(geo, [], [zone]), None
        return rndf_text(geo, [], [zone]), mdf_text([1, 2], [(1, "0", "10")])
    if kind == "zone_degenerate":
        # a zone whose perimeter is a line or a point, and spots with identical points
        per = rng.choice(([(0.0, 0.0)] * 4, _line(rng, 4, 10.0), [(0.0, 0.0), (1.0, 0.0)]))
        road = _two_lane_road(rng, n, step)
        road[0].exits.append((n, "2.0.1"))
        zone = _Zone(per, exits=[(1, "1.1.1")], spots=[([(0.0, 0.0), (0.0, 0.0)], [(2, 4)])])
        return rndf_text(geo, [road], [zone]), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "far_outlier":
        road = _two_lane_road(rng, n, step)
        k = rng.randrange(len(road[0].pts))
        dist = rng.choice((1.0e6, 1.2e5, 2.0e6))
        x, y = road[0].pts[k]
        road[0].pts[k] = (x + dist, y)
        return rndf_text(geo, [road]), mission
    if kind == "long_lane":
        length = rng.choice((166_000.0, 50_000.0, 166_000.0))
        m = rng.choice((2, 3, 50))
        a = _line(rng, m, length / (m - 1), heading=rng.choice((0.0, math.pi / 2)))
        lanes = [_Lane(a, checkpoints=[(1, 1), (m, 2)], exits=[(m, "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(a)], checkpoints=[(m, 3)],
                       exits=[(m, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "zero_length_exit":
        road = _two_lane_road(rng, n, step)
        # lane 2.1 starts exactly where lane 1.1 ends
        end = road[0].pts[-1]
        other = _line(rng, n, step, x0=end[0], y0=end[1])
        road[0].exits.append((n, "2.1.1"))
        segs = [road, [_Lane(other, checkpoints=[(n, 4)], exits=[(n, "1.1.1")])]]
        return rndf_text(geo, segs), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "exit_to_self":
        road = _two_lane_road(rng, n, step)
        k = rng.randint(1, n)
        road[0].exits.append((k, f"1.1.{k}"))
        road[1].exits.append((1, "1.2.1"))
        return rndf_text(geo, [road]), mission
    if kind == "exit_backwards":
        road = _two_lane_road(rng, n, step)
        road[0].exits.append((n, "1.1.1"))  # an exit back to the lane's own start
        road[0].exits.append((rng.randint(2, n), f"1.1.{rng.randint(1, n)}"))
        return rndf_text(geo, [road]), mission
    if kind == "isolated_checkpoint":
        road = _two_lane_road(rng, n, step)
        iso = _Lane(_line(rng, n, step, x0=500.0, y0=500.0), checkpoints=[(2, 4)])
        return rndf_text(geo, [road, [iso]]), mdf_text([1, 4, 2], [(1, "0", "30")])
    if kind == "mdf_unknown_checkpoint":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1, rng.choice((9, 0, 99999)), 2],
                                                [(1, "0", "30")])
    if kind == "mdf_speed_zero":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1, 2, 3], [(1, "0", "0")])
    if kind == "mdf_speed_huge":
        road = _two_lane_road(rng, n, step)
        hi = rng.choice(("1e9", "1e300", "99999", "0.001"))
        return rndf_text(geo, [road]), mdf_text([1, 2, 3], [(1, "0", hi), (7, "5", "10")])
    if kind == "mdf_repeated_checkpoint":
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mdf_text([1] * rng.randint(2, 6) + [2],
                                                [(1, "0", "30")])
    if kind == "tiny_width":
        road = _two_lane_road(rng, n, step)
        w = rng.choice(("1", "0", "0.1", "1000", "100000"))
        for lane in road:
            lane.width_ft = w
        return rndf_text(geo, [road]), mission
    if kind == "tight_zigzag":
        pts = [(i * 0.5, (i % 2) * rng.uniform(0.1, 3.0)) for i in range(n * 3)]
        lanes = [_Lane(pts, checkpoints=[(1, 1), (len(pts), 2)], exits=[(len(pts), "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(pts)], checkpoints=[(3, 3)],
                       exits=[(len(pts), "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "reversal_lane":
        # a lane that goes out and straight back along itself
        out = _line(rng, n, step, heading=0.0)
        pts = out + list(reversed(out[:-1]))
        lanes = [_Lane(pts, checkpoints=[(1, 1), (len(pts), 2)], exits=[(len(pts), "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in out], checkpoints=[(n, 3)],
                       exits=[(n, "1.1.1")])]
        return rndf_text(geo, [lanes]), mission
    if kind == "many_lanes_one_segment":
        k = rng.randint(5, 12)
        h = rng.uniform(-math.pi, math.pi)
        base = _line(rng, n, step, heading=h)
        lanes = []
        for j in range(k):
            off = (-math.sin(h) * 3.66 * j, math.cos(h) * 3.66 * j)
            pts = [(x + off[0], y + off[1]) for x, y in base]
            lanes.append(_Lane(pts if j % 3 else pts, exits=[(n, f"1.{(j + 1) % k + 1}.1")]))
        lanes[0].checkpoints = [(1, 1)]
        lanes[-1].checkpoints = [(n, 2)]
        lanes[k // 2].checkpoints = [(2, 3)]
        return rndf_text(geo, [lanes]), mission
    if kind == "huge_counts":
        m = rng.choice((2000, 5000))
        pts = _line(rng, m, 2.0, heading=0.3)
        lanes = [_Lane(pts, checkpoints=[(1, 1), (m, 2)], exits=[(m, "1.2.1")]),
                 _Lane([(x, y + 4.0) for x, y in reversed(pts)], checkpoints=[(m, 3)],
                       exits=[(m, "1.1.1")])]
        return rndf_text(geo, [lanes]), mdf_text([1, 2, 3, 1, 2], [(1, "0", "30")])
    if kind == "many_segments":
        segs = []
        k = rng.randint(50, 150)
        for s in range(1, k + 1):
            pts = _line(rng, 2, 10.0, x0=s * 20.0, heading=0.0)
            segs.append([_Lane(pts, exits=[(2, f"{s % k + 1}.1.1")])])
        segs[0][0].checkpoints = [(1, 1)]
        segs[k // 2][0].checkpoints = [(2, 2)]
        segs[-1][0].checkpoints = [(1, 3)]
        return rndf_text(geo, segs), mission
    if kind == "near_pole":
        geo.lat0 = rng.choice((89.99, -89.99, 84.0))
        road = _two_lane_road(rng, n, step)
        return rndf_text(geo, [road]), mission
    if kind == "antimeridian":
        geo.lon0 = 179.9999
        geo.lat0 = rng.uniform(-10, 10)
        road = _two_lane_road(rng, n, 20.0)
        return rndf_text(geo, [road]), mission
    if kind == "two_point_lanes":
        road = _two_lane_road(rng, 2, rng.choice((0.01, 0.5, 5.0)))
        return rndf_text(geo, [road]), mission
    if kind == "close_points":
        road = _two_lane_road(rng, n, rng.choice((1e-4, 1e-3, 0.01)))
        return rndf_text(geo, [road]), mission
    raise KeyError(kind)


GENERATORS = ("one_waypoint_lane", "duplicate_consecutive", "all_identical",
              "nonsequential_ids", "perimeter_only", "zone_degenerate", "far_outlier",
              "long_lane", "zero_length_exit", "exit_to_self", "exit_backwards",
              "isolated_checkpoint", "mdf_unknown_checkpoint", "mdf_speed_zero",
              "mdf_speed_huge", "mdf_repeated_checkpoint", "tiny_width", "tight_zigzag",
              "reversal_lane", "many_lanes_one_segment", "huge_counts", "many_segments",
              "near_pole", "antimeridian", "two_point_lanes", "close_points")


def generated_inputs(per_kind: int, seed: int) -> Iterator[FuzzInput]:
    for kind in GENERATORS:
        for j in range(per_kind):
            rng = random.Random(f"{seed}:gen:{kind}:{j}")
            rtext, mtext = _gen(kind, rng)
            yield FuzzInput(f"gen_{kind}_{j:03d}", "generated", kind, "rndf", rtext, mtext,
                            (), j)
