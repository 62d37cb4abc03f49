"""``ShapelyCollisionChecker``: the same check as the fcl ``CollisionChecker`` with shapely
(STRtree + polygons): the side-by-side baseline of the benchmark and an independent reference
in the tests."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely

from ssti_plan.collision.model import (
    CollisionResult,
    Contact,
    PredictedObstacle,
    Trajectory,
    VehicleDims,
)
from ssti_plan.collision.sweep import _box_polygons, _inflate, swept_boxes
from ssti_plan.perception.types import FloatArray, Obstacle, ObstacleBox


def _obstacle_polygon(ob: Obstacle) -> shapely.Polygon:
    if isinstance(ob, ObstacleBox):
        return shapely.Polygon(ob.corners_xy())
    return shapely.Polygon(ob.vertices_xy)


class ShapelyCollisionChecker:
    """The same check as ``CollisionChecker`` (same swept boxes, same inflation, same space-time
    pairing of moving obstacles) done with shapely polygons and an STRtree: the baseline of the
    benchmark and an independent reference for the verdicts and distances. ``first_contact``
    holds the interval and obstacle only (time = interval start, between_samples False)."""

    def __init__(self, dims: VehicleDims | None = None, safety_margin_m: float = 0.3) -> None:
        if not (math.isfinite(safety_margin_m) and safety_margin_m >= 0.0):
            raise ValueError(f"safety_margin_m must be >= 0, got {safety_margin_m}")
        self.dims = dims or VehicleDims()
        self.safety_margin_m = float(safety_margin_m)
        self.set_obstacles()

    def set_obstacles(
        self,
        static: Sequence[Obstacle] = (),
        moving: Sequence[PredictedObstacle] = (),
        times_s: Sequence[float] | FloatArray = (),
    ) -> None:
        """Replace the obstacles (once per tick)."""
        margin = self.safety_margin_m
        self._ids = [o.id for o in static]
        self._n_static = len(static)
        self._times_s = np.asarray(times_s, dtype=float)
        plain = [_obstacle_polygon(o) for o in static]
        infl = [_obstacle_polygon(_inflate(o, margin)) for o in static]
        self._static_plain = np.array(plain, dtype=object)
        self._static_infl = np.array(infl, dtype=object)
        shapely.prepare(self._static_infl)
        self._tree = shapely.STRtree(self._static_infl)
        self._moving_plain: list[np.ndarray] = []
        self._moving_infl: list[np.ndarray] = []
        for mv in moving:
            self._ids.append(mv.id)
            for pad, out in ((0.0, self._moving_plain), (margin, self._moving_infl)):
                b = swept_boxes(mv.x_m, mv.y_m, mv.yaw_rad, mv.length_m, mv.width_m, 0.0, pad)
                out.append(_box_polygons(b))

    def check(self, traj: Trajectory) -> CollisionResult:
        """Check one trajectory (see ``CollisionChecker.check``)."""
        d = self.dims
        boxes = swept_boxes(traj.x_m, traj.y_m, traj.yaw_rad, d.length_m, d.width_m,
                            d.centre_offset_m)
        ego = _box_polygons(boxes)
        contacts: list[tuple[int, int]] = []
        min_d = math.inf
        closest: int | None = None
        if self._n_static:
            e_idx, o_idx = self._tree.query(ego, predicate="intersects")
            contacts += list(zip(e_idx.tolist(), o_idx.tolist(), strict=True))
            dist = shapely.distance(ego[:, None], self._static_plain[None, :])
            k = int(np.argmin(dist))
            min_d = float(dist.flat[k])
            closest = k % self._n_static
        n_int = len(ego)
        for j, (plain, infl) in enumerate(zip(self._moving_plain, self._moving_infl, strict=True)):
            m = min(n_int, len(plain))
            hits = np.flatnonzero(shapely.intersects(ego[:m], infl[:m]))
            contacts += [(int(k), self._n_static + j) for k in hits]
            dist = shapely.distance(ego[:m], plain[:m])
            k = int(np.argmin(dist))
            if float(dist[k]) < min_d:
                min_d = float(dist[k])
                closest = self._n_static + j
        first = None
        if contacts:
            k, ob = min(contacts)
            first = Contact(self._ids[ob], k, float(traj.t_s[k]), between_samples=False)
        return CollisionResult(
            collides=bool(contacts),
            first_contact=first,
            min_distance_m=min_d,
            closest_obstacle_id=self._ids[closest] if closest is not None else None,
            n_candidates=len(contacts),
        )
