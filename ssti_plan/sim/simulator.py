"""The closed-loop simulator: the node pipeline driving a mission on a real RNDF map.

Per control tick (default 50 Hz): Vehicle Controller (steering, speed, ACC cap) -> plant ->
traffic -> Basic Mobility progress and events. Per deliberative tick (default 10 Hz): the
LIDAR scan and tracker (when there is traffic), Advanced Navigation (the CIM, through
:class:`~ssti_plan.behaviors.navigator.Navigator`, when there is traffic: its new plans replace
Basic Mobility's, with stop targets, speed caps and turn-signal overrides), the lead vehicle
on the path, the safety check of the predicted trajectory (FCL), and a new speed profile. The
deliberative work is timed: the worst tick is reported (it must stay under one control
period for the loop to be real-time capable).

Metrics: collisions (FCL, swept footprints between ticks), road-edge violations (footprint
outside the drivable region built from the map: lane polygons, intersection hulls, zones),
the planned and the driven curvature against 1/R_min, minimum clearance to obstacles, the
events, checkpoints reached, completion, sim and wall time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

import rndf
from controllers import LeadState
from rndf import Mission, RoadNetwork, WaypointId
from ssti_plan.behaviors.navigator import Navigator
from ssti_plan.behaviors.route_turn import tight_u_turn
from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    RoadEdgeChecker,
    Trajectory,
    VehicleDims,
)
from ssti_plan.config import Config, adapters
from ssti_plan.config.loader import ConfigError
from ssti_plan.drive_plan import DrivePlanner, DriveRun
from ssti_plan.interop import imported_of, load_network
from ssti_plan.messages import EgoState, Event
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.nodes.safety_monitor import SafetyMonitor
from ssti_plan.nodes.vehicle_controller import VehicleController
from ssti_plan.perception import ObstacleBox, Pose2D, Tracker
from ssti_plan.pipeline import Pipeline, lead_on_path
from ssti_plan.routing import Pose, Route, RoutePlanner
from ssti_plan.sim.expect import check_expectations
from ssti_plan.sim.metrics import run_metrics
from ssti_plan.sim.plant import ActuatorCommand, Plant, PlantParams, PlantState
from ssti_plan.sim.progress import ProgressHook, SimProgress
from ssti_plan.sim.result import OUTCOME_UNREACHABLE, RunResult
from ssti_plan.sim.road import drivable_region
from ssti_plan.sim.scenario import PoseStart, Scenario, WaypointStart
from ssti_plan.sim.traffic import Traffic

ROAD_AREA_TOL_M2 = 0.01
"""A footprint counts as off the road when more than this area of it [m^2] is outside the
drivable region (smaller slivers are the polygon approximation of the lane edges)."""


BOUNDS_SLACK_M = 0.25
"""Slack around real lane bounds (Lanelet2, CommonRoad) in the road-edge check [m]: the
digitised bounds of neighbouring lanes meet only within centimetres."""


START_STEP_M = 0.1
"""Step of the search for a start on the road (``Simulation._onto_road``) [m]."""
START_SLACK_M = 0.5
"""A waypoint start moves forward at most the rear overhang and this much [m]."""


class ScenarioError(ValueError):
    """A scenario names something the map does not have; the message says what."""


@dataclass(frozen=True)
class SimParams:
    control_hz: float = 50.0
    plan_hz: float = 10.0
    lidar: bool = True
    record_every: int = 1  # trace row every N control ticks
    cim: bool = True  # Advanced Navigation (the CIM) in the loop when there is traffic


def _load_file(name: str, base: Any) -> RoadNetwork | Mission:
    if name in rndf.builtin_names():
        return rndf.load_builtin(name)
    from pathlib import Path

    p = Path(name)
    if not p.is_absolute() and base is not None:
        p = Path(base) / p
    return load_network(p) or rndf.load(p)


def load_map(name: str, base: Any = None) -> RoadNetwork:
    """A scenario's ``map``: a built-in name or an RNDF file (ConfigError for an MDF)."""
    obj = _load_file(name, base)
    if not isinstance(obj, RoadNetwork):
        raise ConfigError(f"scenario map {name!r} is an MDF, not an RNDF", name, "map")
    return obj


def load_mission(spec: str | tuple[int, ...], base: Any = None) -> Mission | tuple[int, ...]:
    """A scenario's ``mission``: checkpoint numbers, or a built-in name or MDF file
    (ConfigError for an RNDF)."""
    if not isinstance(spec, str):
        return tuple(spec)
    obj = _load_file(spec, base)
    if not isinstance(obj, Mission):
        raise ConfigError(f"scenario mission {spec!r} is an RNDF, not an MDF", spec, "mission")
    return obj


class Simulation:
    """One closed-loop run of a scenario."""

    def __init__(self, scenario: Scenario, config: Config, base_dir: Any = None,
                 params: SimParams | None = None) -> None:
        self.scenario = scenario
        self.cfg = config
        sc = config.sim
        self.params = params or SimParams(control_hz=sc.control_hz, plan_hz=sc.plan_hz,
                                          lidar=sc.lidar)
        self.net = load_map(scenario.map, base_dir)
        mission = load_mission(scenario.mission, base_dir)
        if isinstance(mission, RoadNetwork):
            raise ScenarioError(f"scenario {scenario.name!r}: mission {scenario.mission!r} is "
                                "an RNDF, not an MDF")
        self.mission = mission if isinstance(mission, Mission) else None
        self.checkpoints = mission.checkpoints if isinstance(mission, Mission) else mission
        # a Lanelet2 / CommonRoad map: its speed limits, and its real lane bounds as the road
        self.imported = imported_of(self.net)
        if self.imported is not None and self.mission is None:
            self.mission = self.imported.mission(self.checkpoints)
        self.vehicle = adapters.vehicle_params(config)
        v = self.vehicle
        self.routes = RoutePlanner(self.net, adapters.routing_params(config),
                                   mission=self.mission)
        self.paths = DrivePlanner(self.net, self.mission, v,
                                  default_lane_width_m=config.map.default_lane_width_m)
        self.start = self._start_state()
        start_node: WaypointId | Pose | None
        if isinstance(scenario.start, PoseStart):
            start_node = Pose(scenario.start.x_m, scenario.start.y_m, scenario.start.yaw_rad)
        elif isinstance(scenario.start, WaypointStart):
            start_node = WaypointId.parse(scenario.start.waypoint)
        else:
            start_node = None
        self.route: Route = self.routes.mission(list(self.checkpoints), start=start_node)
        self.plan = self.paths.plan(self.route)
        self.traffic = Traffic(self.net, self.routes, self.paths, scenario.traffic)
        self.front_m = v.length_m - v.rear_overhang_m
        self.dims = VehicleDims(v.length_m, v.width_m, v.rear_overhang_m)
        region = (self.imported.drivable_region().buffer(BOUNDS_SLACK_M)
                  if self.imported is not None else
                  drivable_region(self.net, self.paths, config.map.default_lane_width_m))
        self.road = RoadEdgeChecker(region, self.dims)
        self.start_moved_m = 0.0
        if not isinstance(scenario.start, PoseStart):
            self.start, self.start_moved_m = self._onto_road(self.start)
        # every node built from the config (ssti_plan/config/adapters.py)
        self.controller = VehicleController(
            adapters.profile_limits(config), adapters.steering_params(config),
            speed=adapters.speed_controller_params(config), acc=adapters.acc_params(config),
            safety=SafetyMonitor(self.dims, adapters.safety_params(config)))
        self.plant = Plant(PlantParams(
            wheelbase_m=v.wheelbase_m, max_steer_rad=v.max_steer_rad,
            max_steer_rate_radps=v.max_steer_rate_radps,
            steer_lag_s=config.sim.steer_lag_s, accel_lag_s=config.sim.accel_lag_s,
            max_speed_mps=v.max_speed_mps + 5.0,
            max_reverse_speed_mps=v.max_reverse_speed_mps + 2.0))
        self.lidar = adapters.lidar_model(config)
        self.tracker = Tracker()
        self.rng = np.random.default_rng(scenario.seed)
        self.collider = CollisionChecker(self.dims, safety_margin_m=0.0)
        self.navigator: Navigator | None = None
        # the CIM runs with traffic, and for a route U-turn too tight to drive as a curve
        # (the Navigator turns around there)
        if self.params.cim and (scenario.traffic or tight_u_turn(
                self.plan, v.min_turn_radius_m) is not None):
            mlr = MultiLaneRoute.build(self.routes.graph, self.route)
            self.navigator = Navigator(
                mlr, self.routes, self.paths, self.plan, self.checkpoints, v,
                params=adapters.cim_params(config),
                lane_change_config=adapters.cim_lane_change_config(config),
                receding_config=adapters.receding_lane_change_config(config),
                turnaround_config=adapters.cim_turnaround_config(config))
            _ = self.navigator.lane_change  # build the NMPC now, not in a tick

    def _start_state(self) -> PlantState:
        sc = self.scenario.start
        if isinstance(sc, PoseStart):
            return PlantState(sc.x_m, sc.y_m, sc.yaw_rad, sc.v_mps)
        if isinstance(sc, WaypointStart):
            wid, v0 = WaypointId.parse(sc.waypoint), sc.v_mps
        else:
            try:
                wid = self.net.checkpoint(self.checkpoints[0])
            except KeyError as exc:
                raise ScenarioError(f"scenario {self.scenario.name!r}: checkpoint "
                                    f"{self.checkpoints[0]} is not in the map") from exc
            v0 = 0.0
        try:
            path, s = self.paths.waypoint_station(wid)
        except Exception as exc:
            raise ScenarioError(f"scenario {self.scenario.name!r}: start {wid} is not a lane "
                                "waypoint") from exc
        x, y, yaw, _ = path.sample(s)
        return PlantState(x, y, yaw, v0)

    def _onto_road(self, st: PlantState) -> tuple[PlantState, float]:
        """A start on a waypoint (the rear axle there) whose footprint leaves the road, as at
        a lane's first waypoint with nothing behind it (the rear overhang stood 1 m past the
        lane's end, and every such run began with a road violation at t = 0.1 s): moved
        forward along its heading, at most the overhang and ``START_SLACK_M``, to where the
        footprint is on the road. Returns the state and how far it moved [m]."""
        limit = self.vehicle.rear_overhang_m + START_SLACK_M
        c, s = math.cos(st.yaw_rad), math.sin(st.yaw_rad)
        for k in range(int(math.ceil(limit / START_STEP_M)) + 1):
            d = min(k * START_STEP_M, limit)
            x, y = st.x_m + d * c, st.y_m + d * s
            pose = Trajectory(np.array([0.0]), np.array([x]), np.array([y]),
                              np.array([st.yaw_rad]))
            res = self.road.check(pose)
            if res.inside or res.outside_area_m2 <= ROAD_AREA_TOL_M2:
                return (st if d == 0.0 else replace(st, x_m=x, y_m=y)), d
        return st, 0.0  # off the road however far it moves: start where asked (the metrics say)

    # ------------------------------------------------------------------------------------
    def run(self, progress: ProgressHook | None = None,
            progress_every_s: float = 1.0) -> RunResult:
        """Drive the scenario to its end. ``progress`` (when given) is called with a
        :class:`SimProgress` at t = 0, every ``progress_every_s`` of simulated time and once
        when the run has ended (``done``)."""
        p = self.params
        dt = 1.0 / p.control_hz
        every = max(int(round(p.control_hz / p.plan_hz)), 1)
        t_limit = self.scenario.end.time_limit_s
        state = self.start
        ego = self._ego(0.0, state)
        at_first = self.scenario.start is None  # a mission starts on its first checkpoint
        pipe = Pipeline(self.plan, self.controller, self.front_m, self.vehicle.width_m,
                        self.navigator, at_first)
        self.pipeline = pipe
        pipe.start(ego)
        start_label = (f"checkpoint {self.checkpoints[0]}" if at_first
                       else str(self.route.nodes[0]))
        moved = (f"moved {self.start_moved_m:.1f} m forward: the footprint at the waypoint "
                 "left the road" if self.start_moved_m > 0.0 else "")
        events: list[Event] = [Event(0.0, "start", start_label, moved)]
        behaviors: list[str] = ["drive"]
        beh_index = {"drive": 0}
        rows: list[tuple[float, ...]] = []
        obstacles_log: list[tuple[float, str, float, float, float, float, float]] = []
        collisions = 0
        in_collision = False
        road_violations = 0
        off_road = False
        min_clear = math.inf
        worst_tick = 0.0
        max_steer = 0.0
        recent: list[tuple[float, float, float, float]] = []
        tracks: list[Any] = []
        nav = self.navigator
        wall0 = time.perf_counter()
        tick = 0
        t = 0.0
        behavior = "drive"
        stop_after = self.scenario.end.stop_after_checkpoints
        n_first = 1 if at_first else 0
        n_total = len(self.checkpoints)

        def report(done: bool = False) -> None:
            if progress is not None:
                progress(SimProgress(t, t_limit, n_first + pipe.n_reached, n_total, behavior,
                                     done))

        next_report = 0.0
        while t < t_limit and not pipe.done:
            if t >= next_report:
                report()
                next_report += max(progress_every_s, dt)
            if stop_after is not None and pipe.n_reached >= stop_after:
                events.append(Event(t, "end", f"{stop_after} checkpoints reached"))
                break
            if pipe.unreachable is not None:
                events.append(Event(t, "end", "unreachable: " + pipe.unreachable.sentence()))
                break
            if tick % every == 0:
                t0 = time.perf_counter()
                boxes = self.traffic.boxes((state.x_m, state.y_m))
                if boxes and p.lidar:
                    scan = self.lidar.scan(Pose2D(state.x_m, state.y_m, state.yaw_rad), boxes,
                                           t, self.rng)
                    tracks = self.tracker.update(scan, t)
                elif boxes:
                    tracks = boxes  # ground truth: the same fields as tracked objects
                tp = pipe.plan_tick(ego, tracks if boxes else [], self._where(state))
                events.extend(tp.events)
                behavior = tp.behavior
                self.plan = pipe.plan
                worst_tick = max(worst_tick, time.perf_counter() - t0)
                # metrics over the last deliberative period: swept footprints
                if len(recent) >= 2:
                    traj = Trajectory(*map(np.array, zip(*recent, strict=True)))
                    edge = self.road.check(traj)
                    outside = not edge.inside and edge.outside_area_m2 >= ROAD_AREA_TOL_M2
                    if outside and not off_road:
                        road_violations += 1
                        events.append(Event(t, "road_violation", self._where(state),
                                            f"{edge.outside_area_m2:.2f} m2 outside"))
                    off_road = outside
                    if boxes:
                        hit, clear = self._collide(traj, boxes)
                        min_clear = min(min_clear, clear)
                        if hit and not in_collision:
                            collisions += 1
                            events.append(Event(t, "collision", self._where(state)))
                        in_collision = hit
                    recent = recent[-1:]
                for b in boxes:
                    obstacles_log.append((t, b.id, b.x_m, b.y_m, b.yaw_rad, b.length_m,
                                          b.width_m))
            cmd = pipe.control_tick(ego, dt)
            state = self.plant.step(state, ActuatorCommand(cmd.steer_rad, cmd.accel_mps2,
                                                           cmd.gear), dt)
            self.traffic.step(t, dt)
            t += dt
            tick += 1
            ego = self._ego(t, state)
            max_steer = max(max_steer, abs(state.steer_rad))
            recent.append((t, state.x_m, state.y_m, state.yaw_rad))
            events.extend(pipe.advance(t, ego))
            if behavior not in beh_index:
                beh_index[behavior] = len(behaviors)
                behaviors.append(behavior)
            if tick % p.record_every == 0:
                rows.append((t, state.x_m, state.y_m, state.yaw_rad, state.v_mps,
                             state.steer_rad, state.accel_mps2, state.gear.sign,
                             beh_index[behavior], self.controller.lateral_error_m))
        wall = time.perf_counter() - wall0
        report(done=True)
        v = self.vehicle
        planned = max(float(np.abs(r.path.kappa_1pm).max()) for pl in pipe.plans
                      for r in pl.runs)
        all_reached = pipe.checkpoints_reached
        reached = pipe.n_reached
        result = RunResult(
            completed=pipe.done or (stop_after is not None and reached >= stop_after),
            checkpoints_reached=([str(self.checkpoints[0])] if at_first else [])
            + all_reached,
            events=events,
            collisions=collisions,
            road_violations=road_violations,
            max_curvature_ratio=math.tan(max_steer) / v.wheelbase_m * v.min_turn_radius_m,
            planned_curvature_ratio=planned * v.min_turn_radius_m,
            min_clearance_m=min_clear,
            sim_time_s=t,
            wall_time_s=wall,
            worst_plan_tick_s=worst_tick,
            vehicle={"length_m": v.length_m, "width_m": v.width_m,
                     "wheelbase_m": v.wheelbase_m, "rear_overhang_m": v.rear_overhang_m,
                     "min_turn_radius_m": v.min_turn_radius_m},
            trace=np.array(rows) if rows else np.zeros((0, 10)),
            behaviors=behaviors,
            obstacles=obstacles_log,
            plan=self.plan,
            network=self.net,
            worst_cim_tick_s=pipe.worst_cim_s,
            cim_curvature_ratio=pipe.cim_kappa * v.min_turn_radius_m,
            turnaround_plan_s=list(nav.turnaround_times_s) if nav is not None else [],
            outcome=(OUTCOME_UNREACHABLE if pipe.unreachable is not None and not pipe.done
                     else ""),
            unreachable=None if pipe.unreachable is None else pipe.unreachable.to_json(),
            safety_interventions=(0 if self.controller.safety is None
                                  else self.controller.safety.interventions),
            plans=(nav.verifier.log.to_json() if nav is not None and nav.verifier is not None
                   else None),
            receding=(None if nav is None or nav.receding_stats is None
                      else nav.receding_stats.as_dict()),
        )
        if self.scenario.expect is not None:
            fails = check_expectations(self.scenario.expect, result)
            result.expectations_met = not fails
            result.expectation_failures = fails
        result.metrics = run_metrics(result, self.cfg, self.paths, self.plant.params)
        return result

    def _ego(self, t: float, s: PlantState) -> EgoState:
        return EgoState(t, s.x_m, s.y_m, s.yaw_rad, s.v_mps, s.steer_rad, s.accel_mps2, s.gear)

    def _where(self, s: PlantState) -> str:
        run: DriveRun = self.controller.run  # type: ignore[assignment]
        lane = run.lane_at(self.controller.s_m) if run is not None else None
        return f"{lane}" if lane is not None else f"({s.x_m:.1f}, {s.y_m:.1f})"

    def _lead(self, tracks: list[Any]) -> LeadState | None:
        """The nearest tracked object on the current path ahead (see ``lead_on_path``)."""
        return lead_on_path(self.controller.run, self.controller.s_m, self.front_m,
                            self.vehicle.width_m, tracks)[0]

    def _collide(self, traj: Trajectory, boxes: list[ObstacleBox]) -> tuple[bool, float]:
        moving = [b for b in boxes if b.speed_mps > 0.0]
        static = [b for b in boxes if b.speed_mps == 0.0]
        preds = [PredictedObstacle.constant_velocity(b, traj.t_s, traj.t_s[-1]) for b in moving]
        self.collider.set_obstacles(static, preds, traj.t_s)
        res = self.collider.check(traj)
        return res.collides, res.min_distance_m
