"""Jerk-limited speed profiles along a path, computed with ruckig (docs/controllers.md).

* ``model``: ``SpeedProfile`` (constant-jerk phases, evaluated at any time or distance) and its
  vocabulary (``ProfileLimits``, ``ProfileStatus``, ``ProfileKind``, ``Phase``, states,
  samples);
* ``envelope``: the curvature speed cap and the forward/backward-pass envelope;
* ``profiler``: ``SpeedProfiler``, one reused ruckig instance: set speed, stop, curve,
  multi-point turn;
* ``curve``: the braking-feasibility governor behind ``SpeedProfiler.curve``.
"""

from controllers.profiles.envelope import curvature_speed_limit, speed_envelope
from controllers.profiles.model import (
    Phase,
    ProfileKind,
    ProfileLimits,
    ProfileSamples,
    ProfileState,
    ProfileStatus,
    SpeedProfile,
)
from controllers.profiles.profiler import SpeedProfiler

__all__ = [
    "Phase",
    "ProfileKind",
    "ProfileLimits",
    "ProfileSamples",
    "ProfileState",
    "ProfileStatus",
    "SpeedProfile",
    "SpeedProfiler",
    "curvature_speed_limit",
    "speed_envelope",
]
