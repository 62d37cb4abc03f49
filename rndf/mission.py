"""Checking a mission (MDF) against its road network (RNDF)."""

from __future__ import annotations

from dataclasses import dataclass

from rndf.errors import ParseError, ParseWarning
from rndf.model import Mission, RoadNetwork


@dataclass(frozen=True)
class MissionCheck:
    """The result of :func:`check_mission`.

    errors: problems that make the mission unusable on this map (a checkpoint id the RNDF does
        not define); line = the MDF line.
    warnings: doubtful but usable (a speed-limit id that is neither a segment nor a zone, a
        segment/zone without a speed limit, an RNDF name that differs from the MDF's).
    """

    errors: tuple[ParseWarning, ...]
    warnings: tuple[ParseWarning, ...]

    @property
    def ok(self) -> bool:
        """True when there are no errors."""
        return not self.errors

    @property
    def problems(self) -> tuple[ParseWarning, ...]:
        """Errors then warnings."""
        return self.errors + self.warnings


def check_mission(net: RoadNetwork, mission: Mission, *, strict: bool = False) -> MissionCheck:
    """Validate ``mission`` against ``net``.

    Errors (code ``unknown_checkpoint``): an MDF checkpoint id absent from the RNDF.
    Warnings: ``unknown_speed_limit_id`` (id is not a segment or zone of the RNDF),
    ``missing_speed_limit`` (a segment or zone has no speed limit; one warning listing them),
    ``rndf_name_mismatch`` (the MDF's RNDF name differs from the RNDF's ``RNDF_name``; common
    and harmless in real files, which name the file rather than the network).

    With ``strict=True`` the first error (or, with no error, the first warning) is raised as a
    :class:`ParseError` naming the MDF file and line; otherwise the problems are returned.
    """
    errors: list[ParseWarning] = []
    warnings: list[ParseWarning] = []
    lines = mission.checkpoint_lines or (0,) * len(mission.checkpoints)
    reported: set[int] = set()
    for cid, line in zip(mission.checkpoints, lines, strict=False):
        if not net.has_checkpoint(cid) and cid not in reported:
            reported.add(cid)
            errors.append(ParseWarning(
                line, "unknown_checkpoint",
                f"checkpoint {cid} is not defined in RNDF {net.name!r}",
            ))
    limited = set()
    for s in mission.speed_limits:
        limited.add(s.id)
        if not net.is_segment_or_zone(s.id):
            warnings.append(ParseWarning(
                s.line, "unknown_speed_limit_id",
                f"speed limit for {s.id}, which is neither a segment nor a zone of "
                f"RNDF {net.name!r}",
            ))
    missing = [s.id for s in net.segments if s.id not in limited] + \
        [z.id for z in net.zones if z.id not in limited]
    if missing:
        shown = ", ".join(str(m) for m in missing[:20]) + (" ..." if len(missing) > 20 else "")
        warnings.append(ParseWarning(
            0, "missing_speed_limit",
            f"{len(missing)} segment(s)/zone(s) have no speed limit: {shown}",
        ))
    if mission.rndf_name and net.name and mission.rndf_name != net.name:
        warnings.append(ParseWarning(
            0, "rndf_name_mismatch",
            f"the MDF names RNDF {mission.rndf_name!r}, the RNDF is {net.name!r}",
        ))
    if strict and (errors or warnings):
        first = (errors or warnings)[0]
        raise ParseError(f"{first.message} [{first.code}]", file=mission.source,
                         line=first.line, code=first.code,
                         expected="a mission consistent with its RNDF")
    return MissionCheck(tuple(errors), tuple(warnings))
