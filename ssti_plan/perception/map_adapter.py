"""Adapter from the ``rndf`` road network to the fusion's ``LaneShape`` / ``LaneMap``.

Lane polygons, centrelines and the same-direction / opposing relations come from
``rndf.network_geometry(net)`` (computed once per network and cached on it). Lanes whose
centreline has fewer than two distinct points (one-waypoint lanes) have no direction and are
skipped; their ids are listed in ``MapLanes.skipped``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

import rndf
from rndf import network_geometry
from ssti_plan.perception.fusion import LaneMap
from ssti_plan.perception.lanes import LaneShape


@dataclass(frozen=True)
class MapLanes:
    """The lane shapes of a network and the lanes that could not be converted. Iterates (and
    indexes) like the tuple of lane shapes, so it can be handed to ``LaneMap`` directly."""

    lanes: tuple[LaneShape, ...]
    skipped: tuple[str, ...]

    def __iter__(self) -> Iterator[LaneShape]:
        return iter(self.lanes)

    def __len__(self) -> int:
        return len(self.lanes)

    def __getitem__(self, index: int) -> LaneShape:
        return self.lanes[index]


def lane_shapes_from_network(
    net: rndf.RoadNetwork, default_lane_width_m: float = 3.66
) -> MapLanes:
    """``LaneShape`` for every lane of ``net`` (local metric frame of the network)."""
    geo = network_geometry(net, default_lane_width_m)
    shapes: list[LaneShape] = []
    skipped: list[str] = []
    for lg in geo.lanes():
        c = np.asarray(lg.centerline_m, dtype=float)
        distinct = c.shape[0] >= 2 and bool(np.any(np.hypot(*np.diff(c, axis=0).T) > 1e-9))
        if not distinct or lg.polygon.is_empty:
            skipped.append(str(lg.lane_id))
            continue
        nb = geo.neighbors(lg.lane_id)
        shapes.append(
            LaneShape(
                lane_id=str(lg.lane_id),
                polygon=lg.polygon,
                centerline_xy=c,
                opposing=tuple(str(x) for x in nb.opposing),
                same_direction=tuple(str(x) for x in nb.same_direction),
            )
        )
    return MapLanes(tuple(shapes), tuple(skipped))


def lane_map_from_network(
    net: rndf.RoadNetwork,
    default_lane_width_m: float = 3.66,
    neighbour_radius_m: float = 12.0,
    approach_speed_mps: float = 0.5,
) -> LaneMap:
    """A ``LaneMap`` (STRtree built once) over the lanes of ``net``."""
    shapes = lane_shapes_from_network(net, default_lane_width_m)
    return LaneMap(shapes.lanes, neighbour_radius_m, approach_speed_mps)
