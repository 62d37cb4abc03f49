"""Scan segmentation: split a sweep into clusters at range jumps (adaptive breakpoint detection).

Neighbouring returns (in beam order) belong to the same object when the distance between their
points is at most ``jump_base_m + r * dphi / sin(incidence_limit_rad)``, where ``r`` is the
smaller of the two ranges and ``dphi`` the angle between the beams. The second term is the gap
that a surface inclined ``incidence_limit_rad`` to the beam produces at range ``r``, so the
threshold grows with range as beam spacing does (a fixed threshold would either split distant
cars or merge nearby ones). Up to ``max_gap_beams - 1`` missing beams inside an object are
tolerated (noise dropouts, a thin occluder). A full-circle scan wraps: the last and first
clusters are merged when they connect across the seam.

Each cluster records whether its first / last beam borders a closer return (``start_occluded``
/ ``end_occluded``): the object may then continue hidden behind the occluder, and the box fit
must not take that end for the object's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssti_plan.perception.types import Cluster, Scan


@dataclass(frozen=True)
class SegmenterConfig:
    """Range-jump segmentation parameters.

    jump_base_m: fixed part of the breakpoint distance [m] (covers range noise).
    incidence_limit_rad: shallowest beam-to-surface angle still treated as one surface [rad].
    max_gap_beams: neighbours up to this many beams apart may join (1 = only adjacent beams).
    min_points: clusters with fewer points are dropped (spurious returns).
    """

    jump_base_m: float = 0.3
    incidence_limit_rad: float = math.radians(10.0)
    max_gap_beams: int = 3
    min_points: int = 3

    def __post_init__(self) -> None:
        if self.jump_base_m <= 0.0:
            raise ValueError(f"SegmenterConfig.jump_base_m must be > 0, got {self.jump_base_m}")
        if not 0.0 < self.incidence_limit_rad <= math.pi / 2:
            raise ValueError(
                "SegmenterConfig.incidence_limit_rad must be in (0, pi/2], got "
                f"{self.incidence_limit_rad}"
            )
        if self.max_gap_beams < 1:
            raise ValueError(
                f"SegmenterConfig.max_gap_beams must be >= 1, got {self.max_gap_beams}"
            )
        if self.min_points < 1:
            raise ValueError(f"SegmenterConfig.min_points must be >= 1, got {self.min_points}")


def segment(scan: Scan, config: SegmenterConfig | None = None) -> list[Cluster]:
    """Clusters of ``scan`` in beam order (see the module docstring for the rule)."""
    cfg = config or SegmenterConfig()
    idx = np.flatnonzero(scan.hit)
    if idx.size == 0:
        return []
    pts = scan.points_xy[idx]
    rng = scan.ranges_m[idx]
    n_beams = scan.n_beams
    res = (
        float(scan.angles_rad[1] - scan.angles_rad[0]) if n_beams > 1 else 2.0 * math.pi
    )
    inv_sin = 1.0 / math.sin(cfg.incidence_limit_rad)

    def joins(gap_beams: np.ndarray, d: np.ndarray, r: np.ndarray) -> np.ndarray:
        thresh = cfg.jump_base_m + r * (gap_beams * res) * inv_sin
        return (gap_beams <= cfg.max_gap_beams) & (d <= thresh)

    gaps = np.diff(idx)
    dist = np.hypot(*(pts[1:] - pts[:-1]).T)
    rmin = np.minimum(rng[1:], rng[:-1])
    link = joins(gaps, dist, rmin)
    starts = np.concatenate(([0], np.flatnonzero(~link) + 1))
    ends = np.concatenate((starts[1:], [idx.size]))
    groups = [np.arange(a, b) for a, b in zip(starts.tolist(), ends.tolist(), strict=True)]

    if scan.wraps and len(groups) > 1:
        first, last = int(idx[0]), int(idx[-1])
        seam_gap = np.array([first + n_beams - last])
        seam_d = np.array([math.dist(pts[0], pts[-1])])
        seam_r = np.array([min(rng[0], rng[-1])])
        if bool(joins(seam_gap, seam_d, seam_r)[0]):
            groups[0] = np.concatenate((groups[-1], groups[0]))
            groups.pop()

    sensor_xy = (scan.sensor_pose.x_m, scan.sensor_pose.y_m)
    out = []
    for g in groups:
        if g.size < cfg.min_points:
            continue
        beams = idx[g]
        out.append(
            Cluster(
                points_xy=pts[g],
                beam_indices=beams,
                sensor_xy=sensor_xy,
                beam_step_rad=res,
                start_occluded=_occluded(scan, int(beams[0]), -1, cfg),
                end_occluded=_occluded(scan, int(beams[-1]), +1, cfg),
            )
        )
    return out


def _occluded(scan: Scan, beam: int, step: int, cfg: SegmenterConfig) -> bool:
    """Does a beam within ``max_gap_beams`` beyond ``beam`` (in direction ``step``) return
    from something closer than ``beam`` does?"""
    n = scan.n_beams
    r = float(scan.ranges_m[beam])
    for k in range(1, cfg.max_gap_beams + 1):
        j = beam + step * k
        if scan.wraps:
            j %= n
        elif not 0 <= j < n:
            return False
        if scan.hit[j] and float(scan.ranges_m[j]) < r - cfg.jump_base_m:
            return True
    return False
