"""The numpy separating-axis prefilter: lower bounds of box-to-box distances for many pairs
at once, so that fcl collides and measures only the pairs it cannot separate.

``CollisionChecker.check`` prunes every (interval, obstacle) pair with one vectorised
separating-axis test (a positive gap between an interval box and the inflated obstacle's
bounding box proves separation); the same lower bounds order the exact fcl distances of the
branch and bound for the minimum distance. The group boxes cover several intervals each for
the DynamicAABBTree path of many static obstacles.
"""

from __future__ import annotations

import numpy as np

from ssti_plan.perception.types import FloatArray, IntArray, Obstacle, ObstacleBox


def _group_boxes(fine: FloatArray, fine_terms: FloatArray, starts: IntArray) -> FloatArray:
    """Boxes (G, 5) containing the boxes ``fine`` (K, 5) (``fine_terms``: their
    ``_box_terms``) of each group [starts[g], starts[g+1]), oriented like the group's middle
    box. On an axis u a box spans its centre's
    projection +- (half_length |u . u_box| + half_width |u . n_box|)."""
    n = len(fine)
    ends = np.append(starts[1:], n)
    yaw = fine[(starts + ends - 1) // 2, 2]
    lab = np.repeat(np.arange(len(starts)), ends - starts)
    cg, sg = np.cos(yaw), np.sin(yaw)
    c, s = cg[lab], sg[lab]
    cf, sf = fine_terms[:, 2], fine_terms[:, 3]
    cos_d = np.abs(c * cf + s * sf)
    sin_d = np.abs(s * cf - c * sf)
    hl, hw = 0.5 * fine[:, 3], 0.5 * fine[:, 4]
    a = c * fine[:, 0] + s * fine[:, 1]
    b = c * fine[:, 1] - s * fine[:, 0]
    ea = hl * cos_d + hw * sin_d
    eb = hl * sin_d + hw * cos_d
    a0 = np.minimum.reduceat(a - ea, starts)
    a1 = np.maximum.reduceat(a + ea, starts)
    b0 = np.minimum.reduceat(b - eb, starts)
    b1 = np.maximum.reduceat(b + eb, starts)
    am, bm = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
    return np.column_stack((cg * am - sg * bm, sg * am + cg * bm, yaw, a1 - a0, b1 - b0))


def _box_terms(boxes: FloatArray) -> FloatArray:
    """Per box (..., 6): cx, cy, cos yaw, sin yaw, half length, half width (for ``_sat_gap``)."""
    return np.stack((boxes[..., 0], boxes[..., 1], np.cos(boxes[..., 2]), np.sin(boxes[..., 2]),
                     0.5 * boxes[..., 3], 0.5 * boxes[..., 4]), axis=-1)


def _sat_gap_soa(a: FloatArray, b: FloatArray) -> FloatArray:
    """Separating-axis lower bound [m] of the distance between boxes ``a`` and ``b``, given
    component first as broadcastable (6, ...) arrays of ``_box_terms`` (cx, cy, cos yaw,
    sin yaw, half length, half width): the largest gap between the two projections on the four
    face normals, 0 when they overlap on all four. Exact when the nearest features are a vertex
    and a face; never larger than the true distance; a positive value proves separation.

    On an axis u the projection of a box is its centre's +- (half_length |u . u_box| +
    half_width |u . n_box|), so no corners are needed."""
    ax, ay, ca, sa, hla, hwa = a
    bx, by, cb, sb, hlb, hwb = b
    dx = bx - ax
    dy = by - ay
    cos_ab = np.abs(ca * cb + sa * sb)  # |cos(yaw_a - yaw_b)|
    sin_ab = np.abs(sa * cb - ca * sb)
    g = np.abs(dx * ca + dy * sa)  # a's length axis
    g -= hla + (hlb * cos_ab + hwb * sin_ab)
    g2 = np.abs(dy * ca - dx * sa)  # a's width axis
    g2 -= hwa + (hlb * sin_ab + hwb * cos_ab)
    np.maximum(g, g2, out=g)
    g2 = np.abs(dx * cb + dy * sb)  # b's length axis
    g2 -= hlb + (hla * cos_ab + hwa * sin_ab)
    np.maximum(g, g2, out=g)
    g2 = np.abs(dy * cb - dx * sb)  # b's width axis
    g2 -= hwb + (hla * sin_ab + hwa * cos_ab)
    np.maximum(g, g2, out=g)
    return np.maximum(g, 0.0, out=g)


def _bounding_box(ob: Obstacle) -> FloatArray:
    """(cx, cy, yaw, length, width) of a box containing the obstacle (the box itself, or a
    polygon's axis-aligned bounding box)."""
    if isinstance(ob, ObstacleBox):
        return np.array([ob.x_m, ob.y_m, ob.yaw_rad, ob.length_m, ob.width_m])
    lo = ob.vertices_xy.min(axis=0)
    hi = ob.vertices_xy.max(axis=0)
    return np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0, hi[0] - lo[0],
                     hi[1] - lo[1]])
