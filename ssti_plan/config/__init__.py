"""Configuration: YAML files validated by pydantic models (see docs/config.md)."""

from ssti_plan.config.loader import (
    ConfigError,
    LoadedConfig,
    default_config,
    load_config,
    parse_override,
)
from ssti_plan.config.schema import Config, MapConfig, VehicleConfig

__all__ = [
    "Config",
    "ConfigError",
    "LoadedConfig",
    "MapConfig",
    "VehicleConfig",
    "default_config",
    "load_config",
    "parse_override",
]
