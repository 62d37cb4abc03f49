"""A drive session of the Python API (:meth:`ssti_plan.Planner.step`): the node pipeline the
simulator drives, stepped by the caller with its own world state, and the checks on that
state (every number finite and in range, named in the error)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ssti_plan.api_types import Command, ObjectState, PlannerError, StepResult, WorldState
from ssti_plan.routing import Route
from ssti_plan.validation import (
    MAX_ACCEL_MPS2,
    MAX_ANGLE_RAD,
    MAX_COORD_M,
    MAX_DT_S,
    MAX_SIZE_M,
    MAX_SPEED_MPS,
    MAX_TIME_S,
)
from ssti_plan.validation import instance as _instance
from ssti_plan.validation import number as _number
from ssti_plan.validation import sequence as _sequence


@dataclass
class DriveSession:
    """The mutable state of one drive along one route: the node pipeline shared with the
    simulator (:class:`ssti_plan.pipeline.Pipeline`)."""

    route: Route
    plan: Any
    pipeline: Any

    def start_pose(self) -> tuple[float, float, float]:
        """Where the drive's path starts: x [m], y [m], yaw [rad]."""
        x, y, yaw, _ = self.plan.runs[0].path.sample(0.0)
        return float(x), float(y), float(yaw)

    def step(self, world: WorldState, default_dt_s: float) -> StepResult:
        """One tick of the node pipeline the simulator drives, for ``world.dt_s``: the CIM
        (advanced navigation through the Navigator: obstacle lane changes, passes, abort,
        follow, back-up, U-/K-turns and reroutes, carried out as new drive plans) when there
        are objects, basic mobility (stop signs, cusps, finish), the vehicle controller's plan
        (speed profile, ACC on the nearest object on the path) and control (LQR steering, PI
        speed). ``decision``, ``decision_reason`` and ``cim_mode`` report the CIM's decision.
        ``world`` is checked already (:func:`checked_world`); ``default_dt_s``: the tick
        when ``world.dt_s`` is None [s]."""
        from ssti_plan.messages import EgoState, Gear

        pipe = self.pipeline
        ctl = pipe.controller
        dt = world.dt_s if world.dt_s is not None else default_dt_s
        gear = pipe.mobility.run.gear if pipe.started else Gear.DRIVE
        ego = EgoState(world.t_s, world.x_m, world.y_m, world.yaw_rad,
                       -abs(world.v_mps) if gear is Gear.REVERSE else world.v_mps,
                       world.steer_rad, world.accel_mps2, gear)
        if pipe.unreachable is not None:
            cmd = Command(0.0, -2.0, pipe.mobility.run.gear.value, "off", "hold")
            return StepResult("unreachable", cmd, (), None, None, ctl.s_m, 0.0, (),
                              tuple(pipe.checkpoints_reached), True,
                              unreachable=pipe.unreachable.sentence())
        if pipe.done:
            cmd = Command(0.0, -2.0, Gear.DRIVE.value, "off", "hold")
            return StepResult("done", cmd, (), None, None, ctl.s_m, 0.0, (),
                              tuple(pipe.checkpoints_reached), True)
        tp = pipe.plan_tick(ego, list(world.objects))
        cc = pipe.control_tick(ego, dt)
        traj = self._ahead(pipe.mobility.run, ctl.s_m)
        events = list(tp.events) + pipe.advance(world.t_s + dt, ego)
        cmd = Command(float(cc.steer_rad), float(cc.accel_mps2), cc.gear.value,
                      cc.turn_signal.value, cc.source)
        dec = tp.decision
        return StepResult(
            behavior=tp.behavior, command=cmd, trajectory=traj, lead_id=tp.lead_id,
            lead_gap_m=None if tp.lead is None else float(tp.lead.gap_m),
            progress_m=float(ctl.s_m), lateral_error_m=float(ctl.lateral_error_m),
            events=tuple((e.t_s, e.kind, e.where, e.detail) for e in events),
            checkpoints_reached=tuple(pipe.checkpoints_reached),
            done=bool(pipe.done) or pipe.unreachable is not None,
            decision=dec.kind.value if dec is not None else "",
            decision_reason=dec.reason if dec is not None else "",
            cim_mode=dec.state.mode.value if dec is not None else "",
            unreachable="" if pipe.unreachable is None else pipe.unreachable.sentence())

    @staticmethod
    def _ahead(run: Any, s_m: float, horizon_m: float = 50.0
               ) -> tuple[tuple[float, float, float, float], ...]:
        path = run.path
        i0 = path.index_at(s_m)
        i1 = path.index_at(min(s_m + horizon_m, path.length_m))
        step = max(1, int(round(1.0 / max(float(path.s_m[1] - path.s_m[0]), 1e-6))))
        idx = np.arange(i0, i1 + 1, step)
        return tuple((float(path.x_m[i]), float(path.y_m[i]), float(path.yaw_rad[i]),
                      float(run.v_cap_mps[i])) for i in idx)


def checked_world(world: Any) -> WorldState:
    """``world`` with every number checked (finite, in physical range) and its objects as a
    tuple of checked :class:`ObjectState`; PlannerError naming the field otherwise."""
    _instance(world, "world", WorldState, PlannerError)

    def num(v: Any, field: str, bound: float, lo: float | None = None) -> float:
        return _number(v, field, lo=-bound if lo is None else lo, hi=bound, error=PlannerError)

    num(world.t_s, "t_s", MAX_TIME_S)
    num(world.x_m, "x_m", MAX_COORD_M)
    num(world.y_m, "y_m", MAX_COORD_M)
    num(world.yaw_rad, "yaw_rad", MAX_ANGLE_RAD)
    num(world.v_mps, "v_mps", MAX_SPEED_MPS)
    num(world.accel_mps2, "accel_mps2", MAX_ACCEL_MPS2)
    num(world.steer_rad, "steer_rad", math.pi)
    if world.dt_s is not None:
        _number(world.dt_s, "dt_s", lo=0.0, lo_open=True, hi=MAX_DT_S, error=PlannerError)
    objs = _sequence(world.objects, "objects", PlannerError, max_len=10_000)
    for i, o in enumerate(objs):
        f = f"objects[{i}]"
        _instance(o, f, ObjectState, PlannerError)
        if not isinstance(o.id, str | int) or isinstance(o.id, bool):
            raise PlannerError(f"{f}.id must be a string, got {type(o.id).__name__}", f"{f}.id")
        num(o.x_m, f"{f}.x_m", MAX_COORD_M)
        num(o.y_m, f"{f}.y_m", MAX_COORD_M)
        num(o.yaw_rad, f"{f}.yaw_rad", MAX_ANGLE_RAD)
        _number(o.length_m, f"{f}.length_m", lo=0.0, lo_open=True, hi=MAX_SIZE_M,
                error=PlannerError)
        _number(o.width_m, f"{f}.width_m", lo=0.0, lo_open=True, hi=MAX_SIZE_M,
                error=PlannerError)
        num(o.vx_mps, f"{f}.vx_mps", MAX_SPEED_MPS)
        num(o.vy_mps, f"{f}.vy_mps", MAX_SPEED_MPS)
    if not isinstance(world.objects, tuple):
        world = replace(world, objects=objs)
    return world
