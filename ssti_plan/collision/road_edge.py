"""The road-edge check: every swept footprint of a trajectory inside the drivable region."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from ssti_plan.collision.model import Trajectory, VehicleDims
from ssti_plan.collision.sweep import _box_polygons, swept_boxes


@dataclass(frozen=True)
class RoadEdgeResult:
    """Result of ``RoadEdgeChecker.check``.

    inside: every swept footprint lies inside the drivable region. first_exit_index: the
    first interval whose swept footprint leaves it (-1 when ``inside``). first_exit_time_s: its
    start time [s] (inf when ``inside``). outside_area_m2: area of that swept footprint outside
    the region [m^2] (0 when ``inside``).
    """

    inside: bool
    first_exit_index: int
    first_exit_time_s: float
    outside_area_m2: float


class RoadEdgeChecker:
    """Footprint-inside-drivable-region check (shapely prepared geometry, built once per map or
    per tick). The swept boxes are those of ``CollisionChecker`` (so between-sample excursions
    are caught too); ``margin_m`` shrinks the region (keep this far from the edge)."""

    def __init__(
        self, drivable: shapely.Polygon | shapely.MultiPolygon, dims: VehicleDims | None = None,
        margin_m: float = 0.0,
    ) -> None:
        if drivable.is_empty or not drivable.is_valid:
            raise ValueError("RoadEdgeChecker: the drivable region must be a valid, non-empty "
                             "polygon")
        if margin_m < 0.0:
            raise ValueError(f"RoadEdgeChecker.margin_m must be >= 0, got {margin_m}")
        self.dims = dims or VehicleDims()
        region = drivable.buffer(-margin_m, join_style="mitre") if margin_m > 0 else drivable
        self._region = region
        shapely.prepare(self._region)

    def check(self, traj: Trajectory) -> RoadEdgeResult:
        """Check one trajectory."""
        d = self.dims
        boxes = swept_boxes(traj.x_m, traj.y_m, traj.yaw_rad, d.length_m, d.width_m,
                            d.centre_offset_m)
        polys = _box_polygons(boxes)
        ok = shapely.contains(self._region, polys)
        if bool(ok.all()):
            return RoadEdgeResult(True, -1, math.inf, 0.0)
        k = int(np.flatnonzero(~ok)[0])
        outside = float(shapely.difference(polys[k], self._region).area)
        return RoadEdgeResult(False, k, float(traj.t_s[k]), outside)
