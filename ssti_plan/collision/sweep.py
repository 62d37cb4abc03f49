"""Footprints swept over a trajectory's intervals as oriented boxes (the geometry every checker
shares), obstacle inflation by the safety margin, and the boxes as shapely polygons.

How a contact *between* samples is caught (swept boxes): between samples k and k+1 the vehicle
pose is interpolated linearly in (x, y, yaw). Each interval is covered by one oriented box at
the mean heading that contains the footprints at fractions 0, 1/2 and 1 of the interval, padded
by ``r_max * dyaw**2 / 32`` (``r_max``: largest rear-axle-to-corner distance). That pad bounds
how far any corner's path can bulge beyond the piecewise-linear path through the three poses
(the second derivative of a corner's projection on a fixed axis is at most r_max dyaw**2, and
linear interpolation at spacing 1/2 errs by at most h**2/8 times that), so the box contains the
whole swept footprint: no contact between samples is missed. The cover is conservative by about
(L/2) sin(|dyaw|/2) laterally when the heading changes; keep dyaw per sample small (it is for
normal driving at 10 Hz) for tight clearances.

Moving obstacles are predicted on the tick's time grid and swept the same way per interval.
The safety margin inflates the obstacles (boxes grow by the margin on every side; polygons are
offset with mitred corners).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ssti_plan.collision.model import Trajectory, VehicleDims
from ssti_plan.perception.types import (
    FloatArray,
    Obstacle,
    ObstacleBox,
    ObstaclePolygon,
    box_corners_xy,
)

_FLIP_B = np.array([1.0, -1.0])  # the f = 1 footprint centre is turned the other way


def swept_boxes(
    x_m: FloatArray,
    y_m: FloatArray,
    yaw_rad: FloatArray,
    length_m: float,
    width_m: float,
    centre_offset_m: float = 0.0,
    pad_m: float = 0.0,
) -> FloatArray:
    """Oriented boxes (..., K, 5) = (cx, cy, yaw, length, width) covering the footprint swept
    over each interval of the poses (x, y, yaw) (..., N) (K = N - 1; K = 1 for a single pose).

    The footprint is a length x width box whose centre is ``centre_offset_m`` ahead of the
    pose point, grown by ``pad_m`` on every side. See the module docstring for why the cover is
    complete under linear (x, y, yaw) interpolation."""
    boxes, _, _ = _swept(x_m, y_m, yaw_rad, length_m, width_m, centre_offset_m, pad_m)
    return boxes


def _swept(
    x_m: FloatArray,
    y_m: FloatArray,
    yaw_rad: FloatArray,
    length_m: float,
    width_m: float,
    centre_offset_m: float,
    pad_m: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``swept_boxes`` plus the cosine and sine of each box's yaw (..., K).

    Along the mid heading (axis a) and across it (axis b) the cover spans, per axis, the
    footprint extents at f = 0 and f = 1 (centres P0, P1, half extents E, the footprint turned
    by -/+ dyaw/2) and at f = 1/2 (centre M, half extents H, not turned); both axes are
    evaluated together in (2, ..., K) arrays."""
    x = np.asarray(x_m, dtype=float)
    y = np.asarray(y_m, dtype=float)
    yaw = np.asarray(yaw_rad, dtype=float)
    if x.shape[-1] == 1:
        x, y, yaw = (np.repeat(v, 2, axis=-1) for v in (x, y, yaw))
    dyaw = np.remainder((yaw[..., 1:] - yaw[..., :-1]) + math.pi, 2.0 * math.pi) - math.pi
    half = 0.5 * dyaw
    mid = yaw[..., :-1] + half
    c = np.cos(mid)
    s = np.sin(mid)
    hl = 0.5 * length_m + pad_m
    hw = 0.5 * width_m + pad_m
    ch = np.cos(half)
    sn = np.sin(half)
    sh = np.abs(sn)
    dx = x[..., 1:] - x[..., :-1]
    dy = y[..., 1:] - y[..., :-1]
    off = centre_offset_m
    # the rear axle's displacement along (a) and across (b) the mid heading
    shape2 = (2,) + dyaw.shape
    end = np.empty(shape2)
    np.multiply(c, dx, out=end[0])
    end[0] += s * dy
    np.multiply(c, dy, out=end[1])
    end[1] -= s * dx
    p0 = np.empty(shape2)  # footprint centre at f = 0
    np.multiply(ch, off, out=p0[0])
    np.multiply(sn, -off, out=p0[1])
    col = (2,) + (1,) * dyaw.ndim  # per-axis constants broadcast over (..., K)
    p1 = end + p0 * _FLIP_B.reshape(col)  # at f = 1: end + (off ch, off sn)
    ext = np.empty(shape2)  # half extents at f = 0 and 1
    np.multiply(ch, hl, out=ext[0])
    ext[0] += hw * sh
    np.multiply(sh, hl, out=ext[1])
    ext[1] += hw * ch
    mid_c = 0.5 * end
    mid_c[0] += off  # centre at f = 1/2
    hm = np.array([hl, hw]).reshape(col)  # half extents at f = 1/2
    lo = np.minimum(np.minimum(p0, p1) - ext, mid_c - hm)
    hi = np.maximum(np.maximum(p0, p1) + ext, mid_c + hm)
    r_max = math.hypot(abs(off) + hl, hw)
    bulge2 = (r_max / 16.0) * dyaw * dyaw  # twice the bulge pad (module docstring)
    am, bm = 0.5 * (lo + hi)
    size = hi - lo
    out = np.empty(dyaw.shape + (5,))
    out[..., 0] = x[..., :-1] + c * am - s * bm
    out[..., 1] = y[..., :-1] + s * am + c * bm
    out[..., 2] = mid
    out[..., 3] = size[0] + bulge2
    out[..., 4] = size[1] + bulge2
    return out, c, s


def _footprint_at(
    traj: Trajectory, dims: VehicleDims, k: int, f: float
) -> tuple[float, float, float]:
    """Centre (x, y) and yaw of the footprint at fraction f of interval k."""
    n = traj.n
    k1 = min(k + 1, n - 1)
    dyaw = math.remainder(float(traj.yaw_rad[k1] - traj.yaw_rad[k]), 2.0 * math.pi)
    yaw = float(traj.yaw_rad[k]) + f * dyaw
    x = float(traj.x_m[k] + f * (traj.x_m[k1] - traj.x_m[k]))
    y = float(traj.y_m[k] + f * (traj.y_m[k1] - traj.y_m[k]))
    return (x + dims.centre_offset_m * math.cos(yaw), y + dims.centre_offset_m * math.sin(yaw),
            yaw)


def _inflate(obstacle: Obstacle, margin_m: float) -> Obstacle:
    """The obstacle grown by ``margin_m`` on every side (mitred corners)."""
    if margin_m <= 0.0:
        return obstacle
    if isinstance(obstacle, ObstacleBox):
        return ObstacleBox(
            obstacle.id, obstacle.x_m, obstacle.y_m, obstacle.yaw_rad,
            obstacle.length_m + 2.0 * margin_m, obstacle.width_m + 2.0 * margin_m,
            obstacle.vx_mps, obstacle.vy_mps,
        )
    grown = shapely.Polygon(obstacle.vertices_xy).buffer(margin_m, join_style="mitre")
    return ObstaclePolygon(obstacle.id, np.asarray(grown.exterior.coords)[:-1],
                           obstacle.vx_mps, obstacle.vy_mps)

def _box_polygons(boxes: FloatArray) -> np.ndarray:
    """shapely polygons of boxes (K, 5)."""
    return shapely.polygons(
        box_corners_xy(boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3], boxes[:, 4])
    )
