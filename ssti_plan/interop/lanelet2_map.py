"""Lanelet2 maps (Autoware's OSM format) into the planner's road network, with the ``lanelet2``
package (the ``interop`` extra).

The file is read by ``lanelet2.io.load`` through Lanelet2's own ``UtmProjector``: local
metres are UTM (the origin's zone) minus the UTM position of the origin. The origin is the one
given, else the midpoint of the latitude/longitude bounding box of the file's nodes (rounded to
1e-6 degrees), which is what :func:`default_origin` reads from the file. Lanelet2's traffic
rules (``Germany``, ``vehicle`` by default) decide which lanelets a car may use, in which
direction, where it may change lanes and its speed limits; its routing graph gives successors
and neighbours. The mapping to the model is described in :mod:`ssti_plan.interop.lanelets`.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.interop.errors import ImportFileError, MissingExtraError
from ssti_plan.interop.lanelets import (
    AreaSpec,
    ImportedMap,
    LaneletKey,
    LaneletSpec,
    StopReason,
    build_network,
)

DRIVABLE_AREA_SUBTYPES = ("parking",)
"""Area subtypes imported as zones (the others are vegetation, buildings, walkways...)."""


@dataclass(frozen=True, slots=True)
class Lanelet2Options:
    """How to read a Lanelet2 map.

    origin_deg: (latitude, longitude) of the projection origin [deg]; None: the midpoint of the
        file's node bounding box. location / participant: Lanelet2's traffic-rule names.
    """

    origin_deg: tuple[float, float] | None = None
    location: str = "de"
    participant: str = "vehicle"


def require_lanelet2(what: str = "reading a Lanelet2 map") -> Any:
    """The ``lanelet2`` module; :class:`MissingExtraError` naming the extra when absent."""
    try:
        import lanelet2
        import lanelet2.io  # noqa: F401 - the submodules load with the package
    except ImportError:
        raise MissingExtraError("lanelet2", what) from None
    return lanelet2


def key_of(ll: Any) -> LaneletKey:
    """The :data:`LaneletKey` of a (possibly inverted) Lanelet2 lanelet."""
    return f"{ll.id}~" if ll.inverted() else str(ll.id)


def default_origin(path: str | Path) -> tuple[float, float]:
    """The midpoint of the latitude/longitude bounding box of the OSM file's nodes [deg].

    Raises :class:`ImportFileError` naming the file (and the line, where the XML parser gives
    one) when it is not XML or has no node with a position.
    """
    lat_lo = lon_lo = math.inf
    lat_hi = lon_hi = -math.inf
    try:
        for _, el in ET.iterparse(str(path), events=("end",)):
            if el.tag == "node":
                try:
                    lat, lon = float(el.get("lat", "")), float(el.get("lon", ""))
                except ValueError:
                    el.clear()
                    continue
                lat_lo, lat_hi = min(lat_lo, lat), max(lat_hi, lat)
                lon_lo, lon_hi = min(lon_lo, lon), max(lon_hi, lon)
            el.clear()
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else 0
        raise ImportFileError(f"not a valid OSM (XML) file: {exc}", file=str(path),
                              line=line) from None
    except OSError as exc:
        raise ImportFileError(f"cannot read the file: {exc.strerror or exc}",
                              file=str(path)) from None
    if not math.isfinite(lat_lo):
        raise ImportFileError("no OSM node with a latitude and longitude", file=str(path))
    return round((lat_lo + lat_hi) / 2.0, 6), round((lon_lo + lon_hi) / 2.0, 6)


def _xy(linestring: Any) -> np.ndarray:
    return np.array([(p.x, p.y) for p in linestring], dtype=float).reshape(-1, 2)


def _stops(lanelet2: Any, ll: Any, centre: Any) -> tuple[tuple[float, StopReason], ...]:
    """Stations [m] along the centreline where the car stops: traffic lights and yield
    regulations at their stop line (the lanelet's end when they have none)."""
    geo = lanelet2.geometry
    length = float(geo.length2d(ll))
    out: list[tuple[float, StopReason]] = []

    def at(line: Any) -> float:
        if line is None or len(line) == 0:
            return length
        mid = _xy(line).mean(axis=0)
        arc = geo.toArcCoordinates(centre, lanelet2.core.BasicPoint2d(*mid))
        return float(min(max(arc.length, 0.0), length))

    for tl in ll.trafficLights():
        out.append((at(tl.stopLine), "traffic_light"))
    for row in ll.rightOfWay():
        if any(y.id == ll.id for y in row.yieldLanelets()):
            out.append((at(row.stopLine), "yield"))
    for aws in ll.allWayStop():
        lines = [ln for ln in aws.stopLines()] if hasattr(aws, "stopLines") else []
        out.append((at(lines[0] if lines else None), "stop_sign"))
    return tuple(out)


def load_lanelet2(path: str | Path, options: Lanelet2Options = Lanelet2Options()) -> ImportedMap:
    """Read a Lanelet2 OSM map into an :class:`ImportedMap`.

    Raises :class:`MissingExtraError` without the ``lanelet2`` package and
    :class:`ImportFileError` naming the file when it cannot be read or holds no lanelet a
    vehicle may use.
    """
    lanelet2 = require_lanelet2()
    from lanelet2.io import Origin
    from lanelet2.projection import UtmProjector

    t0 = time.perf_counter()
    p = Path(path)
    if not p.is_file():
        raise ImportFileError("no such file", file=str(path))
    lat0, lon0 = options.origin_deg if options.origin_deg is not None else default_origin(p)
    try:
        lmap = lanelet2.io.load(str(p), UtmProjector(Origin(lat0, lon0)))
    except RuntimeError as exc:
        raise ImportFileError(f"Lanelet2 cannot read the map: {exc}", file=str(path)) from None
    try:
        rules = lanelet2.traffic_rules.create(options.location, options.participant)
    except RuntimeError as exc:
        raise ValueError(f"Lanelet2 has no traffic rules for location {options.location!r}, "
                         f"participant {options.participant!r}: {exc}") from None
    graph = lanelet2.routing.RoutingGraph(lmap, rules)
    nodes: list[Any] = []
    for ll in lmap.laneletLayer:
        if rules.canPass(ll):
            nodes.append(ll)
        if not rules.isOneWay(ll) and rules.canPass(ll.invert()):
            nodes.append(ll.invert())
    keys = {key_of(ll) for ll in nodes}
    by_left: dict[int, list[LaneletKey]] = {}
    for ll in nodes:
        by_left.setdefault(ll.leftBound.id, []).append(key_of(ll))
    specs: list[LaneletSpec] = []
    for ll in nodes:
        k = key_of(ll)
        twin = str(ll.id) if ll.inverted() else f"{ll.id}~"
        opposing = [o for o in by_left.get(ll.leftBound.id, ()) if o != k]
        if twin in keys:
            opposing.append(twin)
        centre2d = lanelet2.geometry.to2D(ll.centerline)

        def one(x: Any) -> LaneletKey | None:
            return key_of(x) if x is not None and key_of(x) in keys else None

        limit = rules.speedLimit(ll)
        specs.append(LaneletSpec(
            key=k, source_id=int(ll.id), centre_m=_xy(ll.centerline), left_m=_xy(ll.leftBound),
            right_m=_xy(ll.rightBound),
            successors=tuple(key_of(f) for f in graph.following(ll, False)
                             if key_of(f) in keys),
            change_left=one(graph.left(ll)), change_right=one(graph.right(ll)),
            adjacent_left=one(graph.left(ll)) or one(graph.adjacentLeft(ll)),
            adjacent_right=one(graph.right(ll)) or one(graph.adjacentRight(ll)),
            opposing=tuple(dict.fromkeys(opposing)), stops=_stops(lanelet2, ll, centre2d),
            speed_limit_mps=float(limit.speedLimitMPS) if limit.speedLimitMPS > 0 else None,
            subtype=str(ll.attributes["subtype"]) if "subtype" in ll.attributes else ""))
    areas = [AreaSpec(int(a.id), _xy(a.outerBoundPolygon()), str(a.attributes["subtype"]))
             for a in lmap.areaLayer
             if "subtype" in a.attributes and a.attributes["subtype"] in DRIVABLE_AREA_SUBTYPES]
    counts = {"lanelets": len(lmap.laneletLayer), "areas": len(lmap.areaLayer),
              "regulatory_elements": len(lmap.regulatoryElementLayer),
              "lanelet_directions": len(nodes)}
    imported = build_network(
        p.stem, specs, source=str(path), source_format="lanelet2", areas=areas,
        projection=(f"Lanelet2 UtmProjector, origin lat {lat0}, lon {lon0} (UTM minus the "
                    "origin's UTM position)"),
        counts=counts)
    return imported.with_counts(load_ms=round(1000.0 * (time.perf_counter() - t0)))


def routing_graph(path: str | Path, options: Lanelet2Options = Lanelet2Options()
                  ) -> tuple[Any, Any]:
    """Lanelet2's own map and routing graph of the file, loaded as :func:`load_lanelet2` does
    (the independent reference the route tests compare with)."""
    lanelet2 = require_lanelet2()
    from lanelet2.io import Origin
    from lanelet2.projection import UtmProjector

    lat0, lon0 = options.origin_deg if options.origin_deg is not None else default_origin(path)
    lmap = lanelet2.io.load(str(path), UtmProjector(Origin(lat0, lon0)))
    rules = lanelet2.traffic_rules.create(options.location, options.participant)
    return lmap, lanelet2.routing.RoutingGraph(lmap, rules)
