"""Configuration: YAML files validated by pydantic models (see docs/config.md).

:mod:`ssti_plan.config.adapters` turns a Config into the nodes' parameter objects.
"""

from ssti_plan.config.loader import (
    ConfigError,
    LoadedConfig,
    default_config,
    load_config,
    parse_override,
)
from ssti_plan.config.schema import (
    AccSection,
    CimConfig,
    CollisionConfig,
    Config,
    LaneChangeSection,
    LidarConfig,
    MapConfig,
    ProfileSection,
    RoutingConfig,
    ServiceConfig,
    SimConfig,
    SpeedControlSection,
    SteeringSection,
    TurnaroundSection,
    VehicleConfig,
)

__all__ = [
    "AccSection",
    "CimConfig",
    "CollisionConfig",
    "Config",
    "LaneChangeSection",
    "LidarConfig",
    "ProfileSection",
    "RoutingConfig",
    "ServiceConfig",
    "SimConfig",
    "SpeedControlSection",
    "SteeringSection",
    "TurnaroundSection",
    "ConfigError",
    "LoadedConfig",
    "MapConfig",
    "VehicleConfig",
    "default_config",
    "load_config",
    "parse_override",
]
