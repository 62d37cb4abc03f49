"""Oriented box fit of a cluster (L-shape fit) and the extension of a partly seen box.

A planar scanner sees at most two sides of a box (an "L") and often only one (an "I", e.g. the
rear of the car ahead). The fit searches the box heading theta in [0, pi/2) and keeps the one
that maximises the *closeness* score: every point is scored by 1 / max(d, d0), d its distance to
the nearer of the two box edges of the bounding rectangle at that heading. Points on two
perpendicular sides (or one side) score high only when the rectangle is aligned with them. The
search is a coarse grid (``coarse_step_rad``) refined once around the best value
(``fine_step_rad``), for all clusters of a scan at once as one (angles x points) numpy array
(per-cluster extremes and sums by ``reduceat`` over the concatenated points).

Which extents were seen: an axis whose visible extent is below ``thin_m`` was not seen at all
(the points lie on one face). Its depth is then taken from a prior: the visible face of a
vehicle-sized object is assumed to be the rear/front face when it is at most
``max_face_as_width_m`` long (hidden depth ``prior_length_m``) and the side otherwise (hidden
depth ``prior_width_m``); small objects (face below ``small_object_m``) are assumed square. The
hidden part always extends *away from the scanner*: the visible face is the near face.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ssti_plan.perception.types import BoxFit, Cluster, FloatArray, IntArray


@dataclass(frozen=True)
class BoxFitConfig:
    """Box-fit parameters.

    coarse_step_rad, fine_step_rad: heading search steps [rad].
    closeness_floor_m: d0 of the closeness score [m] (caps one point's weight).
    thin_m: visible extent below which an axis counts as unseen [m].
    prior_length_m, prior_width_m: assumed vehicle dimensions for unseen depth [m].
    max_face_as_width_m: longest visible face still taken as a vehicle's rear/front [m].
    small_object_m: faces shorter than this belong to small objects (assumed square) [m].
    """

    coarse_step_rad: float = math.radians(3.0)
    fine_step_rad: float = math.radians(0.25)
    closeness_floor_m: float = 0.02
    thin_m: float = 0.25
    prior_length_m: float = 4.5
    prior_width_m: float = 1.8
    max_face_as_width_m: float = 2.6
    small_object_m: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "coarse_step_rad",
            "fine_step_rad",
            "closeness_floor_m",
            "thin_m",
            "prior_length_m",
            "prior_width_m",
            "max_face_as_width_m",
            "small_object_m",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"BoxFitConfig.{name} must be > 0, got {getattr(self, name)}")


def _closeness(
    x: FloatArray, y: FloatArray, thetas: FloatArray, starts: IntArray, labels: IntArray, d0: float
) -> FloatArray:
    """Closeness scores (A, K) of headings ``thetas`` ((A,) or (A, N)) for the centred points
    (x, y) (N,) of K clusters stored contiguously from ``starts`` (point labels ``labels``)."""
    th = thetas if thetas.ndim == 2 else thetas[:, None]
    c = np.cos(th)
    s = np.sin(th)
    a = c * x + s * y  # (A, N)
    b = -s * x + c * y
    a_hi = np.maximum.reduceat(a, starts, axis=1)[:, labels]
    a_lo = np.minimum.reduceat(a, starts, axis=1)[:, labels]
    b_hi = np.maximum.reduceat(b, starts, axis=1)[:, labels]
    b_lo = np.minimum.reduceat(b, starts, axis=1)[:, labels]
    da = np.minimum(a_hi - a, a - a_lo)
    db = np.minimum(b_hi - b, b - b_lo)
    d = np.maximum(np.minimum(da, db), d0)
    return np.add.reduceat(1.0 / d, starts, axis=1)


def fit_box(cluster: Cluster, config: BoxFitConfig | None = None) -> BoxFit:
    """Fit an oriented box to one cluster (see the module docstring)."""
    return fit_boxes([cluster], config)[0]


def fit_boxes(clusters: Sequence[Cluster], config: BoxFitConfig | None = None) -> list[BoxFit]:
    """Fit an oriented box to each cluster; the heading search runs for all clusters at once
    on their concatenated points."""
    cfg = config or BoxFitConfig()
    if not clusters:
        return []
    sizes = np.array([c.n_points for c in clusters], dtype=np.int64)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    labels = np.repeat(np.arange(len(clusters)), sizes)
    pts = np.concatenate([c.points_xy for c in clusters])
    origins = np.add.reduceat(pts, starts, axis=0) / sizes[:, None]
    x = pts[:, 0] - origins[labels, 0]
    y = pts[:, 1] - origins[labels, 1]
    coarse = np.arange(0.0, math.pi / 2, cfg.coarse_step_rad)
    score = _closeness(x, y, coarse, starts, labels, cfg.closeness_floor_m)
    best = coarse[np.argmax(score, axis=0)]  # (K,)
    offsets = np.arange(-cfg.coarse_step_rad, cfg.coarse_step_rad, cfg.fine_step_rad)
    fine = best[None, :] + offsets[:, None]  # (F, K)
    score = _closeness(x, y, fine[:, labels], starts, labels, cfg.closeness_floor_m)
    theta = fine[np.argmax(score, axis=0), np.arange(len(clusters))]
    theta = np.where(sizes == 1, 0.0, theta)
    c = np.cos(theta)[labels]
    s = np.sin(theta)[labels]
    a = c * x + s * y
    b = -s * x + c * y
    a0 = np.minimum.reduceat(a, starts)
    a1 = np.maximum.reduceat(a, starts)
    b0 = np.minimum.reduceat(b, starts)
    b1 = np.maximum.reduceat(b, starts)
    return [
        _finish(
            clusters[k],
            float(theta[k]),
            (float(origins[k, 0]), float(origins[k, 1])),
            (float(a0[k]), float(a1[k]), float(b0[k]), float(b1[k])),
            cfg,
        )
        for k in range(len(clusters))
    ]


def _finish(
    cluster: Cluster,
    theta: float,
    origin: tuple[float, float],
    bounds: tuple[float, float, float, float],
    cfg: BoxFitConfig,
) -> BoxFit:
    """The box of one cluster from its best heading ``theta`` and the point bounds
    (a0, a1, b0, b1) along (cos theta, sin theta) and its normal, relative to ``origin``."""
    a0, a1, b0, b1 = bounds
    c, s = math.cos(theta), math.sin(theta)
    ext_a, ext_b = a1 - a0, b1 - b0
    ma, mb = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
    vis_center = (origin[0] + c * ma - s * mb, origin[1] + s * ma + c * mb)

    seen_a = ext_a >= cfg.thin_m
    seen_b = ext_b >= cfg.thin_m
    shape = "L" if (seen_a and seen_b) else "I"
    full_a, full_b = ext_a, ext_b
    if not (seen_a and seen_b):
        face = max(ext_a, ext_b)
        if face < cfg.small_object_m:
            depth = max(face, cfg.thin_m)
        elif face <= cfg.max_face_as_width_m:
            depth = cfg.prior_length_m
        else:
            depth = cfg.prior_width_m
        if ext_a >= ext_b:
            full_b = max(depth, ext_b)
        else:
            full_a = max(depth, ext_a)

    # length axis = the longer full extent
    if full_a >= full_b:
        yaw = theta
        vis_len, vis_wid, length, width = ext_a, ext_b, full_a, full_b
    else:
        yaw = theta + math.pi / 2
        vis_len, vis_wid, length, width = ext_b, ext_a, full_b, full_a
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2
    cx, cy = extend_box_center(
        vis_center, yaw, vis_len, vis_wid, length, width, cluster.sensor_xy
    )
    return BoxFit(
        x_m=cx,
        y_m=cy,
        yaw_rad=float(yaw),
        length_m=float(length),
        width_m=float(width),
        visible_length_m=float(vis_len),
        visible_width_m=float(vis_wid),
        shape=shape,
        n_points=cluster.n_points,
        visible_center_xy=vis_center,
        cluster=cluster,
    )


def extend_box_center(
    visible_center_xy: tuple[float, float],
    yaw_rad: float,
    visible_length_m: float,
    visible_width_m: float,
    length_m: float,
    width_m: float,
    sensor_xy: tuple[float, float],
) -> tuple[float, float]:
    """Centre [m] of a box of extents (length_m, width_m) at ``yaw_rad`` that keeps the near
    faces of the visible rectangle (centre ``visible_center_xy``, extents visible_length_m x
    visible_width_m) and grows away from the scanner at ``sensor_xy``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = sensor_xy[0] - visible_center_xy[0]
    ry = sensor_xy[1] - visible_center_xy[1]
    sa = c * rx + s * ry  # scanner position along the length axis, box frame
    sb = -s * rx + c * ry
    grow_a = max(length_m - visible_length_m, 0.0) * 0.5
    grow_b = max(width_m - visible_width_m, 0.0) * 0.5
    da = -grow_a if sa > 0.0 else grow_a  # move the centre away from the scanner
    db = -grow_b if sb > 0.0 else grow_b
    return (
        visible_center_xy[0] + c * da - s * db,
        visible_center_xy[1] + s * da + c * db,
    )
