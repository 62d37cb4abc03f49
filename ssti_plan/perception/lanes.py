"""Lane shapes for map fusion and the projection of points onto a lane centreline.

``LaneShape`` is the small frozen input the fusion needs from the map: a lane id, its drivable
polygon and its centreline in driving order (local metric frame). ``lane_shapes_from_network``
builds them from an ``rndf.RoadNetwork`` (see fusion docs); tests may build them directly.

Stations: ``s`` is the arc length along the centreline from its first point [m]; the first and
last segments are extended as straight lines so that a point slightly before the start or past
the end gets a negative station or one beyond ``length_m``. The lateral offset is signed, + to
the left of the driving direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from ssti_plan.perception.types import FloatArray, _frozen_array


@dataclass(frozen=True)
class LaneShape:
    """One lane as the fusion sees it.

    lane_id: the lane's id (e.g. ``"1.2"``). polygon: drivable area of the lane (shapely
    Polygon, local metres). centerline_xy: (N >= 2, 2) centreline points in driving order [m].
    opposing: ids of lanes of the same road driven the other way (may be empty; fusion also
    detects opposing lanes geometrically). same_direction: ids of adjacent lanes driven the
    same way.
    """

    lane_id: str
    polygon: shapely.Polygon
    centerline_xy: FloatArray
    opposing: tuple[str, ...] = ()
    same_direction: tuple[str, ...] = ()
    _cum_s: FloatArray = field(init=False, repr=False, compare=False)
    _seg: tuple[FloatArray, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = _frozen_array(self.centerline_xy)
        if c.ndim != 2 or c.shape[1] != 2:
            raise ValueError(
                f"LaneShape {self.lane_id!r}: centerline_xy must be (N, 2), got {c.shape}"
            )
        seg = np.hypot(*np.diff(c, axis=0).T) if len(c) > 1 else np.zeros(0)
        keep = np.concatenate(([True], seg > 1e-9)) if len(c) > 1 else np.ones(len(c), bool)
        c = _frozen_array(c[keep])
        if len(c) < 2:
            raise ValueError(
                f"LaneShape {self.lane_id!r}: centerline_xy needs at least 2 distinct points"
            )
        if not np.all(np.isfinite(c)):
            raise ValueError(f"LaneShape {self.lane_id!r}: centerline_xy must be finite")
        if not isinstance(self.polygon, shapely.Polygon | shapely.MultiPolygon) or (
            self.polygon.is_empty
        ):
            raise ValueError(f"LaneShape {self.lane_id!r}: polygon must be a non-empty Polygon")
        object.__setattr__(self, "centerline_xy", c)
        cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(c, axis=0).T))))
        cum.flags.writeable = False
        object.__setattr__(self, "_cum_s", cum)
        # per segment: start, direction, length and clip range of the foot parameter (the first
        # segment extends backwards, the last one forwards)
        a = c[:-1]
        d = c[1:] - a
        seg_len = np.hypot(d[:, 0], d[:, 1])
        lo = np.zeros_like(seg_len)
        hi = np.ones_like(seg_len)
        lo[0] = -np.inf
        hi[-1] = np.inf
        unit = d / seg_len[:, None]
        object.__setattr__(self, "_seg", (a, d, seg_len, 1.0 / seg_len**2, lo, hi, unit,
                                          np.arctan2(d[:, 1], d[:, 0])))

    @property
    def length_m(self) -> float:
        """Centreline length [m]."""
        return float(self._cum_s[-1])

    @property
    def stations_m(self) -> FloatArray:
        """Station of each centreline point [m] (read-only)."""
        return self._cum_s

    def project(self, xy: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Project points (K, 2) onto the centreline: stations s [m], signed lateral offsets
        [m] (+ left) and the centreline heading at the foot point [rad], each (K,)."""
        pts = np.atleast_2d(np.asarray(xy, dtype=float))
        a, d, seg_len, inv_len2, lo, hi, unit, seg_heading = self._seg
        wx = pts[:, 0:1] - a[:, 0]  # (K, M)
        wy = pts[:, 1:2] - a[:, 1]
        t = np.clip((wx * d[:, 0] + wy * d[:, 1]) * inv_len2, lo, hi)
        ex = wx - t * d[:, 0]
        ey = wy - t * d[:, 1]
        best = np.argmin(ex * ex + ey * ey, axis=1)
        rows = np.arange(len(pts))
        s = self._cum_s[best] + t[rows, best] * seg_len[best]
        ub = unit[best]
        lateral = ub[:, 0] * wy[rows, best] - ub[:, 1] * wx[rows, best]
        return s, lateral, seg_heading[best]

    def point_at(self, station_m: float) -> tuple[float, float, float]:
        """(x [m], y [m], heading [rad]) of the centreline at ``station_m`` (clamped)."""
        s = min(max(station_m, 0.0), self.length_m)
        i = int(min(np.searchsorted(self._cum_s, s, side="right") - 1, len(self._cum_s) - 2))
        a = self.centerline_xy[i]
        b = self.centerline_xy[i + 1]
        seg = float(self._cum_s[i + 1] - self._cum_s[i])
        f = (s - float(self._cum_s[i])) / seg
        return (
            float(a[0] + f * (b[0] - a[0])),
            float(a[1] + f * (b[1] - a[1])),
            math.atan2(float(b[1] - a[1]), float(b[0] - a[0])),
        )


def lane_from_centerline(
    lane_id: str,
    centerline_xy: FloatArray,
    width_m: float,
    opposing: tuple[str, ...] = (),
    same_direction: tuple[str, ...] = (),
) -> LaneShape:
    """A ``LaneShape`` whose polygon is the centreline buffered by half ``width_m`` with flat
    ends (for synthetic lanes and as the fallback when the map gives no polygon)."""
    if not width_m > 0.0:
        raise ValueError(f"lane {lane_id!r}: width_m must be > 0, got {width_m}")
    line = shapely.LineString(np.asarray(centerline_xy, dtype=float))
    poly = line.buffer(0.5 * width_m, cap_style="flat", join_style="round")
    if isinstance(poly, shapely.MultiPolygon):
        poly = max(poly.geoms, key=lambda g: g.area)
    return LaneShape(lane_id, poly, np.asarray(centerline_xy, dtype=float), opposing,
                     same_direction)
