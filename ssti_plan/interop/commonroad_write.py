"""One of our scenarios written as a CommonRoad scenario, so other planners can be run on our
problems (``commonroad-io``, the ``interop`` extra).

* lanelets: every lane of the map, its centreline through the waypoints and its bounds half
  its width to either side; every exit on the mission's route and every other exit as a
  connecting lanelet along the Dubins path at the car's turn radius between the lanes (a
  join of coinciding points needs none: the lanes succeed each other). Neighbours: the
  adjacent same-direction lanes of the routing relations (``adjacent_*_same_direction``), the
  nearest opposing lane on the left; a stop sign is a stop line at its waypoint. Lanelet ids:
  1000 * segment + lane for lanes, 100000 + k for connectors.
* the planning problem: the scenario's start (the car's centre, ``centre_ahead_m`` ahead of
  our rear axle, at its speed) and a goal circle of ``goal_radius_m`` around the mission's last
  checkpoint, reached within the scenario's time limit;
* obstacles: static boxes as static obstacles, movers as dynamic obstacles with the
  trajectory the simulator's scripted traffic drives (sampled every ``dt_s``), recorded
  traffic with its own states.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.interop.commonroad_map import require_commonroad

CONNECTOR_BASE_ID = 100_000
"""Lanelet ids of connectors start here (lanes use ``1000 * segment + lane``)."""


@dataclass(frozen=True)
class WrittenScenario:
    """What :func:`commonroad_scenario_of` made: the commonroad-io scenario and planning-problem
    set, and our lane -> lanelet id table."""

    scenario: Any
    problems: Any
    lanelet_of_lane: dict[str, int]
    connectors: int


def _bounds(centre: np.ndarray, half_m: float) -> tuple[np.ndarray, np.ndarray]:
    d = np.gradient(centre, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    n[n == 0] = 1.0
    normal = np.column_stack([-d[:, 1] / n, d[:, 0] / n])
    return centre + half_m * normal, centre - half_m * normal


def commonroad_scenario_of(scenario: Any, config: Any, base_dir: Any = None, dt_s: float = 0.1,
                           goal_radius_m: float = 3.0, centre_ahead_m: float | None = None
                           ) -> WrittenScenario:
    """The CommonRoad scenario of one of ours (a :class:`~ssti_plan.sim.scenario.Scenario`)."""
    require_commonroad("writing a CommonRoad scenario")
    from commonroad.common.util import Interval
    from commonroad.geometry.shape import Circle, Rectangle
    from commonroad.planning.goal import GoalRegion
    from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.lanelet import (
        Lanelet,
        LaneletNetwork,
        LaneletType,
        LineMarking,
        StopLine,
    )
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType, StaticObstacle
    from commonroad.scenario.scenario import Scenario, ScenarioID
    from commonroad.scenario.state import CustomState, InitialState
    from commonroad.scenario.trajectory import Trajectory

    from ssti_plan.dubins import dubins_path
    from ssti_plan.routing.lanes import LaneTable
    from ssti_plan.sim.simulator import SimParams, Simulation

    sim = Simulation(scenario, config, base_dir, params=SimParams(lidar=False, cim=False))
    net = sim.net
    v = sim.vehicle
    ahead = (v.length_m / 2.0 - v.rear_overhang_m) if centre_ahead_m is None else centre_ahead_m
    width_default = float(config.map.default_lane_width_m)
    table = LaneTable.build(net, width_default)
    lane_ids = {str(lane.id): 1000 * lane.id.segment + lane.id.lane for lane in net.lanes()
                if len(lane.waypoints) >= 2}
    succ: dict[int, list[int]] = {i: [] for i in lane_ids.values()}
    pred: dict[int, list[int]] = {i: [] for i in lane_ids.values()}
    lanelets: list[Any] = []
    connectors = 0
    radius = float(v.min_turn_radius_m)
    for lane in net.lanes():
        if str(lane.id) not in lane_ids:
            continue
        me = lane_ids[str(lane.id)]
        for ex in lane.exits:
            if ex.to_id.b == 0 or str(ex.to_id.lane_id) not in lane_ids:
                continue   # into a zone: CommonRoad has no free-travel areas here
            other = lane_ids[str(ex.to_id.lane_id)]
            a, b = net.waypoint(ex.from_id), net.waypoint(ex.to_id)
            if math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) < 0.05:
                succ[me].append(other)
                pred[other].append(me)
                continue
            pa, pb = table.polyline(lane.id), table.polyline(ex.to_id.lane_id)
            h0 = pa.heading_in(pa.index_of(ex.from_id))
            h1 = pb.heading_out(pb.index_of(ex.to_id))
            pts = dubins_path(a.x_m, a.y_m, h0, b.x_m, b.y_m, h1, radius).sample(1.0)[:, :2]
            pts[0], pts[-1] = (a.x_m, a.y_m), (b.x_m, b.y_m)
            cid = CONNECTOR_BASE_ID + connectors
            connectors += 1
            left, right = _bounds(pts, 0.5 * (lane.width_m or width_default))
            lanelets.append(Lanelet(left, pts, right, cid, predecessor=[me], successor=[other],
                                    lanelet_type={LaneletType.INTERSECTION}))
            succ[me].append(cid)
            pred[other].append(cid)
    for lane in net.lanes():
        lid = lane_ids.get(str(lane.id))
        if lid is None:
            continue
        centre = np.array([(w.x_m, w.y_m) for w in lane.waypoints], dtype=float)
        left, right = _bounds(centre, 0.5 * (lane.width_m or width_default))
        rel = table.relation(lane.id)
        kw: dict[str, Any] = {}
        if rel.left is not None and str(rel.left) in lane_ids:
            kw.update(adjacent_left=lane_ids[str(rel.left)], adjacent_left_same_direction=True)
        elif rel.opposing and str(rel.opposing[0]) in lane_ids and \
                rel.offsets_m.get(rel.opposing[0], -1.0) > 0:
            kw.update(adjacent_left=lane_ids[str(rel.opposing[0])],
                      adjacent_left_same_direction=False)
        if rel.right is not None and str(rel.right) in lane_ids:
            kw.update(adjacent_right=lane_ids[str(rel.right)], adjacent_right_same_direction=True)
        stop = None
        if lane.stops:   # an RNDF stop sign: a stop line across the lane at its waypoint
            w = net.waypoint(lane.stops[-1])
            k = min(range(len(centre)), key=lambda i: math.hypot(*(centre[i] - (w.x_m, w.y_m))))
            stop = StopLine(left[k], right[k], LineMarking.SOLID)
        lanelets.append(Lanelet(left, centre, right, lid, predecessor=pred[lid],
                                successor=succ[lid], stop_line=stop,
                                lanelet_type={LaneletType.URBAN}, **kw))
    cr = Scenario(dt_s, scenario_id=ScenarioID(country_id="ZAM", map_name="SstiPlan",
                                               map_id=1))
    cr.add_objects(LaneletNetwork.create_from_lanelet_list(lanelets))
    # the planning problem
    s0 = sim.start
    start_xy = np.array([s0.x_m + ahead * math.cos(s0.yaw_rad),
                         s0.y_m + ahead * math.sin(s0.yaw_rad)])
    init = InitialState(time_step=0, position=start_xy, orientation=float(s0.yaw_rad),
                        velocity=float(s0.v_mps), acceleration=0.0, yaw_rate=0.0,
                        slip_angle=0.0)
    goal_wp = net.waypoint(net.checkpoint(sim.checkpoints[-1]))
    n_steps = int(round(scenario.end.time_limit_s / dt_s))
    goal = GoalRegion([CustomState(time_step=Interval(0, n_steps),
                                   position=Circle(goal_radius_m,
                                                   np.array([goal_wp.x_m, goal_wp.y_m])))])
    problems = PlanningProblemSet([PlanningProblem(1, init, goal)])
    # the obstacles, sampled as the simulator drives them
    boxes = sim.traffic.boxes()
    first = {b.id: b for b in boxes}
    paths: dict[str, list[Any]] = {b.id: [] for b in boxes}
    dt_ctrl = 1.0 / sim.params.control_hz
    per = max(int(round(dt_s / dt_ctrl)), 1)
    t = 0.0
    moving = {b.id for b in boxes if b.id not in {s.id for s in sim.traffic.static}}
    for k in range(1, n_steps + 1) if moving else ():
        for _ in range(per):
            sim.traffic.step(t, dt_ctrl)
            t += dt_ctrl
        here = {b.id: b for b in sim.traffic.boxes()}
        for oid in moving:
            b = here.get(oid)
            if b is not None:
                paths[oid].append(CustomState(time_step=k, position=np.array([b.x_m, b.y_m]),
                                              orientation=float(b.yaw_rad),
                                              velocity=float(math.hypot(b.vx_mps, b.vy_mps))))
    next_id = CONNECTOR_BASE_ID * 10
    for oid, b in first.items():
        shape = Rectangle(float(b.length_m), float(b.width_m))
        st = InitialState(time_step=0, position=np.array([b.x_m, b.y_m]),
                          orientation=float(b.yaw_rad),
                          velocity=float(math.hypot(b.vx_mps, b.vy_mps)), acceleration=0.0,
                          yaw_rate=0.0, slip_angle=0.0)
        if oid in moving and paths[oid]:
            pred_ = TrajectoryPrediction(Trajectory(1, paths[oid]), shape)
            cr.add_objects(DynamicObstacle(next_id, ObstacleType.CAR, shape, st, pred_))
        else:
            cr.add_objects(StaticObstacle(next_id, ObstacleType.PARKED_VEHICLE, shape, st))
        next_id += 1
    return WrittenScenario(cr, problems, {k: int(x) for k, x in lane_ids.items()}, connectors)


def write_commonroad_scenario(written: WrittenScenario, path: str | Path,
                              author: str = "ssti-plan") -> Path:
    """Write a :class:`WrittenScenario` as CommonRoad XML at ``path`` (overwriting)."""
    require_commonroad("writing a CommonRoad scenario")
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile

    p = Path(path)
    # the writer prints and warns about the defaults it fills in (location, tags)
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        CommonRoadFileWriter(written.scenario, written.problems, author=author,
                             affiliation="ssti-plan", source="ssti-plan scenario",
                             tags=set()).write_to_file(str(p), OverwriteExistingFile.ALWAYS)
    return p
