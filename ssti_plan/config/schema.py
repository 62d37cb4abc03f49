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


class Config(Section):
    """The whole effective configuration."""

    vehicle: VehicleConfig = VehicleConfig()
    map: MapConfig = MapConfig()
    sim: SimConfig = SimConfig()


SectionName = Literal["vehicle", "map", "sim"]
