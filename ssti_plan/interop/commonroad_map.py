"""CommonRoad lanelet networks into the planner's road network, with ``commonroad-io`` (the
``interop`` extra).

CommonRoad coordinates are already local metres (x east, y north of the scenario's own origin):
they are used as they are (a ``local_xy`` frame). Every lanelet of a drivable type is one lane
in its own direction. ``adj_left`` / ``adj_right`` with ``*_same_direction`` give the
neighbours beside it (opposing otherwise); a lane change onto a same-direction neighbour is
allowed unless the marking on that side is solid (``solid``, ``solid_solid``, ``broad_solid``,
``curb``; for ``solid_dashed`` / ``dashed_solid`` the side next to the car decides: CommonRoad
lists the left marking from the lanelet's own left, so ``dashed_solid`` on the left may be
crossed from this lanelet). Speed limits come from ``MAX_SPEED`` traffic-sign elements
[m/s] referenced by the lanelet; stop lines, traffic lights and stop signs are stops. The
mapping to the model is described in :mod:`ssti_plan.interop.lanelets`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.interop.errors import ImportFileError, MissingExtraError
from ssti_plan.interop.lanelets import (
    ImportedMap,
    LaneletKey,
    LaneletSpec,
    StopReason,
    build_network,
)

NOT_FOR_CARS = frozenset({"sidewalk", "crosswalk", "bicycleLane", "busStop", "border",
                          "restricted", "restricted_area", "parking"})
"""CommonRoad lanelet types a car does not drive on (a lanelet with any of them is left out)."""

NO_CROSSING = frozenset({"solid", "solid_solid", "broad_solid", "curb"})
"""Markings a lane change never crosses."""

STOP_SIGN_IDS = frozenset({"206", "R1-1"})
"""Stop-sign ids (Germany, USA)."""


def require_commonroad(what: str = "reading a CommonRoad scenario") -> Any:
    """The ``commonroad`` package; :class:`MissingExtraError` naming the extra when absent."""
    try:
        import commonroad
        from commonroad.common.file_reader import CommonRoadFileReader  # noqa: F401
    except ImportError:
        raise MissingExtraError("commonroad-io", what) from None
    return commonroad


def read_commonroad(path: str | Path) -> tuple[Any, Any]:
    """(scenario, planning-problem set) of a CommonRoad XML file; :class:`ImportFileError`
    naming the file when it cannot be read."""
    require_commonroad()
    import contextlib
    import io
    import logging
    import xml.etree.ElementTree as ET

    from commonroad.common.file_reader import CommonRoadFileReader

    p = Path(path)
    if not p.is_file():
        raise ImportFileError("no such file", file=str(path))
    quiet = logging.getLogger("commonroad")
    level = quiet.level
    try:
        # the reader logs notes about deprecated intersection formats: not the user's problem
        quiet.setLevel(logging.ERROR)
        with contextlib.redirect_stdout(io.StringIO()):
            return CommonRoadFileReader(str(p)).open()
    except ET.ParseError as exc:
        line = exc.position[0] if getattr(exc, "position", None) else 0
        raise ImportFileError(f"not a valid CommonRoad (XML) file: {exc}", file=str(path),
                              line=line) from None
    except Exception as exc:  # lxml and the reader raise many kinds; name the file
        line = int(getattr(exc, "lineno", 0) or 0)
        raise ImportFileError(f"commonroad-io cannot read the scenario: "
                              f"{type(exc).__name__}: {exc}", file=str(path), line=line) from None
    finally:
        quiet.setLevel(level)


def _value(x: Any) -> str:
    return str(getattr(x, "value", x))


def _can_cross(marking: Any, side: str) -> bool:
    m = _value(marking)
    if m in NO_CROSSING:
        return False
    if m == "solid_dashed":   # the solid half is on the lanelet's own side for its left bound
        return side == "right"
    if m == "dashed_solid":
        return side == "left"
    return True


def _speed_limits(network: Any) -> dict[int, float]:
    """Traffic-sign id -> the MAX_SPEED value it carries [m/s]."""
    out: dict[int, float] = {}
    for sign in network.traffic_signs:
        for el in sign.traffic_sign_elements:
            if getattr(el.traffic_sign_element_id, "name", "") == "MAX_SPEED" and \
                    el.additional_values:
                try:
                    out[sign.traffic_sign_id] = float(el.additional_values[0])
                except ValueError:
                    continue
    return out


def _stop_signs(network: Any) -> set[int]:
    return {s.traffic_sign_id for s in network.traffic_signs
            if any(_value(e.traffic_sign_element_id) in STOP_SIGN_IDS
                   for e in s.traffic_sign_elements)}


def _station(centre: np.ndarray, point: np.ndarray) -> float:
    """Arc length [m] of the centreline vertex nearest ``point``."""
    d = np.hypot(*np.diff(centre, axis=0).T)
    s = np.concatenate(([0.0], np.cumsum(d)))
    return float(s[int(np.argmin(np.hypot(*(centre - point).T)))])


def lanelet_specs(network: Any) -> list[LaneletSpec]:
    """The drivable lanelets of a CommonRoad ``LaneletNetwork`` as :class:`LaneletSpec`."""
    drivable = {ll.lanelet_id for ll in network.lanelets
                if not ({_value(t) for t in ll.lanelet_type} & NOT_FOR_CARS)}
    limits = _speed_limits(network)
    stop_signs = _stop_signs(network)
    specs: list[LaneletSpec] = []
    for ll in network.lanelets:
        if ll.lanelet_id not in drivable:
            continue
        centre = np.asarray(ll.center_vertices, dtype=float)[:, :2]
        length = float(np.hypot(*np.diff(centre, axis=0).T).sum()) if len(centre) > 1 else 0.0

        def mine(i: Any) -> LaneletKey | None:
            return str(i) if i is not None and i in drivable else None

        left = mine(ll.adj_left) if ll.adj_left_same_direction else None
        right = mine(ll.adj_right) if ll.adj_right_same_direction else None
        opposing = tuple(k for k in (
            mine(ll.adj_left) if ll.adj_left_same_direction is False else None,
            mine(ll.adj_right) if ll.adj_right_same_direction is False else None) if k)
        stops: list[tuple[float, StopReason]] = []
        stop_at = length
        if ll.stop_line is not None and ll.stop_line.start is not None:
            mid = 0.5 * (np.asarray(ll.stop_line.start, dtype=float)[:2]
                         + np.asarray(ll.stop_line.end, dtype=float)[:2])
            stop_at = _station(centre, mid)
            stops.append((stop_at, "stop_line"))
        if ll.traffic_lights:
            stops.append((stop_at, "traffic_light"))
        if set(ll.traffic_signs) & stop_signs:
            stops.append((stop_at, "stop_sign"))
        sign_limits = [limits[s] for s in ll.traffic_signs if s in limits]
        specs.append(LaneletSpec(
            key=str(ll.lanelet_id), source_id=int(ll.lanelet_id), centre_m=centre,
            left_m=np.asarray(ll.left_vertices, dtype=float)[:, :2],
            right_m=np.asarray(ll.right_vertices, dtype=float)[:, :2],
            successors=tuple(str(s) for s in ll.successor if s in drivable),
            change_left=left if left and _can_cross(ll.line_marking_left_vertices, "left")
            else None,
            change_right=right if right and _can_cross(ll.line_marking_right_vertices, "right")
            else None,
            adjacent_left=left, adjacent_right=right, opposing=opposing, stops=tuple(stops),
            speed_limit_mps=min(sign_limits) if sign_limits else None,
            subtype=",".join(sorted(_value(t) for t in ll.lanelet_type))))
    return specs


def commonroad_network(scenario: Any, source: str,
                       checkpoints_at: tuple[tuple[LaneletKey, float], ...] = ()
                       ) -> ImportedMap:
    """The :class:`ImportedMap` of a read CommonRoad scenario's lanelet network."""
    network = scenario.lanelet_network
    return build_network(
        str(scenario.scenario_id), lanelet_specs(network), source=source,
        source_format="commonroad",
        projection="CommonRoad local x/y metres, used as they are (no geodetic anchor)",
        counts={"lanelets": len(network.lanelets), "traffic_signs": len(network.traffic_signs),
                "traffic_lights": len(network.traffic_lights),
                "intersections": len(network.intersections),
                "dynamic_obstacles": len(scenario.dynamic_obstacles),
                "static_obstacles": len(scenario.static_obstacles)},
        checkpoints_at=checkpoints_at)
