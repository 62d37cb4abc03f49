"""Oriented box fit of a cluster (L-shape fit) and the extension of a partly seen box.

A planar scanner sees at most two sides of a box (an "L") and often only one (an "I", e.g. the
rear of the car ahead). The fit searches the box heading theta in [0, pi/2) and keeps the one
that maximises the *closeness* score: every point is scored by 1 / max(d, d0), d its distance to
the nearer of the two box edges of the bounding rectangle at that heading. Points on two
perpendicular sides (or one side) score high only when the rectangle is aligned with them. The
search is a coarse grid (``coarse_step_rad``) refined once around the best value
(``fine_step_rad``), for all clusters of a scan at once as one (angles x points) numpy array
(per-cluster extremes and sums by ``reduceat`` over the concatenated points). The closeness
maximum is sensitive to noise (a few points exactly on an edge can outweigh the rest), so the
heading is then refined by least squares: points are split between the two sides and the
heading of two perpendicular lines through them is solved in closed form.

Ends: the far end of each visible side lies between its last hit and the neighbouring beam
that missed; the fit moves it half-way to where that beam crosses the side's line (at most
``max_end_gap_m``). On a side seen at a grazing angle that gap is long, and ignoring it shortens
the side by up to a beam spacing over the sine of the incidence angle.

Which extents were seen: an axis whose visible extent is below ``thin_m`` was not seen at all
(the points lie on one face), and neither was a side with fewer than ``min_side_points``
points or whose beams hit it more than
``max_side_spacing_m`` apart (seen at a grazing angle, too sparsely to measure its length). Its depth is then taken from a prior: the visible face of a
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

from controllers import wrap_angle_rad
from ssti_plan.perception.types import BoxFit, Cluster, FloatArray, IntArray


@dataclass(frozen=True)
class BoxFitConfig:
    """Box-fit parameters.

    coarse_step_rad, fine_step_rad: heading search steps [rad] (fine 0: no fine search).
    closeness_floor_m: d0 of the closeness score [m] (caps one point's weight).
    thin_m: visible extent below which an axis counts as unseen [m].
    prior_length_m, prior_width_m: assumed vehicle dimensions for unseen depth [m].
    max_face_as_width_m: longest visible face still taken as a vehicle's rear/front [m].
    small_object_m: faces shorter than this belong to small objects (assumed square) [m].
    max_end_gap_m: largest extension of a side's end towards the neighbouring beam [m].
    max_side_spacing_m: a side whose beams hit it farther apart than this does not count as
    seen [m].
    refine_passes: least-squares refinements of the heading after the search (0: none).
    min_side_points: a side with fewer points does not count as seen.
    """

    coarse_step_rad: float = math.radians(5.0)
    fine_step_rad: float = math.radians(1.0)
    closeness_floor_m: float = 0.02
    thin_m: float = 0.25
    prior_length_m: float = 4.5
    prior_width_m: float = 1.8
    max_face_as_width_m: float = 2.6
    small_object_m: float = 1.0
    max_end_gap_m: float = 0.5
    max_side_spacing_m: float = 0.8
    refine_passes: int = 2
    min_side_points: int = 3

    def __post_init__(self) -> None:
        if self.fine_step_rad < 0.0:
            raise ValueError(f"BoxFitConfig.fine_step_rad must be >= 0, got {self.fine_step_rad}")
        if self.refine_passes < 0:
            raise ValueError(f"BoxFitConfig.refine_passes must be >= 0, got {self.refine_passes}")
        for name in (
            "coarse_step_rad",
            "closeness_floor_m",
            "thin_m",
            "prior_length_m",
            "prior_width_m",
            "max_face_as_width_m",
            "small_object_m",
            "max_end_gap_m",
            "max_side_spacing_m",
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
    sizes = np.diff(np.append(starts, a.shape[1]))
    a_hi = np.repeat(np.maximum.reduceat(a, starts, axis=1), sizes, axis=1)
    a_lo = np.repeat(np.minimum.reduceat(a, starts, axis=1), sizes, axis=1)
    b_hi = np.repeat(np.maximum.reduceat(b, starts, axis=1), sizes, axis=1)
    b_lo = np.repeat(np.minimum.reduceat(b, starts, axis=1), sizes, axis=1)
    da = np.minimum(a_hi - a, a - a_lo)
    db = np.minimum(b_hi - b, b - b_lo)
    d = np.maximum(np.minimum(da, db), d0)
    return np.add.reduceat(1.0 / d, starts, axis=1)


def _refine_heading(
    x: FloatArray,
    y: FloatArray,
    theta: FloatArray,
    starts: IntArray,
    labels: IntArray,
    sensor: FloatArray,
) -> FloatArray:
    """Least-squares refinement of the headings (K,): each point is assigned to the nearer
    of the two sides of its cluster's rectangle at ``theta`` that face the scanner (``sensor``
    (K, 2), relative to the cluster centroids), the side along u or the side along n (the far
    bounds are set by the ends of the visible sides and carry no side); the heading minimising
    the squared distances of the points to two perpendicular lines is 0.5 atan2(2 q, p - r)
    for D = [[p, q], [q, r]] = C_u - C_n, the scatter matrices of the two groups (closed form:
    the normal of the u-side is D's eigenvector of the smallest eigenvalue)."""
    c = np.cos(theta)[labels]
    s = np.sin(theta)[labels]
    a = c * x + s * y
    b = -s * x + c * y
    a_hi = np.maximum.reduceat(a, starts)[labels]
    a_lo = np.minimum.reduceat(a, starts)[labels]
    b_hi = np.maximum.reduceat(b, starts)[labels]
    b_lo = np.minimum.reduceat(b, starts)[labels]
    ct = np.cos(theta)
    st = np.sin(theta)
    sen_a = (ct * sensor[:, 0] + st * sensor[:, 1])[labels]
    sen_b = (-st * sensor[:, 0] + ct * sensor[:, 1])[labels]
    a_side = np.where(sen_a < 0.5 * (a_lo + a_hi), a_lo, a_hi)
    b_side = np.where(sen_b < 0.5 * (b_lo + b_hi), b_lo, b_hi)
    on_u = np.abs(b - b_side) <= np.abs(a - a_side)  # on the side along u (constant b)
    grp = 2 * labels + (~on_u)
    m = 2 * theta.size
    cnt = np.bincount(grp, minlength=m).astype(float)
    sx = np.bincount(grp, x, m)
    sy = np.bincount(grp, y, m)
    sxx = np.bincount(grp, x * x, m)
    sxy = np.bincount(grp, x * y, m)
    syy = np.bincount(grp, y * y, m)
    safe = np.maximum(cnt, 1.0)
    cxx = sxx - sx * sx / safe
    cxy = sxy - sx * sy / safe
    cyy = syy - sy * sy / safe
    p = cxx[0::2] - cxx[1::2]
    q = cxy[0::2] - cxy[1::2]
    r = cyy[0::2] - cyy[1::2]
    refined = 0.5 * np.arctan2(2.0 * q, p - r)
    # keep the search result where the refinement is degenerate (e.g. a single point)
    ok = (np.abs(p - r) + np.abs(q)) > 1e-12
    # the refined axis may come out as the other box axis: bring it next to theta (mod pi/2)
    d = np.remainder(refined - theta + math.pi / 4, math.pi / 2) - math.pi / 4
    return np.where(ok, theta + d, theta)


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
    if cfg.fine_step_rad > 0.0:
        offsets = np.arange(-cfg.coarse_step_rad, cfg.coarse_step_rad, cfg.fine_step_rad)
        fine = best[None, :] + offsets[:, None]  # (F, K)
        score = _closeness(x, y, fine[:, labels], starts, labels, cfg.closeness_floor_m)
        theta = fine[np.argmax(score, axis=0), np.arange(len(clusters))]
    else:
        theta = best
    sensor = np.array([c.sensor_xy for c in clusters]) - origins
    for _ in range(cfg.refine_passes):
        theta = _refine_heading(x, y, theta, starts, labels, sensor)
    theta = np.where(sizes == 1, 0.0, np.mod(theta, math.pi / 2))
    c = np.cos(theta)[labels]
    s = np.sin(theta)[labels]
    a = c * x + s * y
    b = -s * x + c * y
    a0 = np.minimum.reduceat(a, starts)
    a1 = np.maximum.reduceat(a, starts)
    b0 = np.minimum.reduceat(b, starts)
    b1 = np.maximum.reduceat(b, starts)
    # points on the scanner-facing side along u (constant b) and along n, per cluster
    ct, st = np.cos(theta), np.sin(theta)
    sen_a = ct * sensor[:, 0] + st * sensor[:, 1]
    sen_b = ct * sensor[:, 1] - st * sensor[:, 0]
    a_side = np.where(sen_a < 0.5 * (a0 + a1), a0, a1)[labels]
    b_side = np.where(sen_b < 0.5 * (b0 + b1), b0, b1)[labels]
    on_u = np.abs(b - b_side) <= np.abs(a - a_side)
    n_u = np.bincount(labels, weights=on_u, minlength=len(clusters)).astype(np.int64)
    n_n = sizes - n_u
    return [
        _finish(
            clusters[k],
            float(theta[k]),
            (float(origins[k, 0]), float(origins[k, 1])),
            (float(a0[k]), float(a1[k]), float(b0[k]), float(b1[k])),
            (int(n_u[k]), int(n_n[k])),
            cfg,
        )
        for k in range(len(clusters))
    ]


def _finish(
    cluster: Cluster,
    theta: float,
    origin: tuple[float, float],
    bounds: tuple[float, float, float, float],
    side_counts: tuple[int, int],
    cfg: BoxFitConfig,
) -> BoxFit:
    """The box of one cluster from its best heading ``theta``, the point bounds
    (a0, a1, b0, b1) along u = (cos theta, sin theta) and its normal n, relative to
    ``origin``, and the numbers of points on the scanner-facing sides along u and along n."""
    c, s = math.cos(theta), math.sin(theta)
    lo_hi = list(bounds)
    # grow direction per axis (+1: towards the high bound), None: away from the scanner
    grow: list[float | None] = [None, None]
    cut = [False, False]  # an occluded end lies on a side along this axis
    if cluster.n_points >= 2:
        lo_hi, ends = _ends(cluster, theta, origin, lo_hi, cfg)
        for along, direction, occluded in ends:
            if occluded:
                cut[along] = True
                grow[along] = direction if grow[along] is None else 0.0
    a0, a1, b0, b1 = lo_hi
    ext_a, ext_b = a1 - a0, b1 - b0
    ma, mb = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
    vis_center = (origin[0] + c * ma - s * mb, origin[1] + s * ma + c * mb)

    # a side seen at a grazing angle gives no reliable extent: the beams cross it sparsely
    # (spacing along the side = range * beam step / sine of the incidence angle)
    rx, ry = vis_center[0] - cluster.sensor_xy[0], vis_center[1] - cluster.sensor_xy[1]
    rn = math.hypot(rx, ry)
    step = rn * cluster.beam_step_rad
    sin_a = abs(-s * rx + c * ry) / rn if rn > 0.0 else 1.0  # incidence on the side along a
    sin_b = abs(c * rx + s * ry) / rn if rn > 0.0 else 1.0
    n_on_a, n_on_b = side_counts
    seen_a = (ext_a >= cfg.thin_m and step <= cfg.max_side_spacing_m * sin_a and not cut[0]
              and n_on_a >= cfg.min_side_points)
    seen_b = (ext_b >= cfg.thin_m and step <= cfg.max_side_spacing_m * sin_b and not cut[1]
              and n_on_b >= cfg.min_side_points)
    shape = "L" if (seen_a and seen_b) else "I"
    full_a, full_b = ext_a, ext_b
    if not (seen_a and seen_b):
        face_is_a = seen_a if (seen_a or seen_b) else ext_a >= ext_b
        face = ext_a if face_is_a else ext_b
        if cut[0 if face_is_a else 1]:
            face = max(face, cfg.prior_width_m)  # part of the face is hidden
        if face < cfg.small_object_m:
            depth = max(face, cfg.thin_m)
        elif face <= cfg.max_face_as_width_m:
            depth = cfg.prior_length_m
        else:
            depth = cfg.prior_width_m
        if face_is_a:
            full_a, full_b = face, max(depth, ext_b)
        else:
            full_a, full_b = max(depth, ext_a), face

    # world grow directions of the a and b axes
    sen_a = -(c * rx + s * ry)  # scanner position along u relative to the visible centre
    sen_b = -(-s * rx + c * ry)
    sign_a = grow[0] if grow[0] is not None else (-1.0 if sen_a > 0.0 else 1.0)
    sign_b = grow[1] if grow[1] is not None else (-1.0 if sen_b > 0.0 else 1.0)
    dir_a = (sign_a * c, sign_a * s)
    dir_b = (-sign_b * s, sign_b * c)

    # length axis = the longer full extent
    if full_a >= full_b:
        yaw = theta
        vis_len, vis_wid, length, width = ext_a, ext_b, full_a, full_b
        len_seen, wid_seen, dir_len, dir_wid = seen_a, seen_b, dir_a, dir_b
    else:
        yaw = theta + math.pi / 2
        vis_len, vis_wid, length, width = ext_b, ext_a, full_b, full_a
        len_seen, wid_seen, dir_len, dir_wid = seen_b, seen_a, dir_b, dir_a
    yaw = wrap_angle_rad(yaw, math.pi)
    cx, cy = extend_box_center(vis_center, vis_len, vis_wid, length, width, dir_len, dir_wid)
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
        length_seen=len_seen,
        width_seen=wid_seen,
        grow_length_xy=dir_len,
        grow_width_xy=dir_wid,
        cluster=cluster,
    )


def _ends(
    cluster: Cluster,
    theta: float,
    origin: tuple[float, float],
    bounds: list[float],
    cfg: BoxFitConfig,
) -> tuple[list[float], list[tuple[int, float, bool]]]:
    """The two far ends of the visible outline (first and last point in beam order).

    For each end: the axis its side runs along (0: u, 1: n), the direction of the end along
    that axis (+1: at the high bound) and whether it is occluded. A free end is moved half-way
    towards where the neighbouring beam (which missed the object) crosses the side's line: the
    true end lies somewhere in between, and on a side seen at a grazing angle that interval is
    long. Returns the updated bounds [a0, a1, b0, b1] and the two ends."""
    c, s = math.cos(theta), math.sin(theta)
    lo_hi = list(bounds)
    sx = cluster.sensor_xy[0] - origin[0]
    sy = cluster.sensor_xy[1] - origin[1]
    sen = (c * sx + s * sy, -s * sx + c * sy)
    out: list[tuple[int, float, bool]] = []
    for row, nxt, turn, occluded in (
        (0, 1, -cluster.beam_step_rad, cluster.start_occluded),
        (-1, -2, cluster.beam_step_rad, cluster.end_occluded),
    ):
        px = float(cluster.points_xy[row, 0]) - origin[0]
        py = float(cluster.points_xy[row, 1]) - origin[1]
        qx = float(cluster.points_xy[nxt, 0]) - origin[0]
        qy = float(cluster.points_xy[nxt, 1]) - origin[1]
        pt = (c * px + s * py, -s * px + c * py)
        qt = (c * qx + s * qy, -s * qx + c * qy)
        # the side the end point lies on runs along the step to its neighbouring point (at a
        # corner the nearest bounding line would be ambiguous)
        along = 0 if abs(pt[0] - qt[0]) >= abs(pt[1] - qt[1]) else 1
        fixed_axis = 1 - along  # the side is the line {coord[fixed_axis] = bound}
        lo_f, hi_f = 2 * fixed_axis, 2 * fixed_axis + 1
        side = lo_f if abs(pt[fixed_axis] - lo_hi[lo_f]) <= abs(pt[fixed_axis] - lo_hi[hi_f]) \
            else hi_f
        lo_i, hi_i = 2 * along, 2 * along + 1
        end = pt[along]
        at_hi = abs(end - lo_hi[hi_i]) <= abs(end - lo_hi[lo_i])
        out.append((along, 1.0 if at_hi else -1.0, occluded))
        if occluded or turn == 0.0:
            continue
        rx, ry = pt[0] - sen[0], pt[1] - sen[1]
        ct, st = math.cos(turn), math.sin(turn)
        d = (ct * rx - st * ry, st * rx + ct * ry)  # the neighbouring beam's direction
        if abs(d[fixed_axis]) < 1e-12:
            continue
        t = (lo_hi[side] - sen[fixed_axis]) / d[fixed_axis]
        if t <= 0.0:
            continue
        reach = sen[along] + t * d[along]
        if at_hi and reach > end:
            lo_hi[hi_i] = max(lo_hi[hi_i], end + min(0.5 * (reach - end), cfg.max_end_gap_m))
        elif not at_hi and reach < end:
            lo_hi[lo_i] = min(lo_hi[lo_i], end - min(0.5 * (end - reach), cfg.max_end_gap_m))
    return lo_hi, out


def extend_box_center(
    visible_center_xy: tuple[float, float],
    visible_length_m: float,
    visible_width_m: float,
    length_m: float,
    width_m: float,
    grow_length_xy: tuple[float, float],
    grow_width_xy: tuple[float, float],
) -> tuple[float, float]:
    """Centre [m] of a box of extents (length_m, width_m) that contains the visible rectangle
    (centre ``visible_center_xy``, extents visible_length_m x visible_width_m) flush with its
    seen faces, the hidden part lying along the world vectors ``grow_length_xy`` /
    ``grow_width_xy`` (zero vector: grow symmetrically)."""
    ga = max(length_m - visible_length_m, 0.0) * 0.5
    gb = max(width_m - visible_width_m, 0.0) * 0.5
    return (
        visible_center_xy[0] + ga * grow_length_xy[0] + gb * grow_width_xy[0],
        visible_center_xy[1] + ga * grow_length_xy[1] + gb * grow_width_xy[1],
    )
