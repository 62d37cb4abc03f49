"""A closed-loop run written as a CommonRoad solution: the ego trajectory as states of
CommonRoad's kinematic single-track model (``KS``), with the CommonRoad vehicle type closest to
ours, so CommonRoad's own tools (the drivability checker, the solution checker) can judge it.

* time steps: the run's trace resampled at the scenario's ``dt``, from the planning problem's
  initial time step, up to the end of the run;
* position: the centre of our car (``length / 2 - rear_overhang`` ahead of the rear axle):
  CommonRoad's solution and drivability checkers centre the vehicle's box on the state's
  position, whatever the model (``KS`` defines its dynamics at the rear axle; the centre moves
  with a small slip angle, within the feasibility checker's tolerances on gentle paths);
* the first state is the run's start (the scenario's initial state), the trace's samples
  follow;
* orientation, velocity: ours (the velocity signed: negative in reverse);
* steering angle: the steering the CommonRoad vehicle needs to drive the same curvature,
  ``atan(l_cr * tan(delta) / l)`` with its wheelbase ``l_cr`` and ours ``l``; the drivability
  checker does not check stored steering angles, :func:`steering_violations` does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.interop.commonroad_map import require_commonroad

VEHICLE_TYPE = "VW_VANAGON"
"""CommonRoad's vehicle type nearest our default car (4.8 x 1.9 m, 2.8 m wheelbase): the VW
Vanagon, 4.57 x 1.84 m, 2.5 m wheelbase (the BMW 320i is 4.51 x 1.61 m)."""
VEHICLE_MODEL = "KS"
"""CommonRoad's kinematic single-track model (reference point: the rear axle)."""
COST_FUNCTION = "JB1"
"""The cost function id written in the solution (CommonRoad's simplest, JB1)."""


@dataclass(frozen=True)
class EgoTrajectory:
    """The exported ego states as arrays (one per time step).

    time_step: CommonRoad time steps; x_m, y_m: the car's centre [m]; yaw_rad; v_mps (signed);
    steer_rad: the CommonRoad vehicle's steering angle; wheelbase_m: its wheelbase [m].
    """

    time_step: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    v_mps: np.ndarray
    steer_rad: np.ndarray
    wheelbase_m: float


#: CommonRoad's vehicle ids -> the commonroad-vehicle-models parameter functions
_PARAMETER_MODULES = {"FORD_ESCORT": 1, "BMW_320i": 2, "VW_VANAGON": 3, "TRUCK": 4}


def vehicle_parameters(vehicle_type: str = VEHICLE_TYPE) -> Any:
    """CommonRoad's parameters of a vehicle type, from ``commonroad-vehicle-models`` (a
    dependency of the drivability checker): length ``l``, width ``w``, wheelbase ``a + b``,
    steering limits ``steering.min/max`` [rad] and ``steering.v_max`` [rad/s]."""
    import importlib

    n = _PARAMETER_MODULES[vehicle_type]
    try:
        mod = importlib.import_module(f"vehiclemodels.parameters_vehicle{n}")
    except ImportError:
        from ssti_plan.interop.errors import MissingExtraError

        raise MissingExtraError("commonroad-vehicle-models",
                                "CommonRoad vehicle parameters") from None
    return getattr(mod, f"parameters_vehicle{n}")()


def ego_trajectory(result: Any, dt_s: float, start: tuple[float, float, float, float],
                   initial_time_step: int = 0, wheelbase_m: float = 2.8,
                   centre_ahead_m: float = 1.4, vehicle_type: str = VEHICLE_TYPE
                   ) -> EgoTrajectory:
    """The run's ego states at every ``dt_s`` from its start to its end (see the module
    docstring). start: the run's initial rear-axle pose and speed (x [m], y [m], yaw [rad],
    v [m/s]); wheelbase_m: our car's [m]; centre_ahead_m: its centre ahead of the rear
    axle [m]."""
    tr = np.asarray(result.trace, dtype=float)
    if tr.shape[0] < 2:
        raise ValueError("the run recorded fewer than two states: nothing to export")
    if tr[0, 0] > 1e-9:   # the trace starts after the first control step: add the start
        first = np.zeros(tr.shape[1])
        first[1:5] = start
        first[7] = 1.0
        tr = np.vstack([first, tr])
    t = tr[:, 0]
    n = int(math.floor(t[-1] / dt_s + 1e-9)) + 1
    ts = np.arange(n) * dt_s
    yaw = np.unwrap(tr[:, 3])
    # the trace's speed is signed already (negative in reverse); in reverse gear it is
    # never positive (multiplying by the gear exported every back-up forwards)
    speed = np.where(tr[:, 7] < 0, -np.abs(tr[:, 4]), tr[:, 4])
    params = vehicle_parameters(vehicle_type)
    l_cr = float(params.a + params.b)
    curvature = np.tan(tr[:, 5]) / wheelbase_m
    steer = np.arctan(l_cr * curvature)
    x = tr[:, 1] + centre_ahead_m * np.cos(tr[:, 3])
    y = tr[:, 2] + centre_ahead_m * np.sin(tr[:, 3])
    return EgoTrajectory(
        time_step=initial_time_step + np.arange(n),
        x_m=np.interp(ts, t, x), y_m=np.interp(ts, t, y),
        yaw_rad=np.interp(ts, t, yaw), v_mps=np.interp(ts, t, speed),
        steer_rad=np.interp(ts, t, steer), wheelbase_m=l_cr)


def solution(ego: EgoTrajectory, scenario_id: Any, problem_id: int,
             vehicle_type: str = VEHICLE_TYPE) -> Any:
    """A ``commonroad.common.solution.Solution`` holding the ego trajectory."""
    require_commonroad("a CommonRoad solution")
    from commonroad.common.solution import (
        CostFunction,
        PlanningProblemSolution,
        Solution,
        VehicleModel,
        VehicleType,
    )
    from commonroad.scenario.state import KSState
    from commonroad.scenario.trajectory import Trajectory

    states = [KSState(time_step=int(k), position=np.array([x, y]), steering_angle=float(d),
                      velocity=float(v), orientation=float(h))
              for k, x, y, d, v, h in zip(ego.time_step, ego.x_m, ego.y_m, ego.steer_rad,
                                          ego.v_mps, ego.yaw_rad, strict=True)]
    traj = Trajectory(int(ego.time_step[0]), states)
    pps = PlanningProblemSolution(
        planning_problem_id=int(problem_id), vehicle_type=VehicleType[vehicle_type],
        vehicle_model=VehicleModel[VEHICLE_MODEL], cost_function=CostFunction[COST_FUNCTION],
        trajectory=traj)
    return Solution(scenario_id, [pps])


def write_solution(sol: Any, path: str | Path) -> Path:
    """Write a solution as CommonRoad solution XML at ``path``."""
    require_commonroad("writing a CommonRoad solution")
    from commonroad.common.solution import CommonRoadSolutionWriter

    p = Path(path)
    CommonRoadSolutionWriter(sol).write_to_file(output_path=str(p.parent), filename=p.name,
                                                overwrite=True)
    return p


def steering_violations(ego: EgoTrajectory, dt_s: float,
                        vehicle_type: str = VEHICLE_TYPE) -> list[str]:
    """What the drivability checker does not check: every stored steering angle within the
    vehicle's limits, its rate within ``v_max``, and consistent with the motion (the
    curvature ``tan(delta) / l`` within 0.02 1/m of the heading change per metre the states
    show where the car moves). Empty when all hold."""
    params = vehicle_parameters(vehicle_type)
    out: list[str] = []
    lo, hi = float(params.steering.min), float(params.steering.max)
    for k in np.flatnonzero((ego.steer_rad < lo - 1e-9) | (ego.steer_rad > hi + 1e-9)):
        out.append(f"time step {ego.time_step[k]}: steering {ego.steer_rad[k]:.3f} rad "
                   f"outside [{lo:.3f}, {hi:.3f}]")
    rate = np.diff(ego.steer_rad) / dt_s
    vmax = float(params.steering.v_max)
    for k in np.flatnonzero(np.abs(rate) > vmax + 1e-6):
        out.append(f"time step {ego.time_step[k]}: steering rate {rate[k]:.3f} rad/s "
                   f"beyond {vmax:.3f}")
    ds = np.hypot(np.diff(ego.x_m), np.diff(ego.y_m))
    moving = ds > 0.2
    dyaw = np.diff(ego.yaw_rad)
    kappa_path = np.where(moving, dyaw / np.where(moving, ds, 1.0), 0.0)
    kappa_path *= np.sign(ego.v_mps[:-1] + ego.v_mps[1:] + 1e-12)
    kappa_steer = np.tan(0.5 * (ego.steer_rad[:-1] + ego.steer_rad[1:])) / ego.wheelbase_m
    for k in np.flatnonzero(moving & (np.abs(kappa_path - kappa_steer) > 0.02)):
        out.append(f"time step {ego.time_step[k]}: steering says curvature "
                   f"{kappa_steer[k]:.4f} 1/m, the path {kappa_path[k]:.4f} 1/m")
    return out
