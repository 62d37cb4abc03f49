"""A CommonRoad scenario as one of ours: the planning problem becomes the start pose and the
mission, the obstacles become scenario traffic.

* start: the planning problem's initial state (position, orientation, velocity) as a
  :class:`~ssti_plan.sim.scenario.PoseStart`. CommonRoad's checkers put the vehicle's box
  centre at a state's position; ours is the rear axle, ``centre_ahead_m`` behind the centre
  along the heading (the export adds it back: :mod:`ssti_plan.interop.commonroad_export`).
* mission: checkpoint 1 at the centre of the first goal state's position (the waypoint of the
  goal lanelet nearest it), when the goal has a position; a goal of several shapes (one per
  lane) takes the part with the shortest route from the start. Checkpoint 2 lies
  :data:`RUN_OUT_M` further on (where the lanes go that far), so the car drives through the goal
  rather than stopping in it. The time limit is the goal's latest time step times ``dt`` (no
  earlier than 20 s).
* dynamic obstacles with a recorded trajectory: :class:`~ssti_plan.sim.scenario.Recorded`
  traffic (their box centre, orientation and speed per time step); static obstacles:
  :class:`~ssti_plan.sim.scenario.StaticObstacle` boxes at their initial state. Obstacles
  that are not rectangles get the rectangle around their shape; pedestrians and bicycles are
  boxes like cars.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely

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


def _shape_centres(shape: Any) -> list[np.ndarray]:
    """The centre [m] of each part of a CommonRoad shape (rectangle, circle, polygon; a group
    gives one per member)."""
    if shape is None:
        return []
    # a ShapeGroup (commonroad-io 2024) or an OccupancyGroup (2026) of parts
    parts = getattr(shape, "shapes", None) or getattr(shape, "occupancies", None)
    if parts is not None:
        return [c for part in parts for c in _shape_centres(part)]
    c = getattr(shape, "center", None)
    if c is not None:
        if hasattr(c, "x") and hasattr(c, "y"):   # a shapely point (commonroad-io 2025+)
            return [np.array([float(c.x), float(c.y)])]
        return [np.asarray(c, dtype=float)[:2]]
    if hasattr(shape, "vertices"):
        return [np.asarray(shape.vertices, dtype=float)[:, :2].mean(axis=0)]
    return []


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


def _goal(scenario: Any, problems: Any
          ) -> tuple[int | None, list[np.ndarray], float | None]:
    """(problem id, the centres of the goal position's parts, latest goal time [s]) of the
    first planning problem (no centres for a goal in time only)."""
    pps = problems.planning_problem_dict
    if not pps:
        return None, [], None
    pid = sorted(pps)[0]
    centres: list[np.ndarray] = []
    t_end = None
    for st in pps[pid].goal.state_list:
        if not centres:
            centres = _shape_centres(getattr(st, "position", None))
        ts = getattr(st, "time_step", None)
        if ts is not None:
            end = getattr(ts, "end", ts)
            t_end = max(t_end or 0.0, float(end) * float(scenario.dt))
    return pid, centres, t_end


def goal_candidates(scenario: Any, problems: Any
                    ) -> list[tuple[LaneletKey, float, np.ndarray]]:
    """(lanelet, station [m], centre [m]) for each part of the first planning problem's goal
    position and each lanelet under its centre (a goal of several shapes, one per lane, is
    reached in any of them)."""
    _, centres, _ = _goal(scenario, problems)
    out: list[tuple[LaneletKey, float, np.ndarray]] = []
    net = scenario.lanelet_network
    for centre, ids in zip(centres, net.find_lanelet_by_position(centres) if centres else [],
                           strict=True):
        for lid in ids:
            c = np.asarray(net.find_lanelet_by_id(lid).center_vertices, dtype=float)[:, :2]
            if len(c) < 2:
                continue
            s_m = shapely.LineString(c).project(shapely.Point(centre))   # the foot's station
            out.append((str(lid), float(s_m), centre))
    return out


def _run_out(scenario: Any, key: LaneletKey, s_m: float, drivable: set[str],
             distance_m: float) -> tuple[LaneletKey, float] | None:
    """The point ``distance_m`` past (lanelet ``key``, station ``s_m``) along the lanelet and
    then its first drivable successors (as far as they go), None when that is under 1 m."""
    net = scenario.lanelet_network
    left = distance_m
    here, s0 = key, s_m
    seen = {key}
    while True:
        c = np.asarray(net.find_lanelet_by_id(int(here)).center_vertices, dtype=float)[:, :2]
        length = float(np.hypot(*np.diff(c, axis=0).T).sum())
        if length - s0 >= left:
            return here, s0 + left
        left -= length - s0
        nxt = [str(x) for x in sorted(net.find_lanelet_by_id(int(here)).successor)
               if str(x) in drivable and str(x) not in seen]
        if not nxt:
            done = distance_m - left
            return (here, length) if done >= 1.0 else None
        here, s0 = nxt[0], 0.0
        seen.add(here)


def _reachable_goal(scenario: Any, cands: list[tuple[LaneletKey, float, np.ndarray]],
                    start: PoseStart) -> tuple[int, str | None]:
    """The goal candidate with the shortest route from the start pose (index), or the first
    one with a note when no candidate can be reached."""
    from ssti_plan.routing import NoRoute, Pose, RoutePlanner

    if len(cands) == 1:
        return 0, None
    bare = commonroad_network(scenario, "<goal search>")
    planner = RoutePlanner(bare.network)
    pose = Pose(start.x_m, start.y_m, start.yaw_rad)
    best, best_len = 0, float("inf")
    for i, (key, s_m, _) in enumerate(cands):
        lane = bare.network.lane(bare.lane_of[key])
        xy = np.array([(w.x_m, w.y_m) for w in lane.waypoints])
        st = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))
        target = lane.waypoints[int(np.argmin(np.abs(st - s_m)))].id
        try:
            length = planner.route(pose, target).length_m
        except (NoRoute, KeyError, ValueError):
            continue
        if length < best_len:
            best, best_len = i, length
    if best_len == float("inf"):
        return 0, "no route from the initial state to any part of the goal region"
    return best, None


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


CENTRE_AHEAD_M = 1.4
"""Where the default car's centre is ahead of its rear axle [m] (``length / 2 -
rear_overhang`` of the default config: 4.8 / 2 - 1.0)."""


RUN_OUT_M = 30.0
"""The mission's last checkpoint lies this far past the goal (along the goal lanelet and its
successors) [m]: the car drives through the goal region, as CommonRoad's goals (often with a
speed interval) expect, instead of stopping in it."""


@dataclass(frozen=True)
class MissionPlan:
    """How a planning problem becomes a mission: the start (our rear axle), the checkpoints
    (lanelet, station [m]) in order, the goal part chosen (centre [m]), the time limit [s] and
    why the goal may not be reachable (None when it is)."""

    problem_id: int
    start: PoseStart
    checkpoints: tuple[tuple[LaneletKey, float], ...]
    goal_xy_m: tuple[float, float]
    time_limit_s: float
    unreachable: str | None = None


def mission_plan(cr: Any, problems: Any, source: str, centre_ahead_m: float = CENTRE_AHEAD_M,
                 run_out_m: float = RUN_OUT_M) -> MissionPlan:
    """The :class:`MissionPlan` of the first planning problem (see the module docstring).

    Raises :class:`ImportFileError` naming ``source`` when there is no planning problem, or
    its goal has no position on a drivable lanelet.
    """
    pid, centres, t_end = _goal(cr, problems)
    if pid is None:
        raise ImportFileError("the scenario has no planning problem (a map only)", file=source)
    if not centres:
        raise ImportFileError(f"planning problem {pid}: the goal has no position (a goal in "
                              f"time only, up to {t_end or 0.0:.1f} s): not a mission this "
                              "planner can drive to", file=source)
    cands = goal_candidates(cr, problems)
    if not cands:
        c = centres[0]
        raise ImportFileError(f"planning problem {pid}: the goal position "
                              f"({c[0]:.1f}, {c[1]:.1f}) is on no drivable lanelet", file=source)
    init = problems.planning_problem_dict[pid].initial_state
    yaw0 = float(init.orientation)
    start = PoseStart(x_m=float(init.position[0]) - centre_ahead_m * math.cos(yaw0),
                      y_m=float(init.position[1]) - centre_ahead_m * math.sin(yaw0),
                      yaw_rad=yaw0,
                      v_mps=min(max(float(getattr(init, "velocity", 0.0) or 0.0), 0.0), 40.0))
    pick, why = _reachable_goal(cr, cands, start)
    key, s_m, centre = cands[pick]
    cps = [(key, s_m)]
    out = _run_out(cr, key, s_m, set(commonroad_network(cr, "<run out>").lane_of), run_out_m)
    if out is not None:
        cps.append(out)
    limit = min(max(MIN_TIME_LIMIT_S, t_end or 0.0), 36000.0)
    return MissionPlan(pid, start, tuple(cps), (float(centre[0]), float(centre[1])), limit, why)


def load_commonroad_scenario(path: str | Path, name: str | None = None,
                             centre_ahead_m: float = CENTRE_AHEAD_M,
                             run_out_m: float = RUN_OUT_M) -> ImportedScenario:
    """Read a CommonRoad XML file as one of our scenarios (see the module docstring); its map
    is the one :func:`load_commonroad_map` reads (the same checkpoints), so ``ssti-plan run`` on the scenario drives the same mission.

    Raises :class:`ImportFileError` naming the file when it cannot be read, has no planning
    problem, or its goal has no position on a drivable lanelet.
    """
    t0 = time.perf_counter()
    cr, problems = read_commonroad(path)
    plan = mission_plan(cr, problems, str(path), centre_ahead_m, run_out_m)
    imported = commonroad_network(cr, str(path), plan.checkpoints)
    imported = imported.with_counts(load_ms=round(1000.0 * (time.perf_counter() - t0)))
    traffic, notes = _traffic(cr)
    if plan.unreachable is not None:
        notes.append(plan.unreachable)
    doc = Scenario(
        name=name or str(cr.scenario_id),
        description=f"CommonRoad {cr.scenario_id}, planning problem {plan.problem_id} "
                    "(imported)",
        map=str(Path(path).resolve()), mission=tuple(range(1, len(plan.checkpoints) + 1)),
        start=plan.start, traffic=tuple(traffic),
        end=EndConditions(time_limit_s=plan.time_limit_s))
    return ImportedScenario(doc, imported, plan.goal_xy_m, plan.problem_id, tuple(notes))


def scenario_yaml(doc: Scenario) -> str:
    """The scenario document as YAML that ``ssti-plan run`` reads."""
    import yaml

    data = doc.model_dump(mode="json", exclude_defaults=False)
    return yaml.safe_dump(data, sort_keys=False)


def load_commonroad_map(path: str | Path) -> ImportedMap:
    """Read the lanelet network of a CommonRoad XML file into an :class:`ImportedMap`; the
    checkpoints are the mission of its first planning problem when its goal has a position
    (:func:`mission_plan`: the goal, then a point past
    it), none otherwise.

    Raises :class:`MissingExtraError` without ``commonroad-io`` and :class:`ImportFileError`
    naming the file when it cannot be read or has no drivable lanelet.
    """
    t0 = time.perf_counter()
    scenario, problems = read_commonroad(path)
    try:
        checkpoints = mission_plan(scenario, problems, str(path)).checkpoints
    except ImportFileError:   # a map only, or a goal in time only: no mission to mark
        checkpoints = ()
    imported = commonroad_network(scenario, str(path), checkpoints)
    return imported.with_counts(planning_problems=len(problems.planning_problem_dict),
                                load_ms=round(1000.0 * (time.perf_counter() - t0)))
