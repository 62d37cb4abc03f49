"""Run metrics that can fail, computed after a run from what it recorded (issue 16.1).

Inputs: the trace (rows t, x, y, yaw, v, steer, accel, gear, behaviour index, lateral error;
rear axle, local frame), the obstacle log (rows t, id, x, y, yaw, length, width per
deliberative tick), the map's lane geometry, the vehicle and the config. Nothing here feeds
back into the run, and nothing here is judged yet (expectations and benchmarks still read
``RunResult.road_violations`` etc.): the metrics are reported in run.json's ``"metrics"`` block
(docs/scenarios.md gives every formula and unit), and per sample in
``RunMetrics.samples`` (trace.csv's metric columns, SAMPLE_COLUMNS).

Unlike the in-loop checks, these have no margins: the road is each lane's centreline buffered
by exactly half its width, intersections are the hull of the exit, the entry and the corner
where their lanes meet buffered by half a lane, zones are their perimeters; curvature comes from
the driven path's geometry, not from the (clamped) steering angle; clearance is held against
``collision.safety_margin_m``.

One module per family: ``results`` (thresholds, columns, result groups), ``signal``
(helpers on sampled signals), ``curvature``, ``drivable`` (the strict road), ``clearance``,
``motion`` (tracking, comfort, physics), ``run`` (all of them for one run).
"""

from __future__ import annotations

from ssti_plan.sim.metrics.clearance import clearance_metrics, clearance_ticks, sat_ttc
from ssti_plan.sim.metrics.curvature import curvature_metrics, path_curvature
from ssti_plan.sim.metrics.drivable import (
    StrictRoad,
    lane_membership,
    outside_areas,
    road_metrics,
    road_samples,
    strict_road,
)
from ssti_plan.sim.metrics.motion import (
    comfort_metrics,
    comfort_samples,
    physics_metrics,
    tracking_metrics,
)
from ssti_plan.sim.metrics.results import (
    FLAG_COLUMNS,
    SAMPLE_COLUMNS,
    ClearanceMetrics,
    ComfortMetrics,
    CurvatureMetrics,
    Limits,
    PhysicsMetrics,
    RoadMetrics,
    RunMetrics,
    TrackingMetrics,
)
from ssti_plan.sim.metrics.run import compute_metrics, run_metrics
from ssti_plan.sim.metrics.signal import hold

__all__ = [
    "ClearanceMetrics",
    "ComfortMetrics",
    "CurvatureMetrics",
    "FLAG_COLUMNS",
    "Limits",
    "PhysicsMetrics",
    "RoadMetrics",
    "RunMetrics",
    "SAMPLE_COLUMNS",
    "StrictRoad",
    "TrackingMetrics",
    "clearance_metrics",
    "clearance_ticks",
    "comfort_metrics",
    "comfort_samples",
    "compute_metrics",
    "curvature_metrics",
    "hold",
    "lane_membership",
    "outside_areas",
    "path_curvature",
    "physics_metrics",
    "road_metrics",
    "road_samples",
    "run_metrics",
    "sat_ttc",
    "strict_road",
    "tracking_metrics",
]
