"""Identifiers of RNDF elements: ``M``, ``M.N`` and ``M.N.P`` (1-based, as the DARPA spec says).

Ids are small immutable named tuples rather than dataclasses: tens of thousands are created per
file, they are hashed constantly by routing, and tuples compare (order) and hash fast.
``str(WaypointId(1, 2, 3)) == "1.2.3"``; ``WaypointId.parse("1.2.3")`` is the inverse.

A perimeter point of zone ``Z`` has the waypoint id ``Z.0.k``; a parking-spot waypoint is
``Z.S.k`` (zone ``Z``, spot ``S``); a lane waypoint is ``M.N.P`` (segment ``M``, lane ``N``).
"""

from __future__ import annotations

from typing import NamedTuple

from rndf.errors import ParseError

SegmentId = int
"""A segment number ``M`` (> 0)."""
ZoneId = int
"""A zone number (> 0); segments and zones share one number space."""
CheckpointId = int
"""A checkpoint number (> 0), as referenced by MDF missions."""


def _ints(text: str, parts: int, what: str, allow_zero_middle: bool = False) -> tuple[int, ...]:
    pieces = text.split(".")
    if len(pieces) != parts or not all(p.isdigit() and p.isascii() and len(p) <= 9
                                       for p in pieces):
        raise ParseError(
            f"malformed {what} id {text!r}",
            text=text,
            expected=f"{what} id of the form {'.'.join('MNP'[:parts])} with positive integers",
        )
    values = tuple(int(p) for p in pieces)
    for i, v in enumerate(values):
        if v == 0 and not (allow_zero_middle and i == 1):
            raise ParseError(
                f"malformed {what} id {text!r}: ids are 1-based",
                text=text,
                expected=f"{what} id with positive integers",
            )
    return values


class LaneId(NamedTuple):
    """A lane ``segment.lane`` (e.g. ``"1.2"``)."""

    segment: int
    lane: int

    def __str__(self) -> str:
        return f"{self.segment}.{self.lane}"

    @classmethod
    def parse(cls, text: str) -> LaneId:
        """Parse ``"M.N"``; raises :class:`ParseError` (a ``ValueError``) when malformed."""
        a, b = _ints(text, 2, "lane")
        return cls(a, b)


class SpotId(NamedTuple):
    """A parking spot ``zone.spot`` (e.g. ``"14.1"``)."""

    zone: int
    spot: int

    def __str__(self) -> str:
        return f"{self.zone}.{self.spot}"

    @classmethod
    def parse(cls, text: str) -> SpotId:
        """Parse ``"Z.S"``; raises :class:`ParseError` (a ``ValueError``) when malformed."""
        a, b = _ints(text, 2, "spot")
        return cls(a, b)


class WaypointId(NamedTuple):
    """A waypoint ``a.b.c``: lane waypoint, spot waypoint (``zone.spot.k``) or perimeter
    point (``zone.0.k``)."""

    a: int
    b: int
    c: int

    def __str__(self) -> str:
        return f"{self.a}.{self.b}.{self.c}"

    @classmethod
    def parse(cls, text: str) -> WaypointId:
        """Parse ``"1.2.3"`` (``"14.0.2"`` for a perimeter point); raises :class:`ParseError`."""
        a, b, c = _ints(text, 3, "waypoint", allow_zero_middle=True)
        return cls(a, b, c)

    @property
    def is_perimeter(self) -> bool:
        """True for a zone perimeter point ``Z.0.k``."""
        return self.b == 0

    @property
    def parent(self) -> LaneId:
        """The lane id ``a.b`` (for a spot waypoint this is the spot's ``zone.spot``)."""
        return LaneId(self.a, self.b)

    @property
    def lane_id(self) -> LaneId:
        """The lane ``a.b`` this waypoint id belongs to (meaningless for zone points)."""
        return LaneId(self.a, self.b)

    @property
    def spot_id(self) -> SpotId:
        """The spot ``a.b`` this id belongs to when it names a parking-spot waypoint."""
        return SpotId(self.a, self.b)


PerimeterPointId = WaypointId
"""A perimeter point ``zone.0.k`` (a :class:`WaypointId` with ``b == 0``)."""
