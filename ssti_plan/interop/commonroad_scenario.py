"""A CommonRoad scenario as one of ours: the planning problem becomes the start pose and the
mission, the obstacles become scenario traffic.

* start: the planning problem's initial state (position, orientation, velocity) as a
  :class:`~ssti_plan.sim.scenario.PoseStart`. CommonRoad's state position is the vehicle's
  reference point as its vehicle models define it; ours is the rear axle. The two are used as
  the same point (an offset of up to the wheelbase along the heading; docs/interop.md).
* mission: checkpoint 1 at the centre of the first goal state's position (the waypoint of the
  goal lanelet nearest it), when the goal has a position; the time limit is the goal's latest
  time step times ``dt`` (no earlier than 20 s).
* dynamic obstacles with a recorded trajectory: :class:`~ssti_plan.sim.scenario.Recorded`
  traffic (their box centre, orientation and speed per time step); static obstacles:
  :class:`~ssti_plan.sim.scenario.StaticObstacle` boxes at their initial state. Obstacles
  that are not rectangles get the rectangle around their shape; pedestrians and bicycles are
  boxes like cars.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.interop.commonroad_map import commonroad_network, read_commonroad
from ssti_plan.interop.errors import ImportFileError
from ssti_plan.interop.lanelets import ImportedMap, LaneletKey
from ssti_plan.sim.scenario import (
    EndConditions,
    PoseStart,
    Recorded,
    RecordedPoint,
    Scenario,
    StaticObstacle,
)

MIN_TIME_LIMIT_S = 20.0
"""The shortest time limit given to an imported scenario [s]."""


@dataclass(frozen=True)
class ImportedScenario:
    """A CommonRoad scenario as ours.

    scenario: the scenario document (``map`` is the XML path, the mission checkpoint 1);
    imported: the map; goal_xy_m: the goal position's centre [m] (None without one);
    problem_id: the planning problem used; notes: what could not be carried over.
    """

    scenario: Scenario
    imported: ImportedMap
    goal_xy_m: tuple[float, float] | None
    problem_id: int | None
    notes: tuple[str, ...] = ()


def _shape_centre(shape: Any) -> np.ndarray | None:
    """The centre [m] of a CommonRoad shape (rectangle, circle, polygon or a group)."""
    if shape is None:
        return None
    c = getattr(shape, "center", None)
    if c is not None:
        if hasattr(c, "x") and hasattr(c, "y"):   # a shapely point (commonroad-io 2025+)
            return np.array([float(c.x), float(c.y)])
        return np.asarray(c, dtype=float)[:2]
    if hasattr(shape, "shapes"):
        cs = [c for c in (_shape_centre(s) for s in shape.shapes) if c is not None]
        return np.mean(cs, axis=0) if cs else None
    if hasattr(shape, "vertices"):
        return np.asarray(shape.vertices, dtype=float)[:, :2].mean(axis=0)
    return None


def _box_size(shape: Any) -> tuple[float, float]:
    """(length, width) [m] of an obstacle shape (the bounding rectangle when not one)."""
    if hasattr(shape, "length") and hasattr(shape, "width"):
        return float(shape.length), float(shape.width)
    if hasattr(shape, "radius"):
        return 2.0 * float(shape.radius), 2.0 * float(shape.radius)
    if hasattr(shape, "vertices"):
        v = np.asarray(shape.vertices, dtype=float)[:, :2]
        ext = v.max(axis=0) - v.min(axis=0)
        return float(max(ext)), float(min(ext))
    return 4.5, 1.8


def _clip_size(length_m: float, width_m: float) -> tuple[float, float]:
    # the scenario schema's ranges (a truck of 30 m, a box at least 0.1 m)
    return min(max(length_m, 0.11), 30.0), min(max(width_m, 0.11), 5.0)


def _goal(scenario: Any, problems: Any) -> tuple[int | None, np.ndarray | None, float | None]:
    """(problem id, goal centre, latest goal time [s]) of the first planning problem."""
    pps = problems.planning_problem_dict
    if not pps:
        return None, None, None
    pid = sorted(pps)[0]
    pp = pps[pid]
    centre = None
    t_end = None
    for st in pp.goal.state_list:
        pos = getattr(st, "position", None)
        if centre is None:
            centre = _shape_centre(pos)
        ts = getattr(st, "time_step", None)
        if ts is not None:
            end = getattr(ts, "end", ts)
            t_end = max(t_end or 0.0, float(end) * float(scenario.dt))
    return pid, centre, t_end


def goal_checkpoints(scenario: Any, problems: Any) -> tuple[tuple[LaneletKey, float], ...]:
    """(lanelet, station [m]) of the first planning problem's goal position, for checkpoint 1;
    empty when the scenario has no planning problem or its goal no position on a lanelet."""
    _, centre, _ = _goal(scenario, problems)
    if centre is None:
        return ()
    ids = scenario.lanelet_network.find_lanelet_by_position([centre])[0]
    for lid in ids:
        ll = scenario.lanelet_network.find_lanelet_by_id(lid)
        c = np.asarray(ll.center_vertices, dtype=float)[:, :2]
        d = np.hypot(*np.diff(c, axis=0).T)
        s = np.concatenate(([0.0], np.cumsum(d)))
        return ((str(lid), float(s[int(np.argmin(np.hypot(*(c - centre).T)))])),)
    return ()


def _traffic(scenario: Any) -> tuple[list[StaticObstacle | Recorded], list[str]]:
    out: list[StaticObstacle | Recorded] = []
    notes: list[str] = []
    dt = float(scenario.dt)
    for ob in scenario.static_obstacles:
        st = ob.initial_state
        length, width = _clip_size(*_box_size(ob.obstacle_shape))
        out.append(StaticObstacle(id=f"cr{ob.obstacle_id}", x_m=float(st.position[0]),
                                  y_m=float(st.position[1]),
                                  yaw_rad=float(getattr(st, "orientation", 0.0) or 0.0),
                                  length_m=length, width_m=width))
    for ob in scenario.dynamic_obstacles:
        states = [ob.initial_state]
        traj = getattr(getattr(ob, "prediction", None), "trajectory", None)
        if traj is None:
            notes.append(f"dynamic obstacle {ob.obstacle_id}: no recorded trajectory "
                         f"({type(getattr(ob, 'prediction', None)).__name__}); kept at its "
                         "initial state")
        else:
            states += list(traj.state_list)
        pts = []
        for st in states:
            if getattr(st, "position", None) is None or not hasattr(st.position, "__len__"):
                continue
            t = float(st.time_step) * dt
            if pts and t <= pts[-1].t_s:
                continue
            pts.append(RecordedPoint(t_s=t, x_m=float(st.position[0]), y_m=float(st.position[1]),
                                     yaw_rad=float(getattr(st, "orientation", 0.0) or 0.0),
                                     v_mps=min(abs(float(getattr(st, "velocity", 0.0) or 0.0)),
                                               80.0)))
        if not pts:
            notes.append(f"dynamic obstacle {ob.obstacle_id}: no state with a position; left out")
            continue
        length, width = _clip_size(*_box_size(ob.obstacle_shape))
        out.append(Recorded(id=f"cr{ob.obstacle_id}", points=tuple(pts), length_m=length,
                            width_m=width))
    return out, notes


def load_commonroad_scenario(path: str | Path, name: str | None = None) -> ImportedScenario:
    """Read a CommonRoad XML file as one of our scenarios (see the module docstring).

    Raises :class:`ImportFileError` naming the file when it cannot be read, has no planning
    problem, or its goal has no position on a drivable lanelet.
    """
    import time

    t0 = time.perf_counter()
    cr, problems = read_commonroad(path)
    pid, centre, t_end = _goal(cr, problems)
    if pid is None:
        raise ImportFileError("the scenario has no planning problem (a map only)",
                              file=str(path))
    if centre is None:
        raise ImportFileError(f"planning problem {pid}: the goal has no position (a goal in "
                              f"time only, up to {t_end or 0.0:.1f} s): not a mission this planner can "
                              "drive to", file=str(path))
    cps = goal_checkpoints(cr, problems)
    if not cps:
        raise ImportFileError(f"planning problem {pid}: the goal position "
                              f"({centre[0]:.1f}, {centre[1]:.1f}) is on no drivable lanelet",
                              file=str(path))
    imported = commonroad_network(cr, str(path), cps)
    imported.counts["load_ms"] = round(1000.0 * (time.perf_counter() - t0))
    init = problems.planning_problem_dict[pid].initial_state
    traffic, notes = _traffic(cr)
    limit = max(MIN_TIME_LIMIT_S, t_end or 0.0)
    doc = Scenario(
        name=name or str(cr.scenario_id),
        description=f"CommonRoad {cr.scenario_id}, planning problem {pid} (imported)",
        map=str(Path(path).resolve()), mission=(1,),
        start=PoseStart(x_m=float(init.position[0]), y_m=float(init.position[1]),
                        yaw_rad=float(init.orientation),
                        v_mps=min(max(float(getattr(init, "velocity", 0.0) or 0.0), 0.0), 40.0)),
        traffic=tuple(traffic), end=EndConditions(time_limit_s=min(limit, 36000.0)))
    goal = (float(centre[0]), float(centre[1])) if centre is not None else None
    return ImportedScenario(doc, imported, goal, pid, tuple(notes))


def scenario_yaml(doc: Scenario) -> str:
    """The scenario document as YAML that ``ssti-plan run`` reads."""
    import yaml

    data = doc.model_dump(mode="json", exclude_defaults=False)
    return yaml.safe_dump(data, sort_keys=False)

