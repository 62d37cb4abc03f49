"""The metrics' vocabulary: their thresholds, the trace's and the samples' columns, and the
typed result groups of run.json's ``"metrics"`` block (docs/scenarios.md gives every formula and
unit)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

FloatArray = np.ndarray

MIN_SPEED_MPS = 0.3
"""Curvature (and lateral acceleration) is estimated only at samples at least this fast."""
CURVATURE_HALF_CHORD_M = 0.75
"""The three-point (Menger) curvature at a sample uses the trace points this far behind and
ahead along the driven path (a 1.5 m fit: robust to position noise, exact on a circle)."""
CURVATURE_TOL = 0.01
"""A driven curvature counts as beyond 1/R_min above (1 + this) / R_min (numerical slack of the
three-point fit, not a margin: the fit is exact on a circle)."""
STEER_SATURATION_FRAC = 0.01
"""The steering is saturated within this fraction of max_steer."""
MOVING_MPS = 0.05
"""A gear change above this speed [m/s] is a change while moving."""
CHUNK_PAD_M = 0.1
"""The swept box over a chunk of trace samples is grown by this [m] (the samples between the
three poses it is built from deviate from linear interpolation by far less)."""
AREA_EPS_M2 = 1.0e-4
"""Footprint area outside the road below this [m^2] is polygon round-off, not an excursion."""
LIMIT_TOL = 1.0e-6
"""Round-off allowed on acceleration and speed limits."""
CUT_IN_WINDOW_S = 5.0
"""A mover behind the ego in its lane counts for cut-in severity this long after the ego
entered that lane (a lane change, or a merge out of an intersection)."""
PIECE_SAMPLES = 6
"""Lane strips are queried in pieces of this many centreline samples (3 m at 0.5 m)."""
LANE_EVERY = 5
"""The centre's lane is evaluated at every this-many-th trace sample (10 Hz at 50 Hz)."""
AUTHORISED_BEHAVIOURS = frozenset({
    "pass", "abort_pass", "go_around", "change_lane", "avoid", "back_up", "reverse",
    "u_turn", "k_turn", "turnaround"})
"""Behaviours (trace column ``behavior``) during which the opposing lane may be used: an
opposing-lane episode touching one of them is authorised (the CIM's obstacle lane change shows
as ``change_lane``, and driving past the obstacle afterwards as plain ``drive``, so the whole
episode is judged, not each sample)."""
SAMPLE_COLUMNS = ("curvature", "long_accel", "long_jerk", "lat_accel", "lat_jerk",
                  "offroad_area", "opposing_lane", "opposing_unauthorised", "no_lane",
                  "clearance", "below_margin")
"""The per-sample metric arrays of :attr:`RunMetrics.samples`, in trace.csv's order
(docs/scenarios.md): floats NaN where undefined, the flags bool."""
FLAG_COLUMNS = frozenset({"opposing_lane", "opposing_unauthorised", "no_lane", "below_margin"})
_COL = {k: i for i, k in enumerate(
    ("t", "x", "y", "yaw", "v", "steer", "accel", "gear", "behavior", "lat_err"))}




def _round(v: float, nd: int = 4) -> float | None:
    return None if not math.isfinite(v) else round(float(v), nd)


@dataclass(frozen=True)
class _Group:
    def to_json(self) -> dict[str, Any]:
        return {k: (_round(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class CurvatureMetrics(_Group):
    """Driven-path curvature against 1/R_min and steering saturation."""

    max_curvature_1pm: float  # max |kappa| of the rear-axle path [1/m]
    max_ratio: float  # max |kappa| * R_min
    time_over_s: float  # time with |kappa| * R_min > 1 + CURVATURE_TOL
    steer_saturated_s: float  # time with |steer| >= (1 - STEER_SATURATION_FRAC) max_steer


@dataclass(frozen=True)
class RoadMetrics(_Group):
    """The footprint against the strict road, and the centre's lane."""

    max_outside_area_m2: float
    time_outside_s: float
    outside_episodes: int
    opposing_lane_s: float  # centre in an opposing lane (all of it)
    opposing_unauthorised_s: float  # of which outside an authorised pass / turnaround
    no_lane_s: float  # centre outside every lane, intersection and zone


@dataclass(frozen=True)
class ClearanceMetrics(_Group):
    """Obstacles against the configured safety margin."""

    safety_margin_m: float
    min_clearance_m: float  # inf without obstacles
    time_below_margin_s: float
    margin_violations: int  # episodes below the margin
    min_ttc_s: float  # constant-velocity time to collision, obstacles ahead (inf: none)
    max_cut_in_decel_mps2: float  # deceleration imposed on a mover behind after entering a lane


@dataclass(frozen=True)
class TrackingMetrics(_Group):
    max_lateral_error_m: float
    rms_lateral_error_m: float


@dataclass(frozen=True)
class ComfortMetrics(_Group):
    """Longitudinal (dv/dt) and lateral (v^2 kappa) acceleration and their jerks: max |.| over
    the run, RMS over the moving samples."""

    max_long_accel_mps2: float
    rms_long_accel_mps2: float
    max_long_jerk_mps3: float
    rms_long_jerk_mps3: float
    max_lat_accel_mps2: float
    rms_lat_accel_mps2: float
    max_lat_jerk_mps3: float
    rms_lat_jerk_mps3: float


@dataclass(frozen=True)
class PhysicsMetrics(_Group):
    """The plant's own limits."""

    gear_changes_moving: int  # gear changes with |v| > MOVING_MPS on either side
    accel_over_limit_samples: int  # recorded accel outside [-max_brake, max_accel]
    speed_change_over_limit_samples: int  # d|v|/dt outside the same limits
    max_speed_mps: float
    max_reverse_speed_mps: float
    speed_over_limit_samples: int  # beyond vehicle.max_speed_mps / max_reverse_speed_mps


@dataclass(frozen=True)
class RunMetrics:
    """Every metric of a run (run.json ``"metrics"``)."""

    curvature: CurvatureMetrics
    road: RoadMetrics
    clearance: ClearanceMetrics
    tracking: TrackingMetrics
    comfort: ComfortMetrics
    physics: PhysicsMetrics
    samples: dict[str, FloatArray] = field(default_factory=dict, repr=False, compare=False)
    """Per trace sample (trace.csv's metric columns, SAMPLE_COLUMNS; empty when not computed
    by :func:`compute_metrics`); not in run.json."""

    def to_json(self) -> dict[str, Any]:
        return {k: getattr(self, k).to_json() for k in
                ("curvature", "road", "clearance", "tracking", "comfort", "physics")}


@dataclass(frozen=True)
class Limits:
    """The limits the metrics are held against."""

    min_turn_radius_m: float
    max_steer_rad: float
    max_accel_mps2: float  # the plant's
    max_brake_mps2: float  # the plant's
    max_speed_mps: float  # the vehicle's (config)
    max_reverse_speed_mps: float
    safety_margin_m: float
