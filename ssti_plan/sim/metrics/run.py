"""The whole run: every metric from a run's records (``compute_metrics``) and from a
:class:`~ssti_plan.sim.result.RunResult` (``run_metrics``, the call at the end of a run)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ssti_plan.collision import VehicleDims
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.sim.metrics.clearance import clearance_ticks
from ssti_plan.sim.metrics.curvature import curvature_metrics, path_curvature
from ssti_plan.sim.metrics.drivable import StrictRoad, road_samples, strict_road
from ssti_plan.sim.metrics.motion import (
    comfort_metrics,
    comfort_samples,
    physics_metrics,
    tracking_metrics,
)
from ssti_plan.sim.metrics.results import _COL, FloatArray, Limits, RunMetrics
from ssti_plan.sim.metrics.signal import hold


def compute_metrics(trace: FloatArray, obstacles: Sequence[Any], behaviors: Sequence[str],
                    road: StrictRoad, dims: VehicleDims, lim: Limits) -> RunMetrics:
    """Every metric from a run's records (see the module docstring)."""
    trace = np.asarray(trace, float).reshape(-1, trace.shape[1] if trace.ndim == 2 else 10)
    t, x, y, v = (trace[:, _COL[k]] for k in ("t", "x", "y", "v"))
    kappa = path_curvature(t, x, y, v)
    rm, road_s = road_samples(trace, road, dims, behaviors)
    cm, times, nearest = clearance_ticks(trace, obstacles, dims, lim, road, road_s["own_lane"])
    clearance = hold(t, times, nearest)
    samples = {"curvature": kappa, **comfort_samples(trace, kappa),
               **{k: road_s[k] for k in ("offroad_area", "opposing_lane",
                                         "opposing_unauthorised", "no_lane")},
               "clearance": clearance,
               "below_margin": np.isfinite(clearance) & (clearance < lim.safety_margin_m)}
    return RunMetrics(
        curvature=curvature_metrics(trace, lim, kappa),
        road=rm,
        clearance=cm,
        tracking=tracking_metrics(trace),
        comfort=comfort_metrics(trace, kappa),
        physics=physics_metrics(trace, lim),
        samples=samples,
    )

def run_metrics(result: Any, config: Any, paths: DrivePlanner, plant: Any) -> RunMetrics:
    """The metrics of a :class:`~ssti_plan.sim.simulator.RunResult` (the call at the end of
    ``Simulation.run``): ``config`` the run's Config, ``paths`` its DrivePlanner (the lane
    geometry), ``plant`` its PlantParams."""
    v = config.vehicle
    dims = VehicleDims(v.length_m, v.width_m, v.rear_overhang_m)
    lim = Limits(min_turn_radius_m=v.min_turn_radius_m, max_steer_rad=plant.max_steer_rad,
                 max_accel_mps2=plant.max_accel_mps2, max_brake_mps2=plant.max_brake_mps2,
                 max_speed_mps=v.max_speed_mps, max_reverse_speed_mps=v.max_reverse_speed_mps,
                 safety_margin_m=config.collision.safety_margin_m)
    road = strict_road(result.network, paths, config.map.default_lane_width_m)
    return compute_metrics(result.trace, result.obstacles, result.behaviors, road, dims, lim)
