"""The typed, immutable RNDF/MDF model.

Everything is a frozen dataclass of tuples; ids are :mod:`rndf.ids` named tuples. Positions are
kept both as the file's WGS84 latitude/longitude in degrees and as local metres (x east, y north)
in the network's :class:`~rndf.frame.LocalFrame`. Widths are metres (``width_m``); the file's
value in feet is kept as ``width_ft`` so the writer reproduces it exactly.

Line numbers (``line``) are the 1-based line of the element's opening keyword in its file; they
do not take part in equality, so a network written and parsed again equals the original.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

from rndf.errors import ParseWarning
from rndf.frame import LocalFrame
from rndf.ids import CheckpointId, LaneId, SegmentId, SpotId, WaypointId, ZoneId

T = TypeVar("T")

FEET_TO_M = 0.3048
"""International foot [m]."""
MPH_TO_MPS = 0.44704
"""Mile per hour [m/s]."""

BOUNDARY_TYPES = ("double_yellow", "solid_yellow", "solid_white", "broken_white")
"""Lane boundary markings: the spec's three plus ``solid_yellow`` used in real files."""


@dataclass(frozen=True, slots=True)
class Waypoint:
    """A waypoint, perimeter point or spot waypoint.

    lat_deg, lon_deg: WGS84 position from the file [deg]; None for a local x/y file.
    x_m, y_m: position in the network's local frame [m] (x east, y north).
    """

    id: WaypointId
    lat_deg: float | None
    lon_deg: float | None
    x_m: float
    y_m: float
    line: int = field(default=0, compare=False)


def make_waypoints(
    ids: list[WaypointId],
    lat_deg: list[float] | None,
    lon_deg: list[float] | None,
    x_m: list[float],
    y_m: list[float],
    lines: list[int],
) -> list[Waypoint]:
    """Build many :class:`Waypoint` objects fast (parallel lists; lat/lon None for local x/y).

    A frozen dataclass ``__init__`` costs one ``object.__setattr__`` per field; setting the slots
    through their descriptors once per object halves the time for the 9,000-waypoint files.
    The objects are indistinguishable from ones built by ``Waypoint(...)``.
    """
    new = object.__new__
    s_id, s_la, s_lo, s_x, s_y, s_ln = (
        Waypoint.__dict__[k].__set__ for k in ("id", "lat_deg", "lon_deg", "x_m", "y_m", "line")
    )
    out: list[Waypoint] = []
    append = out.append
    if lat_deg is None or lon_deg is None:
        for w, x, y, ln in zip(ids, x_m, y_m, lines, strict=True):
            o = new(Waypoint)
            s_id(o, w)
            s_la(o, None)
            s_lo(o, None)
            s_x(o, x)
            s_y(o, y)
            s_ln(o, ln)
            append(o)
    else:
        for w, la, lo, x, y, ln in zip(ids, lat_deg, lon_deg, x_m, y_m, lines, strict=True):
            o = new(Waypoint)
            s_id(o, w)
            s_la(o, la)
            s_lo(o, lo)
            s_x(o, x)
            s_y(o, y)
            s_ln(o, ln)
            append(o)
    return out


@dataclass(frozen=True, slots=True)
class Exit:
    """A permitted transition from an exit waypoint/perimeter point to an entry waypoint or
    perimeter point."""

    from_id: WaypointId
    to_id: WaypointId
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """A numbered checkpoint (MDF missions refer to ``checkpoint_id``) at a waypoint."""

    checkpoint_id: CheckpointId
    waypoint_id: WaypointId
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Extension:
    """A non-DARPA keyword kept verbatim (Stanford "RNDF 1.1": crosswalks, traffic lights,
    intersections, ``cross``/``light`` references, ``speed_limit``, ``lane_type``...).

    keyword: the keyword; values: the remaining tokens; children: the lines of a block
    (``crosswalk ... end_crosswalk``) in file order.
    """

    keyword: str
    values: tuple[str, ...]
    children: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Lane:
    """A lane of a segment: ordered waypoints (direction of travel) and its attributes.

    width_m: nominal lane width [m] (None when the file gives none or 0).
    width_ft: the file's ``lane_width`` value [ft] (None when absent).
    left_boundary / right_boundary: marking names (see :data:`BOUNDARY_TYPES`) or None.
    checkpoints, stops, exits: as declared in the lane header, in file order.
    """

    id: LaneId
    waypoints: tuple[Waypoint, ...]
    width_m: float | None = None
    left_boundary: str | None = None
    right_boundary: str | None = None
    checkpoints: tuple[Checkpoint, ...] = ()
    stops: tuple[WaypointId, ...] = ()
    exits: tuple[Exit, ...] = ()
    width_ft: float | None = None
    extensions: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)

    @property
    def waypoint_ids(self) -> tuple[WaypointId, ...]:
        return tuple(w.id for w in self.waypoints)


@dataclass(frozen=True, slots=True)
class Segment:
    """A road segment: ``name`` is the ``segment_name`` (None when absent)."""

    id: SegmentId
    name: str | None
    lanes: tuple[Lane, ...]
    extensions: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)

    def lane(self, number: int) -> Lane:
        """The lane ``self.id.number``; KeyError when absent."""
        for lane in self.lanes:
            if lane.id.lane == number:
                return lane
        raise KeyError(f"segment {self.id} has no lane {self.id}.{number}")


@dataclass(frozen=True, slots=True)
class Perimeter:
    """A zone perimeter ``id.0``: polygon points ``id.0.k`` and exits out of the zone.

    id: the zone id (printed ``"14.0"`` in files).
    """

    id: ZoneId
    points: tuple[Waypoint, ...]
    exits: tuple[Exit, ...] = ()
    extensions: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Spot:
    """A parking spot: two waypoints (entry, then the checkpoint in the spot's centre).

    width_m: spot width [m] (None when absent); width_ft: the file's value [ft].
    """

    id: SpotId
    width_m: float | None
    waypoints: tuple[Waypoint, ...]
    checkpoints: tuple[Checkpoint, ...] = ()
    width_ft: float | None = None
    extensions: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Zone:
    """A free-travel zone with a perimeter and parking spots. ``perimeter`` has no points when
    the file omits it (a tolerated deviation)."""

    id: ZoneId
    name: str | None
    perimeter: Perimeter
    spots: tuple[Spot, ...] = ()
    extensions: tuple[Extension, ...] = ()
    line: int = field(default=0, compare=False)


@dataclass(frozen=True)
class NetworkCounts:
    """Element counts of a network (the ``map info`` numbers)."""

    segments: int
    lanes: int
    waypoints: int
    zones: int
    spots: int
    perimeter_points: int
    exits: int
    perimeter_exits: int
    stops: int
    checkpoints: int
    lanes_with_width: int


@dataclass(frozen=True)
class RoadNetwork:
    """A parsed RNDF.

    name: ``RNDF_name``; format_version / creation_date: optional header strings (None if absent).
    frame: the local metric frame of ``Waypoint.x_m/y_m``.
    warnings: tolerated deviations (not part of equality).
    source: the file name it was parsed from (not part of equality).
    extensions: non-DARPA top-level keywords and blocks (e.g. Stanford intersections).

    Lookups (:meth:`waypoint`, :meth:`lane`, ...) are dict-backed and raise KeyError naming the
    missing id. Derived values (the lane geometry: :func:`rndf.geometry.network_geometry`) are computed
    once on demand and kept with the network (:meth:`derived`).
    """

    name: str
    format_version: str | None
    creation_date: str | None
    segments: tuple[Segment, ...]
    zones: tuple[Zone, ...]
    frame: LocalFrame
    warnings: tuple[ParseWarning, ...] = field(default=(), compare=False)
    source: str = field(default="<string>", compare=False)
    extensions: tuple[Extension, ...] = ()
    _index: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)
    _cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        wps: dict[WaypointId, Waypoint] = {}
        lanes: dict[LaneId, Lane] = {}
        for seg in self.segments:
            for lane in seg.lanes:
                lanes[lane.id] = lane
                for w in lane.waypoints:
                    wps[w.id] = w
        spots: dict[SpotId, Spot] = {}
        for zone in self.zones:
            for p in zone.perimeter.points:
                wps[p.id] = p
            for spot in zone.spots:
                spots[spot.id] = spot
                for w in spot.waypoints:
                    wps[w.id] = w
        cps: dict[int, WaypointId] = {}
        for c in self.checkpoints():
            cps.setdefault(c.checkpoint_id, c.waypoint_id)
        self._index.update(
            waypoints=wps,
            lanes=lanes,
            segments={s.id: s for s in self.segments},
            zones={z.id: z for z in self.zones},
            spots=spots,
            checkpoints=cps,
        )

    # ---- lookups -------------------------------------------------------------------------
    def waypoint(self, wid: WaypointId | str) -> Waypoint:
        """The lane waypoint, spot waypoint or perimeter point ``wid``."""
        key = WaypointId.parse(wid) if isinstance(wid, str) else wid
        try:
            return self._index["waypoints"][key]
        except KeyError:
            raise KeyError(f"no waypoint {key} in RNDF {self.name!r}") from None

    def has_waypoint(self, wid: WaypointId) -> bool:
        return wid in self._index["waypoints"]

    def lane(self, lid: LaneId | str) -> Lane:
        key = LaneId.parse(lid) if isinstance(lid, str) else lid
        try:
            return self._index["lanes"][key]
        except KeyError:
            raise KeyError(f"no lane {key} in RNDF {self.name!r}") from None

    def has_lane(self, lid: LaneId) -> bool:
        return lid in self._index["lanes"]

    def segment(self, sid: SegmentId) -> Segment:
        try:
            return self._index["segments"][sid]
        except KeyError:
            raise KeyError(f"no segment {sid} in RNDF {self.name!r}") from None

    def zone(self, zid: ZoneId) -> Zone:
        try:
            return self._index["zones"][zid]
        except KeyError:
            raise KeyError(f"no zone {zid} in RNDF {self.name!r}") from None

    def spot(self, sid: SpotId | str) -> Spot:
        key = SpotId.parse(sid) if isinstance(sid, str) else sid
        try:
            return self._index["spots"][key]
        except KeyError:
            raise KeyError(f"no spot {key} in RNDF {self.name!r}") from None

    def checkpoint(self, checkpoint_id: CheckpointId) -> WaypointId:
        """The waypoint of checkpoint number ``checkpoint_id``."""
        try:
            return self._index["checkpoints"][checkpoint_id]
        except KeyError:
            raise KeyError(f"no checkpoint {checkpoint_id} in RNDF {self.name!r}") from None

    def has_checkpoint(self, checkpoint_id: CheckpointId) -> bool:
        return checkpoint_id in self._index["checkpoints"]

    def is_segment_or_zone(self, number: int) -> bool:
        """True when ``number`` is a segment or zone id (MDF speed-limit ids)."""
        return number in self._index["segments"] or number in self._index["zones"]

    # ---- iterators -----------------------------------------------------------------------
    def lanes(self) -> Iterator[Lane]:
        for seg in self.segments:
            yield from seg.lanes

    def spots(self) -> Iterator[Spot]:
        for zone in self.zones:
            yield from zone.spots

    def waypoints(self) -> Iterator[Waypoint]:
        """All lane waypoints (not perimeter points or spot waypoints), in file order."""
        for lane in self.lanes():
            yield from lane.waypoints

    def all_points(self) -> Iterator[Waypoint]:
        """Every positioned point: lane waypoints, perimeter points, spot waypoints."""
        yield from self.waypoints()
        for zone in self.zones:
            yield from zone.perimeter.points
            for spot in zone.spots:
                yield from spot.waypoints

    def exits(self) -> Iterator[Exit]:
        """Lane exits then perimeter exits, in file order."""
        for lane in self.lanes():
            yield from lane.exits
        for zone in self.zones:
            yield from zone.perimeter.exits

    def stops(self) -> Iterator[WaypointId]:
        for lane in self.lanes():
            yield from lane.stops

    def checkpoints(self) -> Iterator[Checkpoint]:
        """Lane checkpoints then spot checkpoints, in file order."""
        for lane in self.lanes():
            yield from lane.checkpoints
        for spot in self.spots():
            yield from spot.checkpoints

    def counts(self) -> NetworkCounts:
        lanes = list(self.lanes())
        return NetworkCounts(
            segments=len(self.segments),
            lanes=len(lanes),
            waypoints=sum(len(la.waypoints) for la in lanes),
            zones=len(self.zones),
            spots=sum(len(z.spots) for z in self.zones),
            perimeter_points=sum(len(z.perimeter.points) for z in self.zones),
            exits=sum(1 for _ in self.exits()),
            perimeter_exits=sum(len(z.perimeter.exits) for z in self.zones),
            stops=sum(1 for _ in self.stops()),
            checkpoints=sum(1 for _ in self.checkpoints()),
            lanes_with_width=sum(1 for la in lanes if la.width_ft is not None),
        )

    # ---- derived values ------------------------------------------------------------------
    def derived(self, key: Hashable, build: Callable[[], T]) -> T:
        """A value derived from this (immutable) network, built by ``build()`` the first time
        ``key`` is asked for and kept with the network (e.g. the lane geometry,
        :func:`rndf.geometry.network_geometry`)."""
        try:
            return self._cache[key]
        except KeyError:
            value = self._cache[key] = build()
            return value


@dataclass(frozen=True, slots=True)
class SpeedLimit:
    """An MDF speed limit for a segment or zone ``id``: min/max [mph], 0 meaning undefined."""

    id: int
    min_mph: float
    max_mph: float
    line: int = field(default=0, compare=False)

    @property
    def min_mps(self) -> float | None:
        """Minimum speed [m/s], None when undefined (0 in the file)."""
        return self.min_mph * MPH_TO_MPS if self.min_mph > 0 else None

    @property
    def max_mps(self) -> float | None:
        """Maximum speed [m/s], None when undefined (0 in the file)."""
        return self.max_mph * MPH_TO_MPS if self.max_mph > 0 else None


@dataclass(frozen=True)
class Mission:
    """A parsed MDF: checkpoints to visit in order (may repeat) and speed limits.

    rndf_name: the ``RNDF`` (or Cornell's ``RNDF_name``) header value.
    checkpoint_lines: the line of each checkpoint (parallel to ``checkpoints``; not compared).
    """

    name: str
    rndf_name: str
    checkpoints: tuple[CheckpointId, ...]
    speed_limits: tuple[SpeedLimit, ...] = ()
    warnings: tuple[ParseWarning, ...] = field(default=(), compare=False)
    source: str = field(default="<string>", compare=False)
    format_version: str | None = None
    creation_date: str | None = None
    checkpoint_lines: tuple[int, ...] = field(default=(), compare=False)

    def speed_limit(self, number: int) -> SpeedLimit:
        """The speed limit of segment/zone ``number``; KeyError when the MDF gives none."""
        for s in self.speed_limits:
            if s.id == number:
                return s
        raise KeyError(f"MDF {self.name!r} has no speed limit for {number}")
