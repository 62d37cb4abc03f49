"""Messages between the nodes of the pipeline (typed, frozen).

Route Management -> (RNDF Segments, Route) -> CIM -> :class:`Behavior` -> Basic Mobility ->
:class:`RouteSegmentList` + trajectory -> Vehicle Path -> :class:`VehiclePathMsg` -> Vehicle
Controller -> :class:`ControlCommand` -> plant. :class:`Event` records what happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from ssti_plan.path import ReferencePath

FloatArray = NDArray[np.float64]


class Gear(StrEnum):
    """The shifter (the simulated plant, ``ssti_plan.sim.plant``, takes it from here)."""

    DRIVE = "drive"
    REVERSE = "reverse"
    PARK = "park"

    @property
    def sign(self) -> float:
        return {Gear.DRIVE: 1.0, Gear.REVERSE: -1.0, Gear.PARK: 0.0}[self]


class BehaviorKind(StrEnum):
    """What the CIM asks Basic Mobility to do."""

    DRIVE_LANE = "drive_lane"
    CHANGE_LANE = "change_lane"
    TURN = "turn"
    FOLLOW = "follow"
    STOP_SIGN = "stop_sign"
    GO_AROUND = "go_around"
    PASS = "pass"
    ABORT_PASS = "abort_pass"
    BACK_UP = "back_up"
    WAIT = "wait"
    U_TURN = "u_turn"
    K_TURN = "k_turn"
    PARK = "park"
    UNPARK = "unpark"
    STOP = "stop"
    SAFE_STOP = "safe_stop"
    DONE = "done"


class TurnSignal(StrEnum):
    OFF = "off"
    LEFT = "left"
    RIGHT = "right"
    HAZARD = "hazard"


@dataclass(frozen=True)
class EgoState:
    """The vehicle's estimated state (rear axle, local metric frame)."""

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float
    steer_rad: float = 0.0
    accel_mps2: float = 0.0
    gear: Gear = Gear.DRIVE


@dataclass(frozen=True)
class Behavior:
    """The CIM's decision for this tick, with the reason (for the log and the tests)."""

    kind: BehaviorKind
    reason: str
    target_lane: str | None = None
    lead_id: str | None = None
    speed_cap_mps: float | None = None
    signal: TurnSignal = TurnSignal.OFF


@dataclass(frozen=True, eq=False)
class PathSegment:
    """A local path segment driven in one gear: geometry plus a speed cap per sample."""

    path: ReferencePath
    gear: Gear
    v_max_mps: FloatArray
    stop_at_end: bool = True

    def __post_init__(self) -> None:
        if len(self.v_max_mps) != len(self.path.s_m):
            raise ValueError("PathSegment.v_max_mps must have one value per path sample")


@dataclass(frozen=True, eq=False)
class VehiclePathMsg:
    """Vehicle Path's output: the segments to drive, in order, the signals and the shifter."""

    segments: tuple[PathSegment, ...]
    turn_signal: TurnSignal = TurnSignal.OFF
    stops: tuple[float, ...] = field(default=())  # stations on segment 0 to stop at [m]


@dataclass(frozen=True)
class ControlCommand:
    """Vehicle Controller's output for one control tick."""

    steer_rad: float
    accel_mps2: float
    gear: Gear
    turn_signal: TurnSignal
    source: str  # "track", "acc", "stop", "safe_stop", "emergency"
    status: str = "ok"


@dataclass(frozen=True)
class Event:
    """Something that happened: a lane change started, a checkpoint reached, ..."""

    t_s: float
    kind: str
    where: str
    detail: str = ""
