"""Scenario files: YAML validated like the config (unknown keys rejected, errors name the key).

A scenario says which map and mission to drive, where the ego starts, which scripted traffic
is there, config overrides, when to end, and optionally what must happen (expectations), which
tests check. The schema is documented in docs/scenarios.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ssti_plan.config.loader import ConfigError, _key_lines, read_yaml_file
from ssti_plan.validation import first_non_finite


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _check_wp_id(v: str) -> str:
    parts = v.split(".")
    if len(parts) != 3 or not all(p.isdigit() for p in parts):
        raise ValueError(f"{v!r} is not a waypoint id like 1.2.3")
    return v


class PoseStart(_Model):
    """A start pose in the map's local metric frame (rear axle)."""

    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = Field(0.0, ge=0.0, le=40.0)


class WaypointStart(_Model):
    """Start on a waypoint, heading along its lane."""

    waypoint: str
    v_mps: float = Field(0.0, ge=0.0, le=40.0)

    _wp = field_validator("waypoint")(_check_wp_id)


class SpeedPoint(_Model):
    """One knot of a mover's speed profile: at time ``t_s`` or at distance ``s_m`` along its
    path, the mover's speed becomes ``v_mps`` (linear in between)."""

    t_s: float | None = Field(None, ge=0.0)
    s_m: float | None = Field(None, ge=0.0)
    v_mps: float = Field(..., ge=0.0, le=40.0)

    @model_validator(mode="after")
    def _one_axis(self) -> SpeedPoint:
        if (self.t_s is None) == (self.s_m is None):
            raise ValueError("give exactly one of t_s or s_m")
        return self


class StaticObstacle(_Model):
    """A parked car, a barrier: a box at a pose, or at a waypoint (centred on it)."""

    kind: Literal["static"] = "static"
    id: str
    x_m: float | None = None
    y_m: float | None = None
    yaw_rad: float = 0.0
    waypoint: str | None = None
    offset_m: float = Field(0.0, description="along the lane from the waypoint [m]")
    lateral_m: float = Field(0.0, description="left of the lane centre [m]")
    length_m: float = Field(4.5, gt=0.1, le=30.0)
    width_m: float = Field(1.8, gt=0.1, le=5.0)
    appear_at_s: float = Field(0.0, ge=0.0, description="it is there from this simulated "
                               "time on (a surprise: something falls on the road) [s]")
    appear_within_m: float | None = Field(
        None, gt=0.0, le=500.0, description="it appears (and stays) once the ego's rear axle "
        "comes within this distance of its centre (a surprise from behind an occlusion) [m]")

    @model_validator(mode="after")
    def _where(self) -> StaticObstacle:
        if self.waypoint is None and (self.x_m is None or self.y_m is None):
            raise ValueError("a static obstacle needs waypoint or both x_m and y_m")
        if self.waypoint is not None:
            _check_wp_id(self.waypoint)
        return self


class Mover(_Model):
    """A vehicle following lanes from a start waypoint through listed waypoints, with a
    speed profile in time or distance (it may speed up, slow down, stop)."""

    kind: Literal["mover"] = "mover"
    id: str
    start: str = Field(..., description="start waypoint id")
    start_offset_m: float = Field(0.0, description="along the lane from the start waypoint [m]")
    via: tuple[str, ...] = Field((), description="waypoints to route through, in order")
    speed: tuple[SpeedPoint, ...] = Field(..., min_length=1)
    length_m: float = Field(4.5, gt=0.1, le=30.0)
    width_m: float = Field(1.8, gt=0.1, le=5.0)
    at_end: Literal["stop", "leave"] = Field(
        "stop", description="at the end of its path: stop there, or leave the map")

    @field_validator("start")
    @classmethod
    def _start(cls, v: str) -> str:
        return _check_wp_id(v)

    @field_validator("via")
    @classmethod
    def _via(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(_check_wp_id(x) for x in v)


class RecordedPoint(_Model):
    """One state of a recorded trajectory: the box centre at time ``t_s``."""

    t_s: float = Field(..., ge=0.0)
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = Field(0.0, ge=0.0, le=80.0)


class Recorded(_Model):
    """A vehicle replaying a recorded trajectory (a CommonRoad dynamic obstacle): its box is at
    the first point until ``t_s`` of it, moves linearly between points (yaw along the shorter
    way), and after the last point leaves the map (``at_end: leave``, the default) or stays
    there (``stop``)."""

    kind: Literal["recorded"] = "recorded"
    id: str
    points: tuple[RecordedPoint, ...] = Field(..., min_length=1)
    length_m: float = Field(4.5, gt=0.1, le=30.0)
    width_m: float = Field(1.8, gt=0.1, le=5.0)
    at_end: Literal["stop", "leave"] = "leave"

    @model_validator(mode="after")
    def _increasing(self) -> Recorded:
        t = [p.t_s for p in self.points]
        if any(b <= a for a, b in zip(t, t[1:], strict=False)):
            raise ValueError("recorded points must have increasing t_s")
        return self


Traffic = Annotated[StaticObstacle | Mover | Recorded, Field(discriminator="kind")]


class EndConditions(_Model):
    time_limit_s: float = Field(600.0, gt=0.0, le=36000.0, description="simulated time [s]")
    stop_after_checkpoints: int | None = Field(
        None, ge=1, description="end once this many mission checkpoints are reached"
    )


class Expectations(_Model):
    """What must happen; a run meets its expectations when all hold."""

    completed: bool | None = None
    outcome: Literal["completed", "unreachable", "time_limit"] | None = Field(
        None, description="how the run ends: completed, unreachable (no route around a "
        "blockage: exit 3) or time_limit")
    events_in_order: tuple[str, ...] = Field((), description="event kinds, as a subsequence")
    events_absent: tuple[str, ...] = ()
    min_checkpoints: int | None = Field(None, ge=0)
    max_collisions: int = Field(0, ge=0)
    max_road_violations: int = Field(0, ge=0)


class Scenario(_Model):
    name: str
    description: str = ""
    map: str = Field(..., description="built-in map name or a path to an RNDF")
    mission: str | tuple[int, ...] = Field(
        ..., description="built-in MDF name / MDF path, or a list of checkpoint ids"
    )
    start: WaypointStart | PoseStart | None = None
    traffic: tuple[Traffic, ...] = ()
    config: dict[str, Any] = Field(default_factory=dict,
                                   description="overrides, dotted keys: vehicle.length_m")
    end: EndConditions = EndConditions()
    expect: Expectations | None = None
    seed: int = 0

    @model_validator(mode="after")
    def _unique_ids(self) -> Scenario:
        ids = [t.id for t in self.traffic]
        dup = {i for i in ids if ids.count(i) > 1}
        if dup:
            raise ValueError(f"duplicate traffic ids {sorted(dup)}")
        return self


def load_scenario(path: str | Path) -> tuple[Scenario, Path]:
    """Read and validate a scenario file; relative map/mission paths resolve against it."""
    p = Path(path)
    text = read_yaml_file(p, "scenario")
    return parse_scenario(text, str(p)), p.parent


def parse_scenario(text: str, source: str = "<scenario>") -> Scenario:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: not valid YAML: {exc}", source) from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a scenario must be a mapping", source)
    try:
        sc = Scenario.model_validate(data)
    except ValidationError as exc:
        errs = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
        err = errs[0]  # a typo explains a "missing" key, so report it first
        loc = [str(x) for x in err["loc"]]
        key = ".".join(loc)
        lines = _key_lines(text)
        # the deepest located key that has a line (list indices are not keys in YAML)
        line = None
        named = [x for x in loc if not x.isdigit() and x not in ("static", "mover", "recorded")]
        for k in range(len(named), 0, -1):
            cand = ".".join(named[:k])
            hits = [n for kk, n in lines.items() if kk.endswith(cand)]
            if hits:
                line = hits[0]
                break
        where = f"{source}:{line}" if line else source
        msg = "unknown key (typo?)" if err["type"] == "extra_forbidden" else err["msg"]
        raise ConfigError(f"{where}: {key}: {msg}", source, key) from exc
    bad = first_non_finite(sc.model_dump(mode="python"))
    if bad is not None:
        line = _key_lines(text).get(bad)
        where = f"{source}:{line}" if line else source
        raise ConfigError(f"{where}: {bad}: must be a finite number", source, bad)
    return sc
