"""A synthetic city-grid RNDF generator (real RNDF text, so it also exercises the parser).

``nx`` by ``ny`` intersections ``block_m`` apart; every street between two neighbouring
intersections is one RNDF segment with one lane each way, or two lanes each way on avenues
(every ``avenue_every``-th row and column). Lanes stop ``setback_m`` short of each intersection
and carry ``wps_per_lane`` waypoints; at every intersection each arriving lane exits to every
leaving lane of the other streets (straight, left and right; no U-turns), and each arriving lane
ends in a stop sign. Coordinates are WGS84 degrees around ``origin`` (six decimals, ~0.1 m),
laid out with a local equirectangular approximation.

``python -m benchmarks.citygen --waypoints 100000 -o city.rndf`` writes one; the routing
benchmark uses :func:`city_for_waypoints` for its scale study (10^3 to 10^6 waypoints).
"""

from __future__ import annotations

import argparse
import math
import random
from dataclasses import dataclass

EARTH_M_PER_DEG = 111_320.0
"""Metres per degree of latitude (and of longitude at the equator) [m/deg]."""
LANE_WIDTH_FT = 12
LANE_WIDTH_M = LANE_WIDTH_FT * 0.3048


@dataclass(frozen=True)
class CitySpec:
    """nx, ny: intersections per row and column; block_m: intersection spacing [m];
    wps_per_lane: waypoints per lane; avenue_every: rows/columns with two lanes each way (0:
    none); setback_m: lane ends before an intersection centre [m]; origin: (lat, lon) [deg]."""

    nx: int
    ny: int
    block_m: float = 100.0
    wps_per_lane: int = 6
    avenue_every: int = 4
    setback_m: float = 12.0
    origin: tuple[float, float] = (34.58, -117.37)
    checkpoints: int = 20
    seed: int = 1

    def __post_init__(self) -> None:
        if self.nx < 2 or self.ny < 2:
            raise ValueError(f"CitySpec: need at least 2x2 intersections, got {self.nx}x{self.ny}")
        if self.wps_per_lane < 2:
            raise ValueError("CitySpec: wps_per_lane must be >= 2")
        if not 0 < 2 * self.setback_m < self.block_m:
            raise ValueError("CitySpec: setback_m must be positive and < block_m / 2")

    def lanes_each_way(self, horizontal: bool, index: int) -> int:
        return 2 if self.avenue_every and index % self.avenue_every == 0 else 1

    @property
    def n_waypoints(self) -> int:
        """Lane waypoints the city will have."""
        h = sum(2 * self.lanes_each_way(True, j) * (self.nx - 1) for j in range(self.ny))
        v = sum(2 * self.lanes_each_way(False, i) * (self.ny - 1) for i in range(self.nx))
        return (h + v) * self.wps_per_lane


def city_for_waypoints(target: int, **kw) -> CitySpec:
    """A square city with about ``target`` lane waypoints."""
    wps = kw.pop("wps_per_lane", 6)
    n = 2
    while CitySpec(n, n, wps_per_lane=wps, **kw).n_waypoints < target:
        n = max(n + 1, int(n * 1.05))
    return CitySpec(n, n, wps_per_lane=wps, **kw)


def _fmt(v: float) -> str:
    return f"{v:.6f}"


def generate(spec: CitySpec) -> tuple[str, str]:
    """(RNDF text, MDF text) of the city. The MDF visits ``spec.checkpoints`` random
    checkpoints."""
    lat0, lon0 = spec.origin
    kx = 1.0 / (EARTH_M_PER_DEG * math.cos(math.radians(lat0)))
    ky = 1.0 / EARTH_M_PER_DEG
    w = LANE_WIDTH_M
    # streets: (segment id, a=(i, j), b=(i', j'), lanes each way)
    streets: list[tuple[int, tuple[int, int], tuple[int, int], int]] = []
    for j in range(spec.ny):
        for i in range(spec.nx - 1):
            streets.append((len(streets) + 1, (i, j), (i + 1, j), spec.lanes_each_way(True, j)))
    for i in range(spec.nx):
        for j in range(spec.ny - 1):
            streets.append((len(streets) + 1, (i, j), (i, j + 1), spec.lanes_each_way(False, i)))
    # per intersection: arriving lane ends and leaving lane starts, tagged with the street
    arriving: dict[tuple[int, int], list[tuple[int, str]]] = {}
    leaving: dict[tuple[int, int], list[tuple[int, str]]] = {}
    out: list[str] = []
    cps: list[tuple[str, int]] = []
    rng = random.Random(spec.seed)
    lane_lines: list[list[str]] = []
    seg_blocks: list[str] = []
    n_cp = 0
    for sid, a, b, k in streets:
        ax, ay = a[0] * spec.block_m, a[1] * spec.block_m
        bx, by = b[0] * spec.block_m, b[1] * spec.block_m
        dx, dy = (bx - ax) / spec.block_m, (by - ay) / spec.block_m
        nxn, nyn = -dy, dx  # left normal of the a -> b direction
        lanes: list[str] = []
        lane_no = 0
        for direction in (+1, -1):
            for q in range(k):
                lane_no += 1
                lid = f"{sid}.{lane_no}"
                off = -(w / 2 + q * w)  # right of the centre line in the travel direction
                if direction > 0:
                    sx, sy, ux, uy, lx, ly = ax, ay, dx, dy, nxn, nyn
                    start, end = a, b
                else:
                    sx, sy, ux, uy, lx, ly = bx, by, -dx, -dy, -nxn, -nyn
                    start, end = b, a
                length = spec.block_m - 2 * spec.setback_m
                pts = []
                for p in range(spec.wps_per_lane):
                    t = spec.setback_m + length * p / (spec.wps_per_lane - 1)
                    x = sx + ux * t + lx * off
                    y = sy + uy * t + ly * off
                    pts.append((lat0 + y * ky, lon0 + x * kx))
                leaving.setdefault(start, []).append((sid, f"{lid}.1"))
                arriving.setdefault(end, []).append((sid, f"{lid}.{spec.wps_per_lane}"))
                cp_line = ""
                if n_cp < spec.checkpoints * 50 and rng.random() < 0.02:
                    n_cp += 1
                    cp_line = f"checkpoint\t{lid}.2\t{n_cp}\n"
                    cps.append((f"{lid}.2", n_cp))
                lanes.append((lid, pts, cp_line, f"{lid}.{spec.wps_per_lane}"))
        seg_blocks.append((sid, lanes))
    # exits per arriving lane end
    exits: dict[str, list[str]] = {}
    for node, arr in arriving.items():
        for sid, wp in arr:
            exits[wp] = [to for osid, to in leaving.get(node, []) if osid != sid]
    out += [
        "RNDF_name\tsynthetic_city_grid",
        f"num_segments\t{len(streets)}",
        "num_zones\t0",
        "format_version\t1.0",
        "creation_date\t01-Jan-07",
    ]
    for sid, lanes in seg_blocks:
        out += [f"segment\t{sid}", f"num_lanes\t{len(lanes)}", f"segment_name\tStreet_{sid}"]
        for lid, pts, cp_line, last in lanes:
            out += [f"lane\t{lid}", f"num_waypoints\t{len(pts)}", f"lane_width\t{LANE_WIDTH_FT}"]
            if cp_line:
                out.append(cp_line.rstrip("\n"))
            out.append(f"stop\t{last}")
            out += [f"exit\t{last}\t{to}" for to in exits.get(last, [])]
            out += [f"{lid}.{p}\t{_fmt(la)}\t{_fmt(lo)}" for p, (la, lo) in enumerate(pts, 1)]
            out.append("end_lane")
        out.append("end_segment")
    out.append("end_file")
    del lane_lines
    chosen = [rng.choice(cps)[1] for _ in range(spec.checkpoints)] if cps else []
    mdf = [
        "MDF_name\tsynthetic_city_mission", "RNDF\tsynthetic_city_grid", "format_version\t1.0",
        "checkpoints", f"num_checkpoints\t{len(chosen)}", *[str(c) for c in chosen],
        "end_checkpoints", "speed_limits", "num_speed_limits\t0", "end_speed_limits", "end_file",
    ]
    return "\n".join(out) + "\n", "\n".join(mdf) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.citygen", description=__doc__)
    p.add_argument("--waypoints", type=int, default=10_000, help="about this many waypoints")
    p.add_argument("--wps-per-lane", type=int, default=6)
    p.add_argument("-o", "--output", required=True, metavar="OUT.rndf")
    p.add_argument("--mdf", metavar="OUT.mdf", help="also write a mission")
    args = p.parse_args(argv)
    spec = city_for_waypoints(args.waypoints, wps_per_lane=args.wps_per_lane)
    rndf_text, mdf_text = generate(spec)
    with open(args.output, "w", encoding="utf-8") as fh:
        fh.write(rndf_text)
    if args.mdf:
        with open(args.mdf, "w", encoding="utf-8") as fh:
            fh.write(mdf_text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
