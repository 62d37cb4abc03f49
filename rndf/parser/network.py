"""The RNDF document: the top level (header, segments, zones, ``end_file``) and the build of the
frozen :class:`RoadNetwork` (all coordinates projected in one vectorised pyproj call, exits,
checkpoints and stops resolved, references checked)."""

from __future__ import annotations

import numpy as np

from rndf.frame import LOCAL_XY_RADIUS, LocalFrame, looks_local_xy
from rndf.ids import WaypointId
from rndf.model import (
    FEET_TO_M,
    Checkpoint,
    Exit,
    Extension,
    Lane,
    Perimeter,
    RoadNetwork,
    Segment,
    Spot,
    Zone,
    make_waypoints,
)
from rndf.parser.reader import _STRUCTURE, LOCAL_XY_LIMIT_M, _not_a_file
from rndf.parser.sections import _SectionReader


class _RndfParser(_SectionReader):
    """One RNDF: the top level, then the build of the model."""

    # -- structure -------------------------------------------------------------------------
    def parse(self) -> RoadNetwork:
        header: dict[str, tuple[int, str]] = {}
        top_ext: list[Extension] = []
        segments: list[tuple] = []
        zones: list[tuple] = []
        seg_ids: dict[int, int] = {}
        start_line = self.t[0][0] if self.t else 1
        for line, toks in self.top_level():
            k = toks[0]
            if k == "segment" or k == "zone":
                self.need(line, toks, 2, f"a {k} id")
                number = self.integer(line, toks[1], f"{k} id")
                if number in seg_ids:
                    raise self.err(line, f"duplicate segment/zone id {number} "
                                   f"(first at line {seg_ids[number]})", text=toks[1],
                                   expected="unique segment and zone ids")
                seg_ids[number] = line
                if k == "segment":
                    segments.append(self.segment(line, toks))
                else:
                    zones.append(self.zone(line, toks))
            elif k in ("RNDF_name", "num_segments", "num_zones", "format_version",
                       "creation_date"):
                if segments or zones:
                    self.warn(line, "misplaced_header",
                              f"header keyword {k!r} after the first segment/zone")
                if k in header:
                    raise self.err(line, f"duplicate header keyword {k!r} "
                                   f"(first at line {header[k][0]})", text=" ".join(toks),
                                   expected="each header keyword once")
                header[k] = (line, self.text_value(line, toks))
            elif k in _STRUCTURE:
                raise self.err(line, f"unexpected {k!r} at top level", text=" ".join(toks),
                               expected="segment, zone or end_file")
            elif k[0].isdigit():
                raise self.err(line, "waypoint outside a lane, perimeter or spot",
                               text=" ".join(toks), expected="segment, zone or end_file")
            else:
                top_ext.append(self.extension(line, toks, "the file header"))
        if "RNDF_name" not in header:
            raise _not_a_file("rndf", self.file, self.t)
        self.warn_missing_end_file()
        for k in ("num_segments", "num_zones"):
            if k not in header:
                self.warn(start_line, "missing_header", f"header has no {k!r}")
        self.check_count(header, "num_segments", len(segments), "segments")
        self.check_count(header, "num_zones", len(zones), "zones")
        return self.build(header, segments, zones, top_ext)

    # -- build -----------------------------------------------------------------------------
    def build(self, header, segments, zones, top_ext) -> RoadNetwork:
        c1 = np.asarray(self.c1, dtype=float)
        c2 = np.asarray(self.c2, dtype=float)
        local = looks_local_xy(c1, c2)
        if local:
            frame = LocalFrame.local_xy()
            self.warn(self.lines[0] if self.lines else 1, "local_xy_coordinates",
                      "coordinates are local x/y metres, not latitude/longitude "
                      "(first column = x east, second = y north)")
            xs, ys = c1, c2
            big = (np.abs(c1) > LOCAL_XY_LIMIT_M) | (np.abs(c2) > LOCAL_XY_LIMIT_M)
            if big.any():
                j = int(np.argmax(big))
                raise self.err(self.lines[j], f"coordinate out of range at {self.ids[j]}: "
                               f"{self.c1[j]} {self.c2[j]}", text=f"{self.c1[j]} {self.c2[j]}",
                               expected=f"local x/y within +-{LOCAL_XY_LIMIT_M:g} m")
        else:
            bad = (np.abs(c1) > 90.0) | (np.abs(c2) > 180.0)
            if bad.any():
                j = int(np.argmax(bad))
                raise self.err(self.lines[j], f"coordinate out of range at {self.ids[j]}: "
                               f"{self.c1[j]} {self.c2[j]}", text=f"{self.c1[j]} {self.c2[j]}",
                               expected="latitude in [-90, 90] and longitude in [-180, 180]")
            far = np.zeros(c1.shape, dtype=bool)
            if c1.size:
                m1, m2 = np.median(c1), np.median(c2)
                far = (np.abs(c1 - m1) > LOCAL_XY_RADIUS) | (np.abs(c2 - m2) > LOCAL_XY_RADIUS)
            # centre on the map proper: outliers (warned below) must not move the frame
            frame = LocalFrame.centred_on(c1[~far], c2[~far])
            xs, ys = frame.to_local(c1, c2)
            if c1.size:
                bad = ~(np.isfinite(xs) & np.isfinite(ys))
                if bad.any():
                    j = int(np.argmax(bad))
                    raise self.err(self.lines[j], f"coordinate of {self.ids[j]} cannot be "
                                   f"projected: {self.c1[j]} {self.c2[j]}",
                                   text=f"{self.c1[j]} {self.c2[j]}",
                                   expected="a point within a few degrees of the map")
                for j in np.nonzero(far)[0][:20].tolist():
                    self.warn(self.lines[j], "outlier_coordinate",
                              f"{self.ids[j]} at {self.c1[j]} {self.c2[j]} is more than 1 degree "
                              "from the rest of the map")
        if local:
            pts = make_waypoints(self.ids, None, None, xs.tolist(), ys.tolist(), self.lines)
        else:
            pts = make_waypoints(self.ids, self.c1, self.c2, xs.tolist(), ys.tolist(),
                                 self.lines)
        known = self.check_unique()
        cp_seen: dict[int, int] = {}

        def exits_of(raw, label: str) -> tuple[Exit, ...]:
            out = []
            for f, t, ln in raw:
                missing = [w for w in (f, t) if w not in known]
                if missing:
                    self.ref_warn(ln, "exit", label, missing)
                    continue
                out.append(Exit(f, t, ln))
            return tuple(out)

        def cps_of(raw, label: str) -> tuple[Checkpoint, ...]:
            out = []
            for cid, w, ln in raw:
                if w not in known:
                    self.ref_warn(ln, "checkpoint", label, [w])
                    continue
                if cid in cp_seen:
                    self.warn(ln, "duplicate_checkpoint",
                              f"checkpoint {cid} is defined again (first at line {cp_seen[cid]})")
                else:
                    cp_seen[cid] = ln
                out.append(Checkpoint(cid, w, ln))
            return tuple(out)

        segs = []
        for sid, name, lanes, ext, line in segments:
            out_lanes = []
            for rl in lanes:
                label = f"lane {rl.id}"
                stops = []
                for w, ln in rl.stops:
                    if w not in known:
                        self.ref_warn(ln, "stop", label, [w])
                        continue
                    stops.append(w)
                width_m = rl.width_ft * FEET_TO_M if rl.width_ft else None
                out_lanes.append(Lane(
                    id=rl.id, waypoints=tuple(pts[j] for j in rl.pts), width_m=width_m,
                    left_boundary=rl.left, right_boundary=rl.right,
                    checkpoints=cps_of(rl.cps, label), stops=tuple(stops),
                    exits=exits_of(rl.exits, label), width_ft=rl.width_ft,
                    extensions=tuple(rl.ext), line=rl.line,
                ))
            segs.append(Segment(sid, name, tuple(out_lanes), tuple(ext), line))
        out_zones = []
        for zid, name, per, spots, ext, line in zones:
            pzid, ppts, pexits, pline, pext = per
            perimeter = Perimeter(pzid, tuple(pts[j] for j in ppts),
                                  exits_of(pexits, f"perimeter {zid}.0"), tuple(pext), pline)
            out_spots = []
            for sid, width_ft, spts, cps, sext, sline in spots:
                out_spots.append(Spot(
                    id=sid, width_m=width_ft * FEET_TO_M if width_ft else None,
                    waypoints=tuple(pts[j] for j in spts), checkpoints=cps_of(cps, f"spot {sid}"),
                    width_ft=width_ft, extensions=tuple(sext), line=sline,
                ))
            out_zones.append(Zone(zid, name, perimeter, tuple(out_spots), tuple(ext), line))
        return RoadNetwork(
            name=header["RNDF_name"][1],
            format_version=header.get("format_version", (0, None))[1],
            creation_date=header.get("creation_date", (0, None))[1],
            segments=tuple(segs),
            zones=tuple(out_zones),
            frame=frame,
            warnings=tuple(self.warnings),
            source=self.file,
            extensions=tuple(top_ext),
        )

    def ref_warn(self, line: int, what: str, label: str, missing: list[WaypointId]) -> None:
        names = ", ".join(str(w) for w in missing)
        if self.strict:
            raise self.err(line, f"{what} in {label} refers to unknown waypoint {names}",
                           text=names, expected="an existing waypoint or perimeter point id",
                           code="unknown_waypoint")
        self.warn(line, "unknown_waypoint",
                  f"{what} in {label} refers to unknown waypoint {names}; dropped")
