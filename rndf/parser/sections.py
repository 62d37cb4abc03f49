"""RNDF sections: segments and their lanes, zones with their perimeter and spots, each read
line by line into raw tuples (the model is built afterwards, see ``network``)."""

from __future__ import annotations

from rndf.ids import LaneId, SpotId, WaypointId
from rndf.lexer import TokenLine
from rndf.model import BOUNDARY_TYPES, Extension
from rndf.parser.points import _PointReader, _RawLane
from rndf.parser.reader import _STRUCTURE


class _SectionReader(_PointReader):
    """Segments, lanes, zones, perimeters and spots (their point lines through
    ``_PointReader``)."""

    def check_count(self, header, key: str, actual: int, what: str) -> None:
        if key in header:
            line, value = header[key]
            declared = self.integer(line, value, key, minimum=0) if value else None
            if declared is not None and declared != actual:
                self.warn(line, "count_mismatch",
                          f"{key} says {declared} but the file has {actual} {what}")

    def segment(self, line: int, toks: list[str]) -> tuple:
        self.need(line, toks, 2, "a segment id")
        sid = self.integer(line, toks[1], "segment id")
        name: str | None = None
        declared: tuple[int, int] | None = None
        lanes: list[_RawLane] = []
        ext: list[Extension] = []
        lane_ids: dict[LaneId, int] = {}
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_segment' for segment {sid}",
                               text=" ".join(toks), expected="end_segment")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k == "end_segment":
                break
            if k == "lane":
                lane = self.lane(ln, ts, sid)
                if lane.id in lane_ids:
                    raise self.err(ln, f"duplicate lane {lane.id} (first at line "
                                   f"{lane_ids[lane.id]})", text=ts[1],
                                   expected="a unique lane id")
                lane_ids[lane.id] = ln
                lanes.append(lane)
            elif k == "num_lanes":
                self.need(ln, ts, 2, "the number of lanes")
                declared = (ln, self.integer(ln, ts[1], "num_lanes", minimum=0))
            elif k == "segment_name":
                name = self.text_value(ln, ts)
            elif k in _STRUCTURE or k[0].isdigit():
                what = "waypoint" if k[0].isdigit() else repr(k)
                raise self.err(ln, f"missing 'end_segment' for segment {sid} (opened at line "
                               f"{line}) before {what}", text=" ".join(ts),
                               expected="lane, end_segment")
            else:
                ext.append(self.extension(ln, ts, f"segment {sid}"))
        self.element_count(f"segment {sid}", "num_lanes", declared, len(lanes), line, "lanes")
        if not lanes:
            self.warn(line, "empty_segment", f"segment {sid} has no lanes")
        return (sid, name, lanes, ext, line)

    def lane(self, line: int, toks: list[str], sid: int) -> _RawLane:
        self.need(line, toks, 2, "a lane id")
        a, b = self.pair_id(line, toks[1], "lane")
        if a != sid or b == 0:
            raise self.err(line, f"lane {toks[1]} does not belong to segment {sid}",
                           text=toks[1], expected=f"a lane id {sid}.N with N >= 1")
        lane = _RawLane(LaneId(a, b), line)
        owner = (a, b)
        praw: list[TokenLine] = []
        t = self.t
        label = f"lane {lane.id}"
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_lane' for lane {lane.id}",
                               text=" ".join(toks), expected="end_lane")
            ln, ts = t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                # take the whole run of point lines at once (they are the bulk of a file)
                j = start = self.i - 1
                n = self.n
                while j < n and t[j][1][0][0].isdigit():
                    j += 1
                praw.extend(t[start:j])
                self.i = j
            elif k == "end_lane":
                break
            elif k == "exit":
                self.need(ln, ts, 3, "exit waypoint id and entry waypoint id")
                lane.exits.append((self.wid(ln, ts[1]), self.wid(ln, ts[2]), ln))
            elif k == "checkpoint":
                self.need(ln, ts, 3, "waypoint id and checkpoint number")
                lane.cps.append((self.integer(ln, ts[2], "checkpoint id"), self.wid(ln, ts[1]),
                                 ln))
            elif k == "stop":
                self.need(ln, ts, 2, "a waypoint id")
                lane.stops.append((self.wid(ln, ts[1]), ln))
            elif k == "lane_width":
                self.need(ln, ts, 2, "the lane width in feet")
                lane.width_ft = self.width(ln, ts[1], label)
            elif k == "left_boundary" or k == "right_boundary":
                self.need(ln, ts, 2, "a boundary type")
                if ts[1] not in BOUNDARY_TYPES:
                    self.warn(ln, "unknown_boundary",
                              f"{label}: unknown boundary type {ts[1]!r} kept verbatim")
                if k == "left_boundary":
                    lane.left = ts[1]
                else:
                    lane.right = ts[1]
            elif k == "num_waypoints":
                self.need(ln, ts, 2, "the number of waypoints")
                lane.declared = self.integer(ln, ts[1], "num_waypoints", minimum=0)
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_lane' for lane {lane.id} (opened at line "
                               f"{line}) before {k!r}", text=" ".join(ts),
                               expected="a waypoint or end_lane")
            else:
                lane.ext.append(self.extension(ln, ts, label))
        pts = lane.pts = self.points(praw, owner, "waypoint")
        self.element_count(label, "num_waypoints",
                           None if lane.declared is None else (line, lane.declared), len(pts), line)
        if not pts:
            raise self.err(line, f"{label} has no waypoints", text=" ".join(toks),
                           expected="at least one waypoint line M.N.P LAT LON")
        if lane.width_ft is None:
            self.warn(line, "missing_lane_width",
                      f"{label} has no lane_width (the default width is used)")
        self.check_sequence(pts, label, line)
        self.check_distinct(pts, label, line)
        return lane

    def width(self, line: int, tok: str, label: str) -> float:
        v = self.number(line, tok, "width")
        if v < 0:
            raise self.err(line, f"negative width {tok!r}", text=tok, expected="a width >= 0 ft")
        if v != int(v):
            self.warn_once(line, "non_integer_width", "non_integer_width",
                           f"{label}: width {tok} ft is not an integer")
        if v == 0:
            self.warn(line, "zero_width", f"{label}: width 0 means unknown; the default is used")
        return v

    def zone(self, line: int, toks: list[str]) -> tuple:
        self.need(line, toks, 2, "a zone id")
        zid = self.integer(line, toks[1], "zone id")
        name: str | None = None
        declared: tuple[int, int] | None = None
        perimeter: tuple | None = None
        spots: list[tuple] = []
        ext: list[Extension] = []
        spot_ids: dict[int, int] = {}
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_zone' for zone {zid}", text=" ".join(toks),
                               expected="end_zone")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k == "end_zone":
                break
            if k == "perimeter":
                if perimeter is not None:
                    raise self.err(ln, f"zone {zid} has a second perimeter (first at line "
                                   f"{perimeter[3]})", text=" ".join(ts),
                                   expected="one perimeter per zone")
                perimeter = self.perimeter(ln, ts, zid)
            elif k == "spot":
                s = self.spot(ln, ts, zid)
                if s[0].spot in spot_ids:
                    raise self.err(ln, f"duplicate spot {s[0]} (first at line "
                                   f"{spot_ids[s[0].spot]})", text=ts[1],
                                   expected="a unique spot id")
                spot_ids[s[0].spot] = ln
                spots.append(s)
            elif k == "num_spots":
                self.need(ln, ts, 2, "the number of spots")
                declared = (ln, self.integer(ln, ts[1], "num_spots", minimum=0))
            elif k == "zone_name":
                name = self.text_value(ln, ts)
            elif k in _STRUCTURE or k[0].isdigit():
                what = "a point" if k[0].isdigit() else repr(k)
                raise self.err(ln, f"missing 'end_zone' for zone {zid} (opened at line {line}) "
                               f"before {what}", text=" ".join(ts),
                               expected="perimeter, spot or end_zone")
            else:
                ext.append(self.extension(ln, ts, f"zone {zid}"))
        self.element_count(f"zone {zid}", "num_spots", declared, len(spots), line, "spots")
        if perimeter is None:
            self.warn(line, "zone_without_perimeter", f"zone {zid} has no perimeter")
            perimeter = (zid, [], [], line, [])
        return (zid, name, perimeter, spots, ext, line)

    def perimeter(self, line: int, toks: list[str], zid: int) -> tuple:
        self.need(line, toks, 2, "a perimeter id Z.0")
        a, b = self.pair_id(line, toks[1], "perimeter")
        if a != zid or b != 0:
            raise self.err(line, f"perimeter {toks[1]} does not belong to zone {zid}",
                           text=toks[1], expected=f"perimeter id {zid}.0")
        praw: list[TokenLine] = []
        exits: list[tuple[WaypointId, WaypointId, int]] = []
        ext: list[Extension] = []
        declared: int | None = None
        owner = (zid, 0)
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_perimeter' for perimeter {zid}.0",
                               text=" ".join(toks), expected="end_perimeter")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                praw.append((ln, ts))
            elif k == "end_perimeter":
                break
            elif k == "exit":
                self.need(ln, ts, 3, "exit perimeter point id and entry waypoint id")
                exits.append((self.wid(ln, ts[1]), self.wid(ln, ts[2]), ln))
            elif k == "num_perimeterpoints":
                self.need(ln, ts, 2, "the number of perimeter points")
                declared = self.integer(ln, ts[1], "num_perimeterpoints", minimum=0)
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_perimeter' for perimeter {zid}.0 (opened at "
                               f"line {line}) before {k!r}", text=" ".join(ts),
                               expected="a perimeter point or end_perimeter")
            else:
                ext.append(self.extension(ln, ts, f"perimeter {zid}.0"))
        label = f"perimeter {zid}.0"
        pts = self.points(praw, owner, "perimeter point")
        self.element_count(label, "num_perimeterpoints",
                           None if declared is None else (line, declared), len(pts), line)
        self.check_sequence(pts, label, line)
        return (zid, pts, exits, line, ext)

    def spot(self, line: int, toks: list[str], zid: int) -> tuple:
        self.need(line, toks, 2, "a spot id Z.S")
        a, b = self.pair_id(line, toks[1], "spot")
        if a != zid or b == 0:
            raise self.err(line, f"spot {toks[1]} does not belong to zone {zid}", text=toks[1],
                           expected=f"a spot id {zid}.S with S >= 1")
        sid = SpotId(a, b)
        label = f"spot {sid}"
        praw: list[TokenLine] = []
        cps: list[tuple[int, WaypointId, int]] = []
        ext: list[Extension] = []
        width_ft: float | None = None
        while True:
            if self.i >= self.n:
                raise self.err(line, f"missing 'end_spot' for {label}", text=" ".join(toks),
                               expected="end_spot")
            ln, ts = self.t[self.i]
            self.i += 1
            k = ts[0]
            if k[0].isdigit():
                praw.append((ln, ts))
            elif k == "end_spot":
                break
            elif k == "spot_width":
                self.need(ln, ts, 2, "the spot width in feet")
                width_ft = self.width(ln, ts[1], label)
            elif k == "checkpoint":
                self.need(ln, ts, 3, "waypoint id and checkpoint number")
                cps.append((self.integer(ln, ts[2], "checkpoint id"), self.wid(ln, ts[1]), ln))
            elif k in _STRUCTURE:
                raise self.err(ln, f"missing 'end_spot' for {label} (opened at line {line}) "
                               f"before {k!r}", text=" ".join(ts),
                               expected="a spot waypoint or end_spot")
            else:
                ext.append(self.extension(ln, ts, label))
        pts = self.points(praw, (a, b), "spot waypoint")
        if len(pts) != 2:
            if not pts:
                raise self.err(line, f"{label} has no waypoints", text=" ".join(toks),
                               expected="two spot waypoints")
            self.warn(line, "spot_waypoint_count",
                      f"{label} has {len(pts)} waypoints (the spec says 2)")
        self.check_sequence(pts, label, line)
        return (sid, width_ft, pts, cps, ext, line)
