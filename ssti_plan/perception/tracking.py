"""Multi-object tracking: association of box fits over time and a constant-velocity Kalman
filter per track, static/moving classification, track confirmation and deletion.

Per ``Tracker.update(data, t_s)``:

1. predict every track to ``t_s`` with the constant-velocity model (state x, y, vx, vy;
   white-noise acceleration of spectral density ``accel_std_mps2**2``), batched over tracks;
2. associate: the cost of (track, fit) is the squared Mahalanobis distance of the fit centre
   from the predicted centre (innovation covariance S = H P H' + R); pairs beyond the chi-square
   gate or ``gate_max_m`` are forbidden, and the assignment is Hungarian
   (``scipy.optimize.linear_sum_assignment``);
3. update matched tracks. The box heading is ambiguous modulo pi/2 in a fit; the fit is turned
   to the candidate closest to the track's box axis. The track's extents are the largest
   visible extents seen so far on each axis (a prior until an axis has been seen), and the
   measured centre is recomputed from the *near faces* of the visible points with those extents
   (``extend_box_center``), so the centre does not jump when a side comes into view;
4. unmatched tracks count a miss and are deleted after ``max_misses`` consecutive misses;
   unmatched fits start tentative tracks, reported once they have ``confirm_hits`` hits.

Static vs moving: a track becomes moving when its speed exceeds ``moving_on_mps`` after at least
``moving_min_hits`` hits and static again below ``moving_off_mps`` (hysteresis, so noise on a
parked car does not toggle it). A mover's heading is the box axis turned to its velocity (the
velocity direction itself when the two disagree by more than 45 degrees).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from controllers import wrap_angle_rad
from ssti_plan.perception.boxfit import BoxFitConfig, extend_box_center, fit_boxes
from ssti_plan.perception.clustering import SegmenterConfig, segment
from ssti_plan.perception.types import BoxFit, Cluster, FloatArray, Scan, TrackedObject

_FORBIDDEN = 1e9


@dataclass(frozen=True)
class TrackerConfig:
    """Tracker tuning.

    meas_std_m: 1-sigma noise of a fitted box centre [m].
    accel_std_mps2: process noise, 1-sigma of the unmodelled acceleration [m/s^2].
    init_vel_std_mps: 1-sigma of the initial velocity of a new track [m/s].
    gate_chi2: association gate on the squared Mahalanobis distance (2 dof; 13.8 = 99.9 %).
    gate_max_m: association gate on the Euclidean distance [m].
    confirm_hits: hits before a track is reported.
    max_misses: consecutive misses after which a track is deleted.
    moving_on_mps, moving_off_mps: speed thresholds of the static/moving hysteresis [m/s].
    moving_min_hits: hits before a track may be classified as moving.
    yaw_gain: gain of the box-axis smoothing (0..1; 1 = take each fit's axis).
    segmenter, boxfit: configuration of the scan -> clusters -> boxes stage when
    ``update`` receives a ``Scan``.
    """

    meas_std_m: float = 0.15
    accel_std_mps2: float = 2.0
    init_vel_std_mps: float = 10.0
    gate_chi2: float = 13.8
    gate_max_m: float = 5.0
    confirm_hits: int = 2
    max_misses: int = 5
    moving_on_mps: float = 1.0
    moving_off_mps: float = 0.5
    moving_min_hits: int = 4
    yaw_gain: float = 0.5
    segmenter: SegmenterConfig = field(default_factory=SegmenterConfig)
    boxfit: BoxFitConfig = field(default_factory=BoxFitConfig)

    def __post_init__(self) -> None:
        for name in ("meas_std_m", "accel_std_mps2", "init_vel_std_mps", "gate_chi2",
                     "gate_max_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"TrackerConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in ("confirm_hits", "moving_min_hits"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrackerConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.max_misses < 0:
            raise ValueError(f"TrackerConfig.max_misses must be >= 0, got {self.max_misses}")
        if not 0.0 <= self.moving_off_mps <= self.moving_on_mps:
            raise ValueError(
                "TrackerConfig: need 0 <= moving_off_mps <= moving_on_mps, got "
                f"{self.moving_off_mps}, {self.moving_on_mps}"
            )
        if not 0.0 < self.yaw_gain <= 1.0:
            raise ValueError(f"TrackerConfig.yaw_gain must be in (0, 1], got {self.yaw_gain}")


class _Track:
    """Mutable bookkeeping of one track (the filter state lives in Tracker's arrays)."""

    __slots__ = ("id", "box_yaw", "len_obs", "wid_obs", "length", "width", "hits", "misses",
                 "t_first", "moving")

    def __init__(self, track_id: int, fit: BoxFit, t_s: float, thin_m: float) -> None:
        self.id = track_id
        self.box_yaw = fit.yaw_rad
        self.len_obs = fit.visible_length_m if fit.length_seen else 0.0
        self.wid_obs = fit.visible_width_m if fit.width_seen else 0.0
        self.length = fit.length_m
        self.width = fit.width_m
        self.hits = 1
        self.misses = 0
        self.t_first = t_s
        self.moving = False


class Tracker:
    """Tracks objects across scans. Stateful: one instance per sensor stream.

    ``update`` takes a ``Scan`` (segmented and fitted with the configured stages), a sequence
    of ``Cluster`` or a sequence of ``BoxFit``, and the time stamp [s] (non-decreasing), and
    returns the confirmed tracks.
    """

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._tracks: list[_Track] = []
        self._x: FloatArray = np.zeros((0, 4))
        self._p: FloatArray = np.zeros((0, 4, 4))
        self._t_s: float | None = None
        self._next_id = 1

    @property
    def n_tracks(self) -> int:
        """Number of live tracks, tentative ones included."""
        return len(self._tracks)

    def reset(self) -> None:
        """Forget all tracks (track ids keep counting up)."""
        self._tracks = []
        self._x = np.zeros((0, 4))
        self._p = np.zeros((0, 4, 4))
        self._t_s = None

    def fits_of(self, data: Scan | Sequence[Cluster] | Sequence[BoxFit]) -> list[BoxFit]:
        """The box fits the tracker would use for ``data``."""
        if isinstance(data, Scan):
            return fit_boxes(segment(data, self.config.segmenter), self.config.boxfit)
        items = list(data)
        if not items:
            return []
        if all(isinstance(d, BoxFit) for d in items):
            return items  # type: ignore[return-value]
        if all(isinstance(d, Cluster) for d in items):
            return fit_boxes(items, self.config.boxfit)  # type: ignore[arg-type]
        raise TypeError("Tracker.update: data must be a Scan, a list of Cluster or of BoxFit")

    def update(
        self, data: Scan | Sequence[Cluster] | Sequence[BoxFit], t_s: float
    ) -> list[TrackedObject]:
        """Advance the tracks to ``t_s`` [s] with the detections in ``data``."""
        if not math.isfinite(t_s):
            raise ValueError(f"Tracker.update: t_s must be finite, got {t_s}")
        if self._t_s is not None and t_s < self._t_s:
            raise ValueError(
                f"Tracker.update: time went backwards ({t_s} s after {self._t_s} s)"
            )
        fits = self.fits_of(data)
        dt = 0.0 if self._t_s is None else t_s - self._t_s
        self._t_s = t_s
        self._predict(dt)
        rows, cols = self._associate(fits)
        self._correct(rows, cols, fits)
        matched_tracks = set(rows.tolist())
        matched_fits = set(cols.tolist())
        for k, tr in enumerate(self._tracks):
            if k not in matched_tracks:
                tr.misses += 1
        keep = np.array([tr.misses <= self.config.max_misses for tr in self._tracks], dtype=bool)
        if keep.size and not keep.all():
            self._tracks = [tr for tr, k in zip(self._tracks, keep, strict=True) if k]
            self._x = self._x[keep]
            self._p = self._p[keep]
        new = [f for j, f in enumerate(fits) if j not in matched_fits]
        if new:
            self._spawn(new, t_s)
        return self.tracks()

    def tracks(self) -> list[TrackedObject]:
        """The confirmed tracks at the last update time."""
        cfg = self.config
        out = []
        t_now = self._t_s if self._t_s is not None else 0.0
        for k, tr in enumerate(self._tracks):
            if tr.hits < cfg.confirm_hits:
                continue
            x, y, vx, vy = (float(v) for v in self._x[k])
            speed = math.hypot(vx, vy)
            yaw = tr.box_yaw
            if tr.moving:
                heading = math.atan2(vy, vx)
                d = wrap_angle_rad(tr.box_yaw - heading, math.pi)  # an axis without direction
                yaw = heading + d if abs(d) <= math.pi / 4 else heading
                yaw = wrap_angle_rad(yaw)
            p = self._p[k]
            out.append(
                TrackedObject(
                    id=tr.id,
                    x_m=x,
                    y_m=y,
                    yaw_rad=float(yaw),
                    length_m=tr.length,
                    width_m=tr.width,
                    vx_mps=vx,
                    vy_mps=vy,
                    speed_mps=speed,
                    is_moving=tr.moving,
                    age_s=t_now - tr.t_first,
                    hits=tr.hits,
                    misses=tr.misses,
                    pos_std_m=math.sqrt(0.5 * (p[0, 0] + p[1, 1])),
                )
            )
        return out

    # -- filter steps -----------------------------------------------------------------------

    def _predict(self, dt: float) -> None:
        if dt <= 0.0 or not self._tracks:
            return
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q = self.config.accel_std_mps2**2
        q1 = np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]]) * q
        qm = np.zeros((4, 4))
        qm[np.ix_([0, 2], [0, 2])] = q1
        qm[np.ix_([1, 3], [1, 3])] = q1
        self._x = self._x @ f.T
        self._p = f @ self._p @ f.T + qm

    def _associate(self, fits: list[BoxFit]) -> tuple[np.ndarray, np.ndarray]:
        empty = np.zeros(0, dtype=np.int64)
        if not fits or not self._tracks:
            return empty, empty
        cfg = self.config
        z = np.array([(f.x_m, f.y_m) for f in fits])  # (M, 2)
        nu = z[None, :, :] - self._x[:, None, :2]  # (T, M, 2)
        s = self._p[:, :2, :2] + np.eye(2) * cfg.meas_std_m**2  # (T, 2, 2)
        s_inv = np.linalg.inv(s)
        d2 = np.einsum("tmi,tij,tmj->tm", nu, s_inv, nu)
        dist = np.linalg.norm(nu, axis=2)
        allowed = (d2 <= cfg.gate_chi2) & (dist <= cfg.gate_max_m)
        if not allowed.any():
            return empty, empty
        cost = np.where(allowed, d2, _FORBIDDEN)
        rows, cols = linear_sum_assignment(cost)
        ok = allowed[rows, cols]
        return rows[ok].astype(np.int64), cols[ok].astype(np.int64)

    def _correct(self, rows: np.ndarray, cols: np.ndarray, fits: list[BoxFit]) -> None:
        if rows.size == 0:
            return
        cfg = self.config
        thin = cfg.boxfit.thin_m
        z = np.zeros((rows.size, 2))
        for n, (k, j) in enumerate(zip(rows.tolist(), cols.tolist(), strict=True)):
            tr = self._tracks[k]
            fit = fits[j]
            yaw = fit.yaw_rad
            vis_len, vis_wid = fit.visible_length_m, fit.visible_width_m
            full_len, full_wid = fit.length_m, fit.width_m
            len_seen, wid_seen = fit.length_seen, fit.width_seen
            grow_len, grow_wid = fit.grow_length_xy, fit.grow_width_xy
            if abs(wrap_angle_rad(yaw - tr.box_yaw, math.pi)) > math.pi / 4:
                # the fit's length axis is the track's width axis
                yaw += math.pi / 2
                vis_len, vis_wid = vis_wid, vis_len
                full_len, full_wid = full_wid, full_len
                len_seen, wid_seen = wid_seen, len_seen
                grow_len, grow_wid = grow_wid, grow_len
            if len_seen:
                tr.len_obs = max(tr.len_obs, vis_len)
            if wid_seen:
                tr.wid_obs = max(tr.wid_obs, vis_wid)
            tr.length = tr.len_obs if tr.len_obs >= thin else max(full_len, vis_len)
            tr.width = tr.wid_obs if tr.wid_obs >= thin else max(full_wid, vis_wid)
            # box axes are equivalent modulo pi/2
            tr.box_yaw = wrap_angle_rad(
                tr.box_yaw + cfg.yaw_gain * wrap_angle_rad(yaw - tr.box_yaw, math.pi / 2), math.pi)
            z[n] = extend_box_center(
                fit.visible_center_xy, vis_len, vis_wid, tr.length, tr.width, grow_len, grow_wid
            )
            tr.hits += 1
            tr.misses = 0
        x = self._x[rows]
        p = self._p[rows]
        nu = z - x[:, :2]
        s = p[:, :2, :2] + np.eye(2) * cfg.meas_std_m**2
        k_gain = p[:, :, :2] @ np.linalg.inv(s)  # (M, 4, 2)
        self._x[rows] = x + np.einsum("mij,mj->mi", k_gain, nu)
        self._p[rows] = p - k_gain @ p[:, :2, :]
        for k in rows.tolist():
            tr = self._tracks[k]
            speed = math.hypot(self._x[k, 2], self._x[k, 3])
            if tr.moving:
                tr.moving = speed >= cfg.moving_off_mps
            else:
                tr.moving = tr.hits >= cfg.moving_min_hits and speed > cfg.moving_on_mps

    def _spawn(self, fits: list[BoxFit], t_s: float) -> None:
        cfg = self.config
        thin = cfg.boxfit.thin_m
        x_new = np.zeros((len(fits), 4))
        p_new = np.zeros((len(fits), 4, 4))
        for n, fit in enumerate(fits):
            self._tracks.append(_Track(self._next_id, fit, t_s, thin))
            self._next_id += 1
            x_new[n, :2] = (fit.x_m, fit.y_m)
            p_new[n] = np.diag(
                [cfg.meas_std_m**2, cfg.meas_std_m**2, cfg.init_vel_std_mps**2,
                 cfg.init_vel_std_mps**2]
            )
        self._x = np.concatenate((self._x, x_new))
        self._p = np.concatenate((self._p, p_new))
