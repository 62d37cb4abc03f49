"""Adapters: the validated :class:`~ssti_plan.config.schema.Config` -> the parameter
dataclasses of the nodes (routing, maneuvers, controllers, perception, collision).

Each function takes the whole config and returns one frozen parameter object, so a node is
built from config with e.g. ``AccController(acc_params(cfg))``. Cross-section rules live here
(the speed-profile limits are capped by the vehicle's comfort limits, the steering limits come
from the vehicle geometry) and nowhere else.

The node packages are imported inside each function, not at the top: importing this module
costs nothing beyond the config schema, so a command that needs one adapter (``maneuver``:
the vehicle and the NMPC settings; ``route``: the routing costs) does not import the CIM, the
controllers (OSQP, scipy), perception and collision checking as well (about 1.2 s). The
imports are the same modules (``tests/system/test_import_rules.py`` counts function-level
imports), so the layering is unchanged.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

from ssti_plan.config.schema import Config

if TYPE_CHECKING:
    from controllers import AccParams, ProfileLimits, SpeedControllerParams, SteeringParams
    from maneuvers import LaneChangeComfort, LaneChangeConfig, TurnaroundConfig, VehicleParams
    from ssti_plan.cim import CimParams
    from ssti_plan.nodes.safety_monitor import SafetyParams
    from ssti_plan.perception import LidarModel
    from ssti_plan.routing import RoutingParams


def vehicle_params(cfg: Config) -> VehicleParams:
    """The ego vehicle (``vehicle`` section) as the maneuvers' :class:`VehicleParams`."""
    from maneuvers import VehicleParams

    v = cfg.vehicle
    return VehicleParams(
        length_m=v.length_m, width_m=v.width_m, wheelbase_m=v.wheelbase_m,
        rear_overhang_m=v.rear_overhang_m, min_turn_radius_m=v.min_turn_radius_m,
        max_steer_rate_radps=v.max_steer_rate_radps, max_accel_mps2=v.max_accel_mps2,
        max_decel_mps2=v.max_decel_mps2, max_jerk_mps3=v.max_jerk_mps3,
        max_lat_accel_mps2=v.max_lat_accel_mps2, max_speed_mps=v.max_speed_mps,
        max_reverse_speed_mps=v.max_reverse_speed_mps,
    )


def routing_params(cfg: Config) -> RoutingParams:
    """The routing cost model (``routing`` section; turn radius from ``vehicle``, lane width
    from ``map``)."""
    from ssti_plan.routing import RoutingParams

    r = cfg.routing
    return RoutingParams(
        min_turn_radius_m=cfg.vehicle.min_turn_radius_m,
        turn_penalty_m=r.turn_penalty_m,
        straight_tolerance_rad=math.radians(r.straight_tolerance_deg),
        lane_change_penalty_m=r.lane_change_penalty_m,
        u_turn_penalty_m=r.u_turn_penalty_m,
        zone_factor=r.zone_factor,
        objective=r.objective,
        default_speed_mps=r.default_speed_mps,
        default_lane_width_m=cfg.map.default_lane_width_m,
    )


def lane_change_comfort(cfg: Config) -> LaneChangeComfort:
    """The lane-change reference's comfort limits (``lane_change`` section)."""
    from maneuvers import LaneChangeComfort

    lc = cfg.lane_change
    return LaneChangeComfort(lat_accel_mps2=lc.comfort_lat_accel_mps2,
                             lat_jerk_mps3=lc.comfort_lat_jerk_mps3,
                             min_duration_s=lc.min_duration_s)


def lane_change_config(cfg: Config) -> LaneChangeConfig:
    """The lane-change NMPC formulation and solver settings (``lane_change`` section)."""
    from maneuvers import LaneChangeConfig

    lc = cfg.lane_change
    return LaneChangeConfig(
        horizon_steps=lc.horizon_steps, dt_s=lc.dt_s, solver=lc.solver,
        max_iterations=lc.max_iterations, corridor_margin_m=lc.corridor_margin_m,
        obstacle_margin_m=lc.obstacle_margin_m, w_lateral=lc.w_lateral,
        w_heading=lc.w_heading, w_speed=lc.w_speed, w_accel=lc.w_accel, w_steer=lc.w_steer,
        w_steer_rate=lc.w_steer_rate, w_jerk=lc.w_jerk, w_lat_jerk=lc.w_lat_jerk,
        comfort=lane_change_comfort(cfg), codegen=lc.codegen,
    )


def cim_lane_change_config(cfg: Config) -> LaneChangeConfig:
    """The NMPC of the CIM's closed-loop obstacle lane changes: the ``lane_change`` section
    with its ``cim_*`` horizon, stage length and iteration cap (two obstacle slots)."""
    lc = cfg.lane_change
    return replace(lane_change_config(cfg), horizon_steps=lc.cim_horizon_steps,
                   dt_s=lc.cim_dt_s, max_iterations=lc.cim_max_iterations, max_obstacles=2)


def receding_lane_change_config(cfg: Config) -> LaneChangeConfig | None:
    """The per-tick NMPC of a released lane change (``lane_change.receding*``; RTI, two
    obstacle slots), None when ``lane_change.receding`` is off."""
    lc = cfg.lane_change
    if not lc.receding:
        return None
    return replace(lane_change_config(cfg), horizon_steps=lc.receding_horizon_steps,
                   dt_s=lc.receding_dt_s, max_iterations=lc.cim_max_iterations,
                   max_obstacles=2, solver="rti")


def turnaround_config(cfg: Config) -> TurnaroundConfig:
    """The U-turn / K-point-turn problems (``turnaround`` section)."""
    from maneuvers import TurnaroundConfig

    t = cfg.turnaround
    return TurnaroundConfig(
        intervals_per_phase=t.intervals_per_phase, u_turn_intervals=t.u_turn_intervals,
        max_phases=t.max_phases, edge_margin_m=t.edge_margin_m, max_speed_mps=t.max_speed_mps,
        max_iterations=t.max_iterations, probe_iterations=t.probe_iterations,
        w_time=t.w_time, w_steer_rate=t.w_steer_rate, w_jerk=t.w_jerk,
    )


def cim_turnaround_config(cfg: Config) -> TurnaroundConfig:
    """The CIM's closed-loop turnarounds: the ``turnaround`` section with its
    ``cim_edge_margin_m``."""
    return replace(turnaround_config(cfg), edge_margin_m=cfg.turnaround.cim_edge_margin_m)


def acc_params(cfg: Config) -> AccParams:
    """The ACC QP (``acc`` section)."""
    from controllers import AccParams

    a = cfg.acc
    return AccParams(
        horizon_steps=a.horizon_steps, dt_s=a.dt_s, standstill_gap_m=a.standstill_gap_m,
        time_gap_s=a.time_gap_s, accel_min_mps2=a.accel_min_mps2,
        accel_max_mps2=a.accel_max_mps2, jerk_max_mps3=a.jerk_max_mps3,
        safe_standstill_gap_m=a.safe_standstill_gap_m, safe_time_gap_s=a.safe_time_gap_s,
        far_gap_m=a.far_gap_m, emergency_decel_mps2=a.emergency_decel_mps2,
        emergency_ttc_s=a.emergency_ttc_s, fallback_decel_mps2=a.fallback_decel_mps2,
        w_gap=a.w_gap, w_rel_speed=a.w_rel_speed, w_speed=a.w_speed, w_accel=a.w_accel,
        w_jerk=a.w_jerk, max_iter=a.max_iter,
    )


def profile_limits(cfg: Config) -> ProfileLimits:
    """Speed-profile limits: the ``profile`` section, each capped by the vehicle's limit."""
    from controllers import ProfileLimits

    p, v = cfg.profile, cfg.vehicle
    return ProfileLimits(
        max_speed_mps=v.max_speed_mps, reverse_max_speed_mps=v.max_reverse_speed_mps,
        max_accel_mps2=min(v.max_accel_mps2, p.max_accel_mps2),
        max_decel_mps2=min(v.max_decel_mps2, p.max_decel_mps2),
        max_jerk_mps3=min(v.max_jerk_mps3, p.max_jerk_mps3),
        max_lat_accel_mps2=min(v.max_lat_accel_mps2, p.max_lat_accel_mps2),
        stop_tolerance_m=p.stop_tolerance_m,
        # a stop that cannot be made on the line comfortably uses the vehicle's own limits
        firm_decel_mps2=max(v.max_decel_mps2, p.max_decel_mps2),
        firm_jerk_mps3=max(v.max_jerk_mps3, p.max_jerk_mps3),
    )


def steering_params(cfg: Config) -> SteeringParams:
    """The LQR steering controller: gains from ``steering``, limits from ``vehicle``."""
    from controllers import SteeringParams

    s, v = cfg.steering, cfg.vehicle
    return SteeringParams(
        wheelbase_m=v.wheelbase_m, max_steer_rad=v.max_steer_rad,
        max_steer_rate_radps=v.max_steer_rate_radps, min_length_m=s.min_length_m,
        preview_time_s=s.preview_time_s, heading_weight=s.heading_weight,
        search_window_m=s.search_window_m,
    )


def speed_controller_params(cfg: Config) -> SpeedControllerParams:
    """The PI speed controller (``speed_control`` section)."""
    from controllers import SpeedControllerParams

    s = cfg.speed_control
    return SpeedControllerParams(
        kp_per_s=s.kp_per_s, ki_per_s2=s.ki_per_s2, accel_min_mps2=s.accel_min_mps2,
        accel_max_mps2=s.accel_max_mps2, anti_windup=s.anti_windup,
        integrator_limit_mps2=s.integrator_limit_mps2,
    )


def lidar_model(cfg: Config) -> LidarModel:
    """The simulated scanner (``lidar`` section, beam spacing ``sim.lidar_resolution_deg``)."""
    from ssti_plan.perception import LidarModel, Pose2D

    li = cfg.lidar
    return LidarModel(
        fov_rad=math.radians(li.fov_deg), resolution_rad=math.radians(cfg.sim.lidar_resolution_deg),
        range_max_m=li.range_max_m, range_min_m=li.range_min_m,
        range_noise_std_m=li.range_noise_std_m, rate_hz=li.rate_hz,
        mount=Pose2D(li.mount_x_m, 0.0, 0.0),
    )


def cim_params(cfg: Config) -> CimParams:
    """The CIM's thresholds (``cim`` section) with the footprint and turn radius of
    ``vehicle`` (front_m / rear_m measured from the rear axle)."""
    from ssti_plan.cim import CimParams

    v = cfg.vehicle
    return CimParams(front_m=v.length_m - v.rear_overhang_m, rear_m=v.rear_overhang_m,
                     width_m=v.width_m, min_turn_radius_m=v.min_turn_radius_m,
                     lane_width_m=cfg.map.default_lane_width_m,
                     max_lat_accel_mps2=v.max_lat_accel_mps2,
                     max_steer_rate_radps=v.max_steer_rate_radps, wheelbase_m=v.wheelbase_m,
                     **cfg.cim.model_dump())


def safety_params(cfg: Config) -> SafetyParams:
    """The Vehicle Controller's safety monitor (``collision`` section)."""
    from ssti_plan.nodes.safety_monitor import SafetyParams

    c = cfg.collision
    return SafetyParams(enabled=c.monitor, horizon_s=c.monitor_horizon_s,
                        margin_m=c.safety_margin_m,
                        trigger_decel_mps2=c.monitor_trigger_decel_mps2,
                        brake_mps2=c.monitor_brake_mps2, hold_s=c.monitor_hold_s)


__all__ = [
    "acc_params",
    "cim_lane_change_config",
    "receding_lane_change_config",
    "cim_params",
    "cim_turnaround_config",
    "lane_change_comfort",
    "lane_change_config",
    "lidar_model",
    "profile_limits",
    "routing_params",
    "safety_params",
    "speed_controller_params",
    "steering_params",
    "turnaround_config",
    "vehicle_params",
]
