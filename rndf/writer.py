"""Serialise a :class:`RoadNetwork` / :class:`Mission` back to RNDF / MDF text.

Output follows the DARPA spec layout: tab-delimited, LF line endings, header counts recomputed
from the content, one element per line, ``end_file`` last. Numbers use Python's shortest
round-trip ``repr`` so ``parse_rndf(write_rndf(net)) == net`` exactly (line numbers and warnings
are not part of equality). Widths are written in feet, as the file gave them. Non-DARPA
extensions are written back verbatim: single-line ones in their element's header, blocks
(crosswalks, intersections) after the element's lanes / after all segments. A network in local
x/y metres is written with x and y in the coordinate columns.
"""

from __future__ import annotations

from rndf.model import FEET_TO_M, Extension, Lane, Mission, RoadNetwork, Spot, Waypoint, Zone
from rndf.parser import STANFORD_BLOCKS


def _num(v: float) -> str:
    """A float in the shortest exact form; integral values without the decimal point."""
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


def _coord(v: float) -> str:
    return repr(float(v))


def _line(*fields: str) -> str:
    # an empty trailing value (e.g. an empty segment_name) is written as the bare keyword
    while len(fields) > 1 and fields[-1] == "":
        fields = fields[:-1]
    return "\t".join(fields)


def _ext(out: list[str], e: Extension) -> None:
    out.append(_line(e.keyword, *e.values))
    if e.keyword in STANFORD_BLOCKS:
        for child in e.children:
            _ext(out, child)
        out.append(STANFORD_BLOCKS[e.keyword])


def _split_at_block(exts: tuple[Extension, ...]) -> tuple[tuple[Extension, ...],
                                                          tuple[Extension, ...]]:
    """(the extensions before the first block, the rest in file order): the first go in the
    element's header, the rest after its lanes / segments, so the order survives a round
    trip even when a single-line extension follows a block."""
    k = next((i for i, e in enumerate(exts) if e.keyword in STANFORD_BLOCKS), len(exts))
    return exts[:k], exts[k:]


def _point(out: list[str], w: Waypoint) -> None:
    if w.lat_deg is None or w.lon_deg is None:
        out.append(_line(str(w.id), _coord(w.x_m), _coord(w.y_m)))
    else:
        out.append(_line(str(w.id), _coord(w.lat_deg), _coord(w.lon_deg)))


def _width(width_ft: float | None, width_m: float | None) -> str | None:
    if width_ft is not None:
        return _num(width_ft)
    if width_m is not None:
        return _num(width_m / FEET_TO_M)
    return None


def _lane(out: list[str], lane: Lane) -> None:
    out.append(_line("lane", str(lane.id)))
    out.append(_line("num_waypoints", str(len(lane.waypoints))))
    w = _width(lane.width_ft, lane.width_m)
    if w is not None:
        out.append(_line("lane_width", w))
    if lane.left_boundary is not None:
        out.append(_line("left_boundary", lane.left_boundary))
    if lane.right_boundary is not None:
        out.append(_line("right_boundary", lane.right_boundary))
    for c in lane.checkpoints:
        out.append(_line("checkpoint", str(c.waypoint_id), str(c.checkpoint_id)))
    for s in lane.stops:
        out.append(_line("stop", str(s)))
    for e in lane.exits:
        out.append(_line("exit", str(e.from_id), str(e.to_id)))
    for x in lane.extensions:
        _ext(out, x)
    for wp in lane.waypoints:
        _point(out, wp)
    out.append("end_lane")


def _spot(out: list[str], spot: Spot) -> None:
    out.append(_line("spot", str(spot.id)))
    w = _width(spot.width_ft, spot.width_m)
    if w is not None:
        out.append(_line("spot_width", w))
    for c in spot.checkpoints:
        out.append(_line("checkpoint", str(c.waypoint_id), str(c.checkpoint_id)))
    for x in spot.extensions:
        _ext(out, x)
    for wp in spot.waypoints:
        _point(out, wp)
    out.append("end_spot")


def _zone(out: list[str], zone: Zone) -> None:
    out.append(_line("zone", str(zone.id)))
    out.append(_line("num_spots", str(len(zone.spots))))
    if zone.name is not None:
        out.append(_line("zone_name", zone.name))
    for x in zone.extensions:
        _ext(out, x)
    per = zone.perimeter
    if per.points or per.exits or per.extensions:
        out.append(_line("perimeter", f"{zone.id}.0"))
        out.append(_line("num_perimeterpoints", str(len(per.points))))
        for e in per.exits:
            out.append(_line("exit", str(e.from_id), str(e.to_id)))
        for x in per.extensions:
            _ext(out, x)
        for p in per.points:
            _point(out, p)
        out.append("end_perimeter")
    for spot in zone.spots:
        _spot(out, spot)
    out.append("end_zone")


def write_rndf(net: RoadNetwork) -> str:
    """The RNDF text of ``net`` (tab-delimited, LF, ending with a newline)."""
    out: list[str] = [
        _line("RNDF_name", net.name),
        _line("num_segments", str(len(net.segments))),
        _line("num_zones", str(len(net.zones))),
    ]
    if net.format_version is not None:
        out.append(_line("format_version", net.format_version))
    if net.creation_date is not None:
        out.append(_line("creation_date", net.creation_date))
    net_head, net_tail = _split_at_block(net.extensions)
    for x in net_head:
        _ext(out, x)
    for seg in net.segments:
        out.append(_line("segment", str(seg.id)))
        out.append(_line("num_lanes", str(len(seg.lanes))))
        if seg.name is not None:
            out.append(_line("segment_name", seg.name))
        head, tail = _split_at_block(seg.extensions)
        for x in head:
            _ext(out, x)
        for lane in seg.lanes:
            _lane(out, lane)
        for x in tail:
            _ext(out, x)
        out.append("end_segment")
    for zone in net.zones:
        _zone(out, zone)
    for x in net_tail:
        _ext(out, x)
    out.append("end_file")
    return "\n".join(out) + "\n"


def write_mdf(mission: Mission) -> str:
    """The MDF text of ``mission`` (tab-delimited, LF, ending with a newline)."""
    out = [_line("MDF_name", mission.name), _line("RNDF", mission.rndf_name)]
    if mission.format_version is not None:
        out.append(_line("format_version", mission.format_version))
    if mission.creation_date is not None:
        out.append(_line("creation_date", mission.creation_date))
    out.append("checkpoints")
    out.append(_line("num_checkpoints", str(len(mission.checkpoints))))
    out.extend(str(c) for c in mission.checkpoints)
    out.append("end_checkpoints")
    out.append("speed_limits")
    out.append(_line("num_speed_limits", str(len(mission.speed_limits))))
    for s in mission.speed_limits:
        out.append(_line(str(s.id), _num(s.min_mph), _num(s.max_mph)))
    out.append("end_speed_limits")
    out.append("end_file")
    return "\n".join(out) + "\n"
