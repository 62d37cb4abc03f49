"""The configuration schema: nested, frozen pydantic models.

Every key carries its unit in its name and a range; unknown keys are rejected. Sections are
added here as the nodes that own them land (see docs/config.md for every key).
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class Section(BaseModel):
    """Base of every config section: frozen, unknown keys rejected."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class VehicleConfig(Section):
    """The ego vehicle (state and footprint referenced to the rear axle)."""

    length_m: float = Field(4.8, gt=1.0, le=20.0, description="overall length [m]")
    width_m: float = Field(1.9, gt=0.5, le=4.0, description="overall width [m]")
    wheelbase_m: float = Field(2.8, gt=0.5, le=10.0, description="rear to front axle [m]")
    rear_overhang_m: float = Field(
        1.0, ge=0.0, le=5.0, description="rear bumper to rear axle [m]"
    )
    min_turn_radius_m: float = Field(
        6.0, gt=1.0, le=50.0, description="minimum turn radius of the rear axle centre [m]"
    )
    max_steer_rate_radps: float = Field(
        0.7, gt=0.0, le=5.0, description="steering-angle rate limit [rad/s]"
    )
    max_accel_mps2: float = Field(2.0, gt=0.0, le=10.0, description="comfort acceleration [m/s^2]")
    max_decel_mps2: float = Field(3.5, gt=0.0, le=12.0, description="comfort braking [m/s^2]")
    max_jerk_mps3: float = Field(3.0, gt=0.0, le=50.0, description="comfort jerk [m/s^3]")
    max_lat_accel_mps2: float = Field(
        2.5, gt=0.0, le=10.0, description="lateral-acceleration comfort limit [m/s^2]"
    )
    max_speed_mps: float = Field(20.0, gt=0.0, le=70.0, description="top speed [m/s]")
    max_reverse_speed_mps: float = Field(
        2.5, gt=0.0, le=10.0, description="top speed in reverse [m/s]"
    )

    @model_validator(mode="after")
    def _geometry(self) -> VehicleConfig:
        if self.rear_overhang_m + self.wheelbase_m >= self.length_m:
            raise ValueError(
                f"rear_overhang_m + wheelbase_m ({self.rear_overhang_m} + {self.wheelbase_m}) "
                f"must be less than length_m ({self.length_m})"
            )
        if self.min_turn_radius_m <= self.wheelbase_m * 0.5:
            raise ValueError(
                f"min_turn_radius_m ({self.min_turn_radius_m}) is implausibly small for "
                f"wheelbase_m {self.wheelbase_m} (steer angle would exceed 63 degrees)"
            )
        return self

    @property
    def max_steer_rad(self) -> float:
        """Steer angle at the minimum turn radius [rad] (bicycle model about the rear axle)."""
        return math.atan(self.wheelbase_m / self.min_turn_radius_m)

    @property
    def front_overhang_m(self) -> float:
        """Front axle to front bumper [m]."""
        return self.length_m - self.wheelbase_m - self.rear_overhang_m


class MapConfig(Section):
    """How RNDF maps are turned into metric geometry."""

    default_lane_width_m: float = Field(
        3.66, gt=1.5, le=10.0, description="lane width where the RNDF gives none [m] (12 ft)"
    )
    strict: bool = Field(False, description="treat tolerated RNDF/MDF deviations as errors")


class SimConfig(Section):
    """The closed-loop simulator and the node rates."""

    control_hz: float = Field(50.0, ge=10.0, le=500.0,
                              description="vehicle controller and plant rate [Hz]")
    plan_hz: float = Field(10.0, ge=1.0, le=50.0,
                           description="deliberative rate: perception, CIM, profiles [Hz]")
    lidar: bool = Field(True, description="scan with the simulated LIDAR (else ground truth)")
    lidar_resolution_deg: float = Field(0.5, ge=0.1, le=2.0,
                                        description="angle between LIDAR beams [deg]")
    steer_lag_s: float = Field(0.1, ge=0.0, le=1.0, description="steering actuator lag [s]")
    accel_lag_s: float = Field(0.25, ge=0.0, le=2.0,
                               description="drive/brake actuator lag [s]")

    @model_validator(mode="after")
    def _rates(self) -> SimConfig:
        ratio = self.control_hz / self.plan_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"control_hz ({self.control_hz}) must be a whole multiple of "
                             f"plan_hz ({self.plan_hz})")
        return self


class RoutingConfig(Section):
    """Route management: the lane-graph cost model (penalties in metres of extra driving)."""

    turn_penalty_m: float = Field(10.0, ge=0.0, le=1000.0,
                                  description="added to an exit that turns [m]")
    straight_tolerance_deg: float = Field(30.0, ge=0.0, le=180.0,
                                          description="exits turning less count as straight [deg]")
    lane_change_penalty_m: float = Field(5.0, ge=0.0, le=1000.0,
                                         description="added to every lane change [m]")
    u_turn_penalty_m: float = Field(50.0, ge=0.0, le=10000.0,
                                    description="added to every RNDF U-turn exit [m]")
    zone_factor: float = Field(1.2, ge=1.0, le=5.0,
                               description="zone distances are straight lines times this [-]")
    objective: Literal["distance", "time"] = Field(
        "distance", description="Dijkstra objective: metres or seconds at the MDF limits")
    default_speed_mps: float = Field(4.4704, gt=0.0, le=70.0,
                                     description="speed where the MDF gives none [m/s] (10 mph)")
    engine: Literal["scipy", "networkx", "astar"] = Field(
        "scipy", description="shortest-path engine (all give the same costs)")


class LaneChangeSection(Section):
    """The lane-change NMPC (CasADi) and its comfort reference."""

    horizon_steps: int = Field(50, ge=5, le=400, description="NMPC stages N [-]")
    dt_s: float = Field(0.2, gt=0.0, le=1.0, description="NMPC stage length [s]")
    solver: Literal["ipopt", "fatrop"] = Field("ipopt", description="NLP solver")
    max_iterations: int = Field(200, ge=1, le=10000, description="solver iteration cap [-]")
    corridor_margin_m: float = Field(0.1, ge=0.0, le=2.0,
                                     description="footprint corners to corridor bounds [m]")
    obstacle_margin_m: float = Field(0.2, ge=0.0, le=5.0,
                                     description="added to obstacle ellipse semi-axes [m]")
    w_lateral: float = Field(1.0, ge=0.0, le=1e4, description="lateral tracking weight [-]")
    w_heading: float = Field(1.0, ge=0.0, le=1e4, description="heading tracking weight [-]")
    w_speed: float = Field(0.5, ge=0.0, le=1e4, description="speed tracking weight [-]")
    w_accel: float = Field(0.1, ge=0.0, le=1e4, description="acceleration weight [-]")
    w_steer: float = Field(1.0, ge=0.0, le=1e4, description="steer angle weight [-]")
    w_steer_rate: float = Field(10.0, ge=0.0, le=1e4, description="steer rate weight [-]")
    w_jerk: float = Field(0.1, ge=0.0, le=1e4, description="longitudinal jerk weight [-]")
    w_lat_jerk: float = Field(0.05, ge=0.0, le=1e4, description="lateral jerk weight [-]")
    comfort_lat_accel_mps2: float = Field(1.0, gt=0.0, le=10.0,
                                          description="peak lateral acceleration [m/s^2]")
    comfort_lat_jerk_mps3: float = Field(1.0, gt=0.0, le=50.0,
                                         description="peak lateral jerk [m/s^3]")
    min_duration_s: float = Field(3.0, gt=0.0, le=30.0,
                                  description="never plan a lane change shorter [s]")
    cim_horizon_steps: int = Field(
        60, ge=5, le=400, description="NMPC stages of the CIM's closed-loop lane changes [-]")
    cim_dt_s: float = Field(0.15, gt=0.0, le=1.0,
                            description="NMPC stage length of the closed-loop lane changes [s]")
    cim_max_iterations: int = Field(
        150, ge=1, le=10000, description="solver iteration cap of the closed-loop lane changes [-]")
    receding: bool = Field(
        True, description="re-solve a released lane change every deliberative tick (the "
                          "receding-horizon NMPC, SQP real-time iteration) until it settles")
    receding_horizon_steps: int = Field(
        50, ge=5, le=400, description="NMPC stages of the receding lane change [-]")
    receding_dt_s: float = Field(
        0.1, gt=0.0, le=1.0, description="NMPC stage length of the receding lane change: the "
                                         "deliberative period, so that a tick shifts one stage [s]")
    codegen: bool = Field(
        False, description="evaluate the NMPC as compiled C (gcc; cached on disk by a hash of "
                           "the formulation; the first build compiles for ~30-60 s per "
                           "formulation, later ticks are ~1.2-1.7x faster)")


class TurnaroundSection(Section):
    """U-turn and multi-point (K-point) turn optimal-control problems."""

    intervals_per_phase: int = Field(14, ge=2, le=200, description="RK4 intervals per phase [-]")
    u_turn_intervals: int = Field(30, ge=2, le=400, description="intervals of the U-turn [-]")
    max_phases: int = Field(9, ge=3, le=21, description="largest K-turn phase count tried [-]")
    edge_margin_m: float = Field(0.05, ge=0.0, le=2.0,
                                 description="footprint to road edges at the nodes [m]")
    max_speed_mps: float = Field(3.0, gt=0.0, le=10.0,
                                 description="forward speed limit during a turnaround [m/s]")
    max_iterations: int = Field(300, ge=1, le=10000, description="IPOPT iteration cap [-]")
    probe_iterations: int = Field(40, ge=1, le=10000,
                                  description="iteration cap of probing attempts [-]")
    w_time: float = Field(1.0, ge=0.0, le=1e4, description="duration weight [-]")
    w_steer_rate: float = Field(1.0, ge=0.0, le=1e4, description="steer rate weight [-]")
    w_jerk: float = Field(0.1, ge=0.0, le=1e4, description="jerk weight [-]")
    cim_edge_margin_m: float = Field(
        0.25, ge=0.0, le=2.0,
        description="footprint to road edges of the CIM's closed-loop turnarounds [m]")

    @model_validator(mode="after")
    def _odd(self) -> TurnaroundSection:
        if self.max_phases % 2 == 0:
            raise ValueError(f"max_phases ({self.max_phases}) must be odd")
        return self


class AccSection(Section):
    """Adaptive cruise control (OSQP linear MPC)."""

    horizon_steps: int = Field(30, ge=2, le=300, description="MPC horizon N [-]")
    dt_s: float = Field(0.1, gt=0.0, le=1.0, description="MPC step [s]")
    standstill_gap_m: float = Field(5.0, gt=0.0, le=50.0, description="desired gap at rest [m]")
    time_gap_s: float = Field(1.8, ge=0.8, le=2.2, description="desired time gap (ISO 15622) [s]")
    accel_min_mps2: float = Field(-3.5, ge=-10.0, lt=0.0, description="comfort braking [m/s^2]")
    accel_max_mps2: float = Field(2.0, gt=0.0, le=10.0, description="comfort acceleration [m/s^2]")
    jerk_max_mps3: float = Field(2.5, gt=0.0, le=50.0, description="upward jerk limit [m/s^3]")
    safe_standstill_gap_m: float = Field(2.0, gt=0.0, le=50.0,
                                         description="never-undercut gap at rest [m]")
    safe_time_gap_s: float = Field(0.6, ge=0.0, le=5.0,
                                   description="never-undercut time gap [s]")
    far_gap_m: float = Field(200.0, gt=0.0, le=1000.0,
                             description="leads farther than this are ignored [m]")
    emergency_decel_mps2: float = Field(8.0, gt=0.0, le=12.0,
                                        description="emergency-layer braking [m/s^2]")
    emergency_ttc_s: float = Field(1.0, gt=0.0, le=10.0,
                                   description="emergency layer acts below this TTC [s]")
    fallback_decel_mps2: float = Field(3.0, gt=0.0, le=12.0,
                                       description="braking when the QP fails [m/s^2]")
    w_gap: float = Field(0.2, ge=0.0, le=1e4, description="gap tracking weight [-]")
    w_rel_speed: float = Field(1.0, ge=0.0, le=1e4, description="relative speed weight [-]")
    w_speed: float = Field(1.0, ge=0.0, le=1e4, description="set-speed weight [-]")
    w_accel: float = Field(1.0, ge=0.0, le=1e4, description="acceleration weight [-]")
    w_jerk: float = Field(0.5, ge=0.0, le=1e4, description="jerk weight [-]")
    max_iter: int = Field(1000, ge=1, le=100000, description="OSQP iteration cap [-]")

    @model_validator(mode="after")
    def _gaps(self) -> AccSection:
        if self.safe_standstill_gap_m > self.standstill_gap_m:
            raise ValueError(f"safe_standstill_gap_m ({self.safe_standstill_gap_m}) must not "
                             f"exceed standstill_gap_m ({self.standstill_gap_m})")
        return self


class ProfileSection(Section):
    """Jerk-limited speed profiles (ruckig); each limit is also capped by the vehicle's."""

    max_accel_mps2: float = Field(1.5, gt=0.0, le=10.0, description="acceleration [m/s^2]")
    max_decel_mps2: float = Field(2.5, gt=0.0, le=12.0, description="braking [m/s^2]")
    max_jerk_mps3: float = Field(1.5, gt=0.0, le=50.0, description="jerk [m/s^3]")
    max_lat_accel_mps2: float = Field(2.0, gt=0.0, le=10.0,
                                      description="lateral acceleration in curves [m/s^2]")
    stop_tolerance_m: float = Field(0.1, gt=0.0, le=5.0, description="accepted stop error [m]")


class SteeringSection(Section):
    """LQR path-tracking steering controller."""

    min_length_m: float = Field(3.0, gt=0.0, le=50.0,
                                description="closed-loop length at low speed [m]")
    preview_time_s: float = Field(0.8, gt=0.0, le=5.0,
                                  description="closed-loop length per speed [s]")
    heading_weight: float = Field(0.0, ge=0.0, le=100.0, description="extra heading weight [-]")
    search_window_m: float = Field(10.0, gt=0.0, le=200.0,
                                   description="projection search window [m]")


class SpeedControlSection(Section):
    """Feed-forward + PI speed controller."""

    kp_per_s: float = Field(1.0, gt=0.0, le=50.0, description="proportional gain [1/s]")
    ki_per_s2: float = Field(0.3, ge=0.0, le=50.0, description="integral gain [1/s^2]")
    accel_min_mps2: float = Field(-4.0, ge=-12.0, lt=0.0, description="command floor [m/s^2]")
    accel_max_mps2: float = Field(2.0, gt=0.0, le=10.0, description="command ceiling [m/s^2]")
    integrator_limit_mps2: float = Field(2.0, gt=0.0, le=10.0,
                                         description="bound on the integral term [m/s^2]")
    anti_windup: bool = Field(True, description="conditional integration")


class CimConfig(Section):
    """The CIM (advanced navigation) decision thresholds; the names are those of
    ``ssti_plan.cim.CimParams`` (docs/cim.md). The vehicle's footprint and turn radius come
    from the ``vehicle`` section."""

    view_range_m: float = Field(60.0, gt=0.0, le=500.0,
                                description="objects further ahead are not acted on [m]")
    static_speed_mps: float = Field(0.5, ge=0.0, le=5.0,
                                    description="a mover slower than this is stationary [m/s]")
    faster_margin_mps: float = Field(
        0.3, ge=0.0, le=10.0, description="a mover at least (desired - this) fast: carry on [m/s]")
    obstacle_margin_m: float = Field(
        2.0, ge=0.0, le=50.0, description="lane change ends this far before the obstacle [m]")
    return_gap_m: float = Field(
        6.0, ge=0.0, le=100.0, description="rear bumper past the obstacle before returning [m]")
    merge_gap_m: float = Field(
        4.0, ge=0.0, le=100.0, description="gap to a mover when pulling back behind it [m]")
    back_clear_m: float = Field(
        8.0, ge=0.0, le=100.0, description="target lane free this far behind the rear [m]")
    exit_margin_m: float = Field(
        5.0, ge=0.0, le=100.0, description="last lane change ends this far before the exit [m]")
    static_return_gap_m: float = Field(
        1.0, ge=0.0, le=100.0,
        description="slow return: rear bumper past a stationary obstacle before returning [m]")
    slow_exit_margin_m: float = Field(
        2.0, ge=0.0, le=100.0, description="slow return: the change ends this far before the exit [m]")
    slow_return_min_mps: float = Field(
        1.0, gt=0.0, le=20.0, description="slow return: the lowest speed it is driven at [m/s]")
    abort_speed_margin_mps: float = Field(
        1.0, ge=0.0, le=20.0, description="aborting a pass: stay this much slower [m/s]")
    stopped_mps: float = Field(0.1, ge=0.0, le=2.0, description="standstill threshold [m/s]")
    backup_distance_m: float = Field(6.0, ge=0.0, le=50.0,
                                     description="back up this far in front of a blockage [m]")
    backup_clear_m: float = Field(2.0, ge=0.0, le=20.0,
                                  description="kept free behind after backing up [m]")
    max_space_behind_m: float = Field(
        15.0, ge=0.0, le=100.0, description="most space behind reported for a turnaround [m]")
    approach_clear_s: float = Field(
        30.0, ge=0.0, le=300.0,
        description="wait for opposing movers reaching the turn area within this [s]")
    turn_area_behind_m: float = Field(12.0, ge=0.0, le=100.0,
                                      description="turn area behind the rear axle [m]")
    turn_area_ahead_m: float = Field(25.0, ge=0.0, le=200.0,
                                     description="turn area ahead of the rear axle [m]")
    turn_margin_m: float = Field(1.0, ge=0.0, le=20.0,
                                 description="turnaround rectangle to the blockage [m]")
    pass_horizon_step_s: float = Field(0.25, gt=0.0, le=5.0,
                                       description="time step of the pass-window check [s]")
    stopped_lead_timeout_s: float = Field(
        8.0, ge=0.0, le=600.0,
        description="at rest behind a stationary lead this long: it is a blockage [s]")
    max_cut_in_decel_mps2: float = Field(
        2.0, gt=0.0, le=10.0,
        description="gap acceptance: no lane change makes a car brake harder [m/s^2]")


class LidarConfig(Section):
    """The simulated LIDAR scanner (the beam spacing is ``sim.lidar_resolution_deg``)."""

    range_max_m: float = Field(200.0, gt=1.0, le=1000.0, description="maximum range [m]")
    range_min_m: float = Field(0.5, ge=0.0, le=10.0, description="blind zone [m]")
    range_noise_std_m: float = Field(0.02, ge=0.0, le=1.0, description="range noise std [m]")
    rate_hz: float = Field(12.5, gt=0.0, le=100.0, description="sweep rate [Hz]")
    fov_deg: float = Field(360.0, gt=0.0, le=360.0, description="field of view [deg]")
    mount_x_m: float = Field(1.5, ge=-10.0, le=10.0,
                             description="scanner ahead of the rear axle [m]")

    @model_validator(mode="after")
    def _ranges(self) -> LidarConfig:
        if self.range_min_m >= self.range_max_m:
            raise ValueError(f"range_min_m ({self.range_min_m}) must be below range_max_m "
                             f"({self.range_max_m})")
        return self


class CollisionConfig(Section):
    """FCL collision checking."""

    safety_margin_m: float = Field(0.3, ge=0.0, le=5.0,
                                   description="the gap the safety monitor keeps at its stop, "
                                   "and the clearance below which the run metrics count a "
                                   "margin violation [m]")
    monitor: bool = Field(True, description="the Vehicle Controller's safety monitor brakes "
                          "when a predicted contact needs more than monitor_trigger_decel_mps2")
    monitor_horizon_s: float = Field(3.0, gt=0.0, le=10.0,
                                     description="the safety monitor's prediction horizon [s]")
    monitor_trigger_decel_mps2: float = Field(
        5.0, gt=0.0, le=12.0, description="the monitor intervenes when stopping short of the "
        "first predicted contact needs more than this [m/s^2]")
    monitor_brake_mps2: float = Field(8.0, gt=0.0, le=12.0,
                                      description="the monitor's emergency brake [m/s^2]")
    monitor_hold_s: float = Field(0.5, ge=0.0, le=10.0,
                                  description="the monitor holds the stopped car this long "
                                  "before handing back to the planner [s]")


class ServiceConfig(Section):
    """The HTTP service (``ssti-plan serve``)."""

    host: str = Field("127.0.0.1", min_length=1, max_length=255,
                      description="bind address (loopback by default)")
    port: int = Field(8080, ge=0, le=65535, description="TCP port (0: any free port)")
    workers: int = Field(1, ge=1, le=64, description="worker processes [-]")
    max_body_bytes: int = Field(4_000_000, ge=1024, le=1_000_000_000,
                                description="largest request body [bytes]")
    solver_time_limit_s: float = Field(10.0, gt=0.0, le=600.0,
                                       description="per-request solver wall-time limit [s]")
    max_maps: int = Field(32, ge=1, le=10000, description="maps kept per worker [-]")
    max_sessions: int = Field(256, ge=1, le=100000, description="vehicle sessions per worker [-]")
    max_simulations: int = Field(16, ge=1, le=1000, description="simulations queued or running at once [-]")
    simulation_threads: int = Field(1, ge=1, le=16,
                                    description="simulations run at once per worker [-]")


class Config(Section):
    """The whole effective configuration."""

    vehicle: VehicleConfig = VehicleConfig()
    map: MapConfig = MapConfig()
    sim: SimConfig = SimConfig()
    routing: RoutingConfig = RoutingConfig()
    lane_change: LaneChangeSection = LaneChangeSection()
    turnaround: TurnaroundSection = TurnaroundSection()
    acc: AccSection = AccSection()
    profile: ProfileSection = ProfileSection()
    steering: SteeringSection = SteeringSection()
    speed_control: SpeedControlSection = SpeedControlSection()
    cim: CimConfig = CimConfig()
    lidar: LidarConfig = LidarConfig()
    collision: CollisionConfig = CollisionConfig()
    service: ServiceConfig = ServiceConfig()


SectionName = Literal["vehicle", "map", "sim", "routing", "lane_change", "turnaround", "acc",
                      "profile", "steering", "speed_control", "cim", "lidar", "collision",
                      "service"]
