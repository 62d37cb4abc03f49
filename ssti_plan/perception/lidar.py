"""A simulated 2D scanning LIDAR: beams ray-cast against obstacle outlines, vectorised over
beams x edges, with occlusion by the nearest hit.

The model is a planar (single-layer) scanner such as a roof-mounted automotive laser scanner:
a full 360 degree sweep, 200 m range, 2 cm range noise, 12.5 Hz. The closed loop builds it from
the config (``config.adapters.lidar_model``): 0.5 degree between beams (720 beams,
``sim.lidar_resolution_deg``); the class's own default, for tests and benchmarks that build it
directly, is 0.25 degree (1,440 beams). The scanner is mounted at ``mount`` relative to the ego
vehicle's rear axle (the pose the planner tracks).

Ray casting: back-facing outline edges (outward normal pointing away from the scanner) are
dropped first (from outside a closed outline the first hit is always on a front-facing edge).
Each remaining edge ``p + u e`` (0 <= u <= 1) is paired with the beams inside the angular
interval it covers (plus one beam each side), and every (beam, edge) pair is intersected with the
beam ``o + t d`` (t >= 0) by Cramer's rule, all pairs as one numpy array. The smallest t per beam
is the return (occlusion: a vehicle hides whatever is behind it). The work is proportional to the
number of beams that actually see an obstacle rather than beams x edges.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from controllers import wrap_angle_rad
from ssti_plan.perception.types import (
    FloatArray,
    IntArray,
    Obstacle,
    ObstacleBox,
    Pose2D,
    Scan,
    box_corners_xy,
    obstacle_outline_xy,
)


@dataclass(frozen=True)
class LidarModel:
    """Scanner parameters (frozen) and the ray caster.

    fov_rad: field of view [rad], (0, 2 pi]; 2 pi is a full sweep.
    resolution_rad: angle between neighbouring beams [rad].
    range_max_m: maximum range [m]; beams without a hit closer than this return ``inf``.
    range_min_m: minimum range [m]; closer hits are dropped (the scanner's blind zone).
    range_noise_std_m: standard deviation of the additive Gaussian range noise [m].
    rate_hz: sweep rate [Hz] (``period_s`` = 1 / rate_hz).
    mount: scanner pose relative to the rear axle (x forward, y left) [m, rad].
    """

    fov_rad: float = 2.0 * math.pi
    resolution_rad: float = math.radians(0.25)
    range_max_m: float = 200.0
    range_min_m: float = 0.5
    range_noise_std_m: float = 0.02
    rate_hz: float = 12.5
    mount: Pose2D = field(default_factory=lambda: Pose2D(1.5, 0.0, 0.0))
    _angles_rad: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 0.0 < self.fov_rad <= 2.0 * math.pi + 1e-12:
            raise ValueError(f"LidarModel.fov_rad must be in (0, 2 pi], got {self.fov_rad}")
        if not 0.0 < self.resolution_rad <= self.fov_rad:
            raise ValueError(
                f"LidarModel.resolution_rad must be in (0, fov_rad], got {self.resolution_rad}"
            )
        if not 0.0 <= self.range_min_m < self.range_max_m:
            raise ValueError(
                "LidarModel: need 0 <= range_min_m < range_max_m, got "
                f"{self.range_min_m}, {self.range_max_m}"
            )
        if self.range_noise_std_m < 0.0:
            raise ValueError(
                f"LidarModel.range_noise_std_m must be >= 0, got {self.range_noise_std_m}"
            )
        if self.rate_hz <= 0.0:
            raise ValueError(f"LidarModel.rate_hz must be > 0, got {self.rate_hz}")
        if self.wraps:
            n = int(round(2.0 * math.pi / self.resolution_rad))
            angles = -math.pi + np.arange(n) * (2.0 * math.pi / n)
        else:
            n = int(math.floor(self.fov_rad / self.resolution_rad + 1e-9)) + 1
            angles = -0.5 * self.fov_rad + np.arange(n) * self.resolution_rad
        angles.flags.writeable = False
        object.__setattr__(self, "_angles_rad", angles)

    @property
    def wraps(self) -> bool:
        """True for a full-circle field of view."""
        return self.fov_rad >= 2.0 * math.pi - 1e-9

    @property
    def period_s(self) -> float:
        """Time between sweeps [s]."""
        return 1.0 / self.rate_hz

    @property
    def angles_rad(self) -> FloatArray:
        """Beam angles relative to the scanner heading [rad] (read-only, increasing)."""
        return self._angles_rad

    @property
    def n_beams(self) -> int:
        """Number of beams per sweep."""
        return int(self._angles_rad.shape[0])

    def sensor_pose(self, ego_pose: Pose2D) -> Pose2D:
        """World pose of the scanner for the ego rear-axle pose ``ego_pose``."""
        return ego_pose.compose(self.mount)

    def scan(
        self,
        ego_pose: Pose2D,
        obstacles: Sequence[Obstacle],
        t_s: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> Scan:
        """Cast all beams from the scanner at ``ego_pose`` against ``obstacles`` (their
        footprints at the scan time). Noise is drawn from ``rng`` (no noise when None or when
        ``range_noise_std_m`` is 0). The whole sweep is taken at one instant ``t_s`` [s]
        (no motion distortion). A scanner inside an obstacle's outline sees nothing of it
        (only front-facing edges are cast against)."""
        sensor = self.sensor_pose(ego_pose)
        ox, oy = sensor.x_m, sensor.y_m
        world_angles = sensor.yaw_rad + self._angles_rad
        dx = np.cos(world_angles)
        dy = np.sin(world_angles)
        n = self.n_beams
        ranges = np.full(n, np.inf)
        hit_ids = np.full(n, -1, dtype=np.int64)

        p, e, owner = _front_edges(obstacles, ox, oy)
        if p.shape[0] > 0:
            beam, edge = self._candidate_pairs(p, e, sensor)
            if beam.size > 0:
                wx = p[edge, 0] - ox
                wy = p[edge, 1] - oy
                ex = e[edge, 0]
                ey = e[edge, 1]
                bx = dx[beam]
                by = dy[beam]
                # o + t d = p + u e  ->  t = (w x e) / (d x e), u = (w x d) / (d x e)
                denom = bx * ey - by * ex
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (wx * ey - wy * ex) / denom
                    u = (wx * by - wy * bx) / denom
                ok = (u >= 0.0) & (u <= 1.0) & (t >= self.range_min_m) & (t <= self.range_max_m)
                beam, edge, t = beam[ok], edge[ok], t[ok]
                order = np.argsort(t, kind="stable")
                first_beams, first = np.unique(beam[order], return_index=True)
                ranges[first_beams] = t[order][first]
                hit_ids[first_beams] = owner[edge[order][first]]

        hit = np.isfinite(ranges)
        if rng is not None and self.range_noise_std_m > 0.0:
            noise = rng.normal(0.0, self.range_noise_std_m, size=n)
            ranges = np.where(hit, np.maximum(ranges + noise, 0.0), ranges)
        with np.errstate(invalid="ignore"):
            pts = np.where(
                hit[:, None],
                np.column_stack((ox + ranges * dx, oy + ranges * dy)),
                np.nan,
            )
        return Scan(
            t_s=float(t_s),
            sensor_pose=sensor,
            angles_rad=self._angles_rad,
            ranges_m=ranges,
            hit=hit,
            points_xy=pts,
            hit_ids=hit_ids,
            wraps=self.wraps,
        )


    def _candidate_pairs(
        self, p: FloatArray, e: FloatArray, sensor: Pose2D
    ) -> tuple[IntArray, IntArray]:
        """(beam, edge) index pairs whose beam may cross the edge: the beams inside the
        angular interval the edge covers as seen from the scanner, widened by one beam on
        each side (the exact test follows)."""
        res = self.resolution_rad
        n = self.n_beams
        a0 = float(self._angles_rad[0])
        rel_p = np.arctan2(p[:, 1] - sensor.y_m, p[:, 0] - sensor.x_m) - sensor.yaw_rad
        q = p + e
        rel_q = np.arctan2(q[:, 1] - sensor.y_m, q[:, 0] - sensor.x_m) - sensor.yaw_rad
        rel_p = wrap_angle_rad(rel_p)
        span = wrap_angle_rad(rel_q - rel_p)
        lo = np.minimum(rel_p, rel_p + span)
        hi = np.maximum(rel_p, rel_p + span)
        edge_ids = np.arange(p.shape[0])
        if not self.wraps:
            # an interval that crosses the +-pi seam behind the scanner also appears shifted
            low = lo < -math.pi
            high = hi >= math.pi
            edge_ids = np.concatenate((edge_ids, edge_ids[low], edge_ids[high]))
            lo = np.concatenate((lo, lo[low] + 2.0 * math.pi, lo[high] - 2.0 * math.pi))
            hi = np.concatenate((hi, hi[low] + 2.0 * math.pi, hi[high] - 2.0 * math.pi))
        k_lo = np.floor((lo - a0) / res).astype(np.int64) - 1
        k_hi = np.ceil((hi - a0) / res).astype(np.int64) + 1
        if not self.wraps:
            k_lo = np.maximum(k_lo, 0)
            k_hi = np.minimum(k_hi, n - 1)
        counts = np.maximum(k_hi - k_lo + 1, 0)
        rows = np.repeat(np.arange(edge_ids.size), counts)
        offsets = np.arange(rows.size) - np.repeat(np.cumsum(counts) - counts, counts)
        beam = k_lo[rows] + offsets
        edge = edge_ids[rows]
        if self.wraps:
            beam %= n
        return beam, edge

def _front_edges(
    obstacles: Sequence[Obstacle], ox: float, oy: float
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Start points (E, 2), edge vectors (E, 2) and owner indices (E,) of the outline edges
    that face the point (ox, oy). Boxes are handled as one array; polygons one by one."""
    starts: list[FloatArray] = []
    ends: list[FloatArray] = []
    owners: list[IntArray] = []
    box_idx = [k for k, ob in enumerate(obstacles) if isinstance(ob, ObstacleBox)]
    if box_idx:
        prm = np.array(
            [
                (ob.x_m, ob.y_m, ob.yaw_rad, ob.length_m, ob.width_m)
                for ob in (obstacles[k] for k in box_idx)
                if isinstance(ob, ObstacleBox)
            ]
        )
        corners = box_corners_xy(prm[:, 0], prm[:, 1], prm[:, 2], prm[:, 3], prm[:, 4])
        starts.append(corners.reshape(-1, 2))
        ends.append(corners[:, [1, 2, 3, 0], :].reshape(-1, 2))
        owners.append(np.repeat(np.array(box_idx, dtype=np.int64), 4))
    for k, ob in enumerate(obstacles):
        if isinstance(ob, ObstacleBox):
            continue
        v = obstacle_outline_xy(ob)
        # make the outline counter-clockwise (shoelace area > 0)
        nxt = np.roll(v, -1, axis=0)
        if float(np.sum(v[:, 0] * nxt[:, 1] - nxt[:, 0] * v[:, 1])) < 0.0:
            v = v[::-1]
            nxt = np.roll(v, -1, axis=0)
        starts.append(v)
        ends.append(nxt)
        owners.append(np.full(v.shape[0], k, dtype=np.int64))
    if not starts:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    p = np.concatenate(starts)
    e = np.concatenate(ends) - p
    owner = np.concatenate(owners)
    # outward normal of a CCW edge is (ey, -ex); the edge faces the scanner if n . (o - p) > 0
    facing = e[:, 1] * (ox - p[:, 0]) - e[:, 0] * (oy - p[:, 1]) > 0.0
    return p[facing], e[facing], owner[facing]
