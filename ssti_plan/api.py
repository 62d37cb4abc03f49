"""The Python API: one :class:`Planner` facade over route management, the MLR, the maneuvers,
the controllers and the closed-loop simulator, configured by one :class:`~ssti_plan.config.Config`.

>>> from ssti_plan import Planner
>>> p = Planner(map="darpa_sample", mission="darpa_sample_mdf")
>>> r = p.route("6.1.3", start="1.1.1")
>>> r.ok, round(r.route.length_m) > 0
(True, True)

A Planner builds its lane graph, locator, drive planner and solver instances once, on first
use, and reuses them for every query; it keeps mutable solver state (warm starts, the drive
session of :meth:`Planner.step`), so **one Planner must be used from one thread at a time**
(use one Planner per thread or worker, or a lock). See docs/api.md.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import rndf
from controllers import (
    AccController,
    AccResult,
    LeadState,
    SpeedProfile,
    SpeedProfiler,
)
from maneuvers import (
    Box,
    LaneChangePlan,
    Road,
    TurnaroundResult,
    VehicleParams,
    plan_lane_change,
    plan_turnaround,
)
from rndf import Mission, RoadNetwork, WaypointId
from ssti_plan.api_drive import DriveSession, checked_world
from ssti_plan.api_types import (
    AccQuery,
    Command,
    LaneChangeQuery,
    MapInfo,
    ObjectState,
    PlannerError,
    ProfileQuery,
    RouteOutcome,
    StepResult,
    TurnaroundQuery,
    WorldState,
    no_route_outcome,
)
from ssti_plan.config import Config, load_config
from ssti_plan.config import adapters as cfgmap
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import Exclusion, LaneStretch, NoRoute, Pose, Route, RoutePlanner
from ssti_plan.validation import (
    MAX_ACCEL_MPS2,
    MAX_ANGLE_RAD,
    MAX_COORD_M,
    MAX_DISTANCE_M,
    MAX_SIZE_M,
    MAX_SPEED_MPS,
)
from ssti_plan.validation import instance as _instance
from ssti_plan.validation import integer as _integer
from ssti_plan.validation import number as _number
from ssti_plan.validation import one_of as _one_of
from ssti_plan.validation import optional as _optional
from ssti_plan.validation import sequence as _sequence

MapSource = str | Path | RoadNetwork
"""A built-in map name (``"darpa_sample"``), a path to an RNDF file, RNDF text, or a parsed
network."""
MissionSource = str | Path | Mission | Sequence[int]
"""A built-in MDF name, an MDF path, MDF text, a parsed Mission, or checkpoint numbers."""
Start = str | WaypointId | Pose


def _looks_like_text(s: str) -> bool:
    return "\n" in s or s.lstrip().startswith(("RNDF_name", "MDF_name"))


class Planner:
    """The facade. ``config``: a :class:`Config`, a YAML path, or None (package defaults);
    ``overrides``: dotted keys on top (``{"vehicle.length_m": 5.0}``); ``map`` / ``mission``:
    loaded right away when given (see :meth:`load_map`, :meth:`load_mission`).

    Not thread-safe: use one Planner from one thread at a time.
    """

    def __init__(self, config: Config | str | Path | None = None, *,
                 overrides: Mapping[str, Any] | None = None,
                 map: MapSource | None = None,  # noqa: A002  (the user-facing name)
                 mission: MissionSource | None = None) -> None:
        if isinstance(config, Config):
            if overrides:
                flat = _flatten(config.model_dump(mode="json"))
                flat.update(overrides)
                config = load_config(overrides=flat).config
            self.config = config
        else:
            self.config = load_config(config, overrides).config
        self.vehicle: VehicleParams = cfgmap.vehicle_params(self.config)
        self._lc_config = cfgmap.lane_change_config(self.config)
        self._ta_config = cfgmap.turnaround_config(self.config)
        self._acc: AccController | None = None
        self._profiler: SpeedProfiler | None = None
        self.network: RoadNetwork | None = None
        self.mission_spec: Mission | None = None
        self.checkpoints: tuple[int, ...] = ()
        self._routes: RoutePlanner | None = None
        self._drive_planner: Any = None
        self._last_route: Route | None = None
        self._last_goal: tuple[Start | None, str | None] = (None, None)
        self._drive: DriveSession | None = None
        self._cim_params: Any = None
        if map is not None:
            self.load_map(map)
        if mission is not None:
            self.load_mission(mission)

    # ---- map and mission -------------------------------------------------------------------
    def load_map(self, source: MapSource, *, name: str = "<string>") -> MapInfo:
        """Load a map: a built-in name, an RNDF path, RNDF text, or a parsed network.

        Raises :class:`rndf.ParseError` (file and line) for malformed text, PlannerError for
        an unknown name/path. Resets the mission, the graph and the drive session.
        """
        if isinstance(source, RoadNetwork):
            net = source
        elif isinstance(source, str) and source in rndf.builtin_names():
            net = rndf.load_builtin(source)
        elif isinstance(source, str) and _looks_like_text(source):
            net = rndf.parse_rndf(source, filename=name, strict=self.config.map.strict)
        elif not isinstance(source, str | Path):
            raise PlannerError(f"map must be a built-in name, a path, RNDF text or a "
                               f"RoadNetwork, got {type(source).__name__}", "map")
        else:
            p = Path(source)
            if not p.is_file():
                raise PlannerError(f"map {str(source)!r} is neither a built-in "
                                   f"({', '.join(rndf.builtin_names())}) nor a file", "map")
            from ssti_plan.interop import MissingExtraError, load_network

            try:
                loaded = load_network(p) or rndf.load(p)
            except MissingExtraError as exc:
                raise PlannerError(f"map {str(source)!r}: {exc}", "map") from None
            if not isinstance(loaded, RoadNetwork):
                raise PlannerError(f"map {str(source)!r} is an MDF, not an RNDF", "map")
            net = loaded
        if not isinstance(net, RoadNetwork):
            raise PlannerError("map: built-in name is an MDF, not an RNDF", "map")
        self.network = net
        self.mission_spec = None
        self.checkpoints = ()
        self._routes = None
        self._drive_planner = None
        self._last_route = None
        self._drive = None
        return self.map_info()

    def load_mission(self, source: MissionSource, *, name: str = "<string>") -> tuple[int, ...]:
        """Load a mission: a built-in MDF name, an MDF path, MDF text, a Mission, or a list of
        checkpoint numbers. Returns the checkpoint sequence. Rebuilds the route planner (the
        MDF speed limits set the travel times)."""
        net = self._net()
        mission: Mission | None
        if isinstance(source, Mission):
            mission = source
        elif isinstance(source, str) and source in rndf.builtin_names():
            loaded = rndf.load_builtin(source)
            if not isinstance(loaded, Mission):
                raise PlannerError(f"mission {source!r} is an RNDF, not an MDF", "mission")
            mission = loaded
        elif isinstance(source, str) and _looks_like_text(source):
            mission = rndf.parse_mdf(source, filename=name, strict=self.config.map.strict)
        elif isinstance(source, str | Path):
            p = Path(source)
            if not p.is_file():
                raise PlannerError(f"mission {str(source)!r} is neither a built-in MDF nor a "
                                   "file", "mission")
            loaded = rndf.load(p)
            if not isinstance(loaded, Mission):
                raise PlannerError(f"mission {str(source)!r} is an RNDF, not an MDF", "mission")
            mission = loaded
        else:
            mission = None
            items = _sequence(source, "mission", PlannerError)
            cps = tuple(_integer(c, f"mission[{i}]", lo=1, hi=10**9, error=PlannerError)
                        for i, c in enumerate(items))
            if not cps:
                raise PlannerError("mission: the checkpoint list is empty", "mission")
            self._check_checkpoints(cps)
        if mission is not None:
            cps = tuple(int(c) for c in mission.checkpoints)
            self._check_checkpoints(cps)
        del net
        self.mission_spec = mission
        self.checkpoints = cps
        self._routes = None
        self._drive_planner = None
        self._drive = None
        return cps

    def _check_checkpoints(self, cps: Sequence[int]) -> None:
        net = self._net()
        for c in cps:
            try:
                net.checkpoint(c)
            except KeyError:
                raise PlannerError(f"mission: checkpoint {c} is not in map {net.name!r}",
                                   "mission") from None

    def map_info(self) -> MapInfo:
        net = self._net()
        wps = list(net.waypoints())
        xs = [w.x_m for w in wps]
        ys = [w.y_m for w in wps]
        bounds = (min(xs), min(ys), max(xs), max(ys)) if xs else (0.0, 0.0, 0.0, 0.0)
        lanes = list(net.lanes())
        n_cp = len(list(net.checkpoints()))
        return MapInfo(name=net.name or "", segments=len(net.segments), lanes=len(lanes),
                       zones=len(net.zones), waypoints=len(xs), checkpoints=n_cp,
                       bounds_m=tuple(float(b) for b in bounds))  # type: ignore[arg-type]

    def _net(self) -> RoadNetwork:
        if self.network is None:
            raise PlannerError("no map loaded (Planner(map=...) or load_map)", "map")
        return self.network

    def _speed_mission(self) -> Mission | None:
        """Where the speed limits come from: the loaded MDF; on a Lanelet2 / CommonRoad map
        without one, the map's own limits (as the simulator and the service's drives take
        them); None: the defaults."""
        if self.mission_spec is not None or self.network is None:
            return self.mission_spec
        from ssti_plan.interop import imported_of

        imported = imported_of(self.network)
        return None if imported is None else imported.mission(self.checkpoints)

    @property
    def routes(self) -> RoutePlanner:
        """The route planner (lane graph and search structures), built once per map/mission."""
        if self._routes is None:
            self._routes = RoutePlanner(self._net(), cfgmap.routing_params(self.config),
                                        mission=self._speed_mission(),
                                        engine=self.config.routing.engine)
        return self._routes

    def share_routes(self, other: Planner) -> None:
        """Use ``other``'s route planner (same map and mission): its graph is read-only once
        built, so sessions on one map need not build their own. Raises PlannerError when the
        maps or missions differ."""
        if other.network is not self.network or other.mission_spec is not self.mission_spec:
            raise PlannerError("share_routes: the planners have different maps or missions",
                               "map")
        self._routes = other.routes

    # ---- routing ---------------------------------------------------------------------------
    def _start(self, start: Start | None, field_name: str = "start") -> Start:
        if start is None:
            if not self.checkpoints:
                raise PlannerError("start: give a start (or load a mission: its first "
                                   "checkpoint is the default start)", field_name)
            return self._net().checkpoint(self.checkpoints[0])
        if isinstance(start, str):
            return self._wp(start, field_name)
        if isinstance(start, Pose):
            _number(start.x_m, f"{field_name}.x_m", lo=-MAX_COORD_M, hi=MAX_COORD_M,
                    error=PlannerError)
            _number(start.y_m, f"{field_name}.y_m", lo=-MAX_COORD_M, hi=MAX_COORD_M,
                    error=PlannerError)
            _number(start.yaw_rad, f"{field_name}.yaw_rad", lo=-MAX_ANGLE_RAD, hi=MAX_ANGLE_RAD,
                    error=PlannerError)
            return start
        if isinstance(start, WaypointId):
            return self._wp(start, field_name)
        raise PlannerError(f"{field_name} must be a waypoint id or a Pose, got "
                           f"{type(start).__name__}", field_name)

    def _wp(self, s: str | WaypointId, field_name: str) -> WaypointId:
        if isinstance(s, WaypointId):
            wid = s
        elif not isinstance(s, str):
            raise PlannerError(f"{field_name} must be a waypoint id like '1.2.3', got "
                               f"{type(s).__name__}", field_name)
        else:
            try:
                wid = WaypointId.parse(s)
            except ValueError as exc:
                raise PlannerError(f"{field_name}: {exc}", field_name) from None
        if wid not in self.routes.graph.index:
            raise PlannerError(f"{field_name}: {wid} is not a node of the map", field_name)
        return wid

    def route(self, goal: str | WaypointId, start: Start | None = None,
              exclude: Sequence[str] | Exclusion = ()) -> RouteOutcome:
        """The shortest route from ``start`` (waypoint id, Pose; default: the mission's first
        checkpoint) to ``goal`` avoiding ``exclude`` (waypoint ids ``"1.2.3"`` or lane
        stretches ``"1.2.3-1.2.5"``)."""
        s = self._start(start)
        g = self._wp(goal, "goal")
        excl = self._exclusion(exclude)
        try:
            r = self.routes.route(s, g, excl)
        except NoRoute as exc:
            return no_route_outcome(exc, excl)
        except KeyError as exc:
            raise PlannerError(f"unknown node {exc}", "goal") from None
        self._last_route = r
        self._last_goal = (start, str(g))
        return RouteOutcome(True, r)

    def mission(self, start: Start | None = None,
                exclude: Sequence[str] | Exclusion = ()) -> RouteOutcome:
        """The loaded mission's checkpoints in order (from ``start``, default the first)."""
        if not self.checkpoints:
            raise PlannerError("no mission loaded", "mission")
        excl = self._exclusion(exclude)
        s = None if start is None else self._start(start)
        try:
            r = self.routes.mission(list(self.checkpoints), start=s, exclude=excl)
        except NoRoute as exc:
            # without a start the mission starts at its first checkpoint: leg i ends at the
            # (i+1)-th; from a start, leg i ends at the i-th
            i = exc.leg if s is not None else exc.leg + 1
            cp = self.checkpoints[i] if 0 <= i < len(self.checkpoints) else None
            return no_route_outcome(exc, excl, cp)
        self._last_route = r
        self._last_goal = (start, None)
        return RouteOutcome(True, r)

    def reroute(self, excluded: Sequence[str] | Exclusion, goal: str | None = None,
                start: Start | None = None) -> RouteOutcome:
        """Replan the last query (route or mission) with ``excluded`` points blocked
        (the CIM's reroute request); ``goal``/``start`` override the last query's."""
        last_start, last_goal = self._last_goal
        start = start if start is not None else last_start
        goal = goal if goal is not None else last_goal
        if goal is None:
            if self.checkpoints:
                return self.mission(start, excluded)
            raise PlannerError("reroute: no previous route and no goal given", "goal")
        return self.route(goal, start, excluded)

    def _exclusion(self, exclude: Sequence[str] | Exclusion) -> Exclusion:
        """``exclude`` as an Exclusion whose every waypoint is a node of the map (PlannerError
        on ``exclude`` otherwise, never the routing's KeyError)."""
        if isinstance(exclude, Exclusion):
            excl = exclude
        else:
            items = _sequence(exclude, "exclude", PlannerError)
            for i, it in enumerate(items):
                if not isinstance(it, str | WaypointId | LaneStretch):
                    raise PlannerError(f"exclude[{i}] must be a waypoint id '1.2.3' or a "
                                       f"stretch '1.2.3-1.2.6', got {type(it).__name__}",
                                       "exclude")
            try:
                excl = Exclusion.of(*items) if items else Exclusion()
            except ValueError as exc:
                raise PlannerError(f"exclude: {exc}", "exclude") from None
        index = self.routes.graph.index
        for w in excl.waypoints:
            if w not in index:
                raise PlannerError(f"exclude: {w} is not a node of the map", "exclude")
        for st in excl.stretches:
            for w in (st.first, st.last):
                if w not in index:
                    raise PlannerError(f"exclude: {w} (of the stretch {st.first}-{st.last}) is "
                                       "not a node of the map", "exclude")
        return excl

    def mlr(self, route: Route | None = None) -> MultiLaneRoute:
        """The Multi-Lane Route of ``route`` (default: the last route planned)."""
        r = route or self._last_route
        if r is None:
            raise PlannerError("mlr: plan a route first", "route")
        return MultiLaneRoute.build(self.routes.graph, r)

    # ---- maneuvers -------------------------------------------------------------------------
    def plan_lane_change(self, q: LaneChangeQuery) -> LaneChangePlan:
        """Solve a lane change with the NMPC (one cached solver per vehicle and config); an
        impossible one comes back with ``feasible`` False and the status, never raised;
        non-finite or non-positive numbers raise PlannerError naming the field."""
        _instance(q, "query", LaneChangeQuery, PlannerError)
        speed = _number(q.speed_mps, "speed_mps", lo=0.0, lo_open=True, hi=MAX_SPEED_MPS,
                        error=PlannerError)
        width = _number(q.lane_width_m, "lane_width_m", lo=0.0, lo_open=True, hi=MAX_SIZE_M,
                        error=PlannerError)
        direction = _one_of(q.direction, "direction", ("left", "right"), PlannerError)
        obstacle = (None if q.obstacle_s_m is None else
                    _number(q.obstacle_s_m, "obstacle_s_m", lo=0.0, lo_open=True,
                            hi=MAX_DISTANCE_M, error=PlannerError))
        return plan_lane_change(speed, width, direction, obstacle_s_m=obstacle,
                                vehicle=self.vehicle, config=self._lc_config)

    def plan_turnaround(self, q: TurnaroundQuery) -> TurnaroundResult:
        """Decide and solve a U-turn or K-point turn (the paper's rule); raises PlannerError
        for a malformed road, returns ``feasible`` False when none exists."""
        _instance(q, "query", TurnaroundQuery, PlannerError)
        width = _number(q.road_width_m, "road_width_m", lo=0.0, lo_open=True, hi=MAX_SIZE_M,
                        error=PlannerError)
        lanes = _integer(q.lanes_each_way, "lanes_each_way", lo=1, hi=16, error=PlannerError)
        ahead = _number(q.space_ahead_m, "space_ahead_m", lo=0.0, hi=MAX_DISTANCE_M,
                        error=PlannerError)
        behind = _number(q.space_behind_m, "space_behind_m", lo=0.0, hi=MAX_DISTANCE_M,
                         error=PlannerError)
        boxes = _sequence(q.obstacles, "obstacles", PlannerError, max_len=1000)
        for i, b in enumerate(boxes):
            _instance(b, f"obstacles[{i}]", Box, PlannerError)
            for k in ("x_min_m", "y_min_m", "x_max_m", "y_max_m"):
                _number(getattr(b, k), f"obstacles[{i}].{k}", lo=-MAX_COORD_M, hi=MAX_COORD_M,
                        error=PlannerError)
        try:
            road = Road(width, lanes, ahead, behind, boxes)
        except (TypeError, ValueError) as exc:
            raise PlannerError(f"road: {exc}", "road") from None
        return plan_turnaround(road, self.vehicle, self._ta_config)

    # ---- controllers -----------------------------------------------------------------------
    def acc(self, q: AccQuery) -> AccResult:
        """One ACC tick on the Planner's OSQP instance (warm-started from the previous tick)."""
        _instance(q, "query", AccQuery, PlannerError)
        v = _number(q.ego_speed_mps, "ego_speed_mps", lo=-MAX_SPEED_MPS, hi=MAX_SPEED_MPS,
                    error=PlannerError)
        a = _number(q.ego_accel_mps2, "ego_accel_mps2", lo=-MAX_ACCEL_MPS2, hi=MAX_ACCEL_MPS2,
                    error=PlannerError)
        vset = _number(q.set_speed_mps, "set_speed_mps", lo=0.0, hi=MAX_SPEED_MPS,
                       error=PlannerError)
        lead = q.lead
        if lead is not None:
            _instance(lead, "lead", LeadState, PlannerError)
            lead = LeadState(
                _number(lead.gap_m, "lead.gap_m", lo=-MAX_DISTANCE_M, hi=MAX_DISTANCE_M,
                        error=PlannerError),
                _number(lead.speed_mps, "lead.speed_mps", lo=-MAX_SPEED_MPS, hi=MAX_SPEED_MPS,
                        error=PlannerError),
                _number(lead.accel_mps2, "lead.accel_mps2", lo=-MAX_ACCEL_MPS2,
                        hi=MAX_ACCEL_MPS2, error=PlannerError))
        if self._acc is None:
            self._acc = AccController(cfgmap.acc_params(self.config))
        return self._acc.step(v, a, vset, lead)

    def speed_profile(self, q: ProfileQuery) -> SpeedProfile:
        """A jerk-limited ruckig profile (limits from ``profile`` capped by ``vehicle``)."""
        _instance(q, "query", ProfileQuery, PlannerError)
        kind = _one_of(q.kind, "kind", ("set_speed", "stop"), PlannerError)
        v0 = _number(q.v0_mps, "v0_mps", lo=0.0, hi=MAX_SPEED_MPS, error=PlannerError)
        a0 = _number(q.a0_mps2, "a0_mps2", lo=-MAX_ACCEL_MPS2, hi=MAX_ACCEL_MPS2,
                     error=PlannerError)
        if self._profiler is None:
            self._profiler = SpeedProfiler(cfgmap.profile_limits(self.config))
        pr = self._profiler
        if kind == "set_speed":
            if q.target_speed_mps is None:
                raise PlannerError("target_speed_mps is required for kind set_speed",
                                   "target_speed_mps")
            target = _number(q.target_speed_mps, "target_speed_mps", lo=0.0, hi=MAX_SPEED_MPS,
                             error=PlannerError)
            return pr.set_speed(target, v0, a0)
        if q.distance_m is None:
            raise PlannerError("distance_m is required for kind stop", "distance_m")
        dist = _number(q.distance_m, "distance_m", lo=0.0, hi=MAX_DISTANCE_M, error=PlannerError)
        cruise = _optional(q.cruise_speed_mps, "cruise_speed_mps", lo=0.0, lo_open=True,
                           hi=MAX_SPEED_MPS, error=PlannerError)
        return pr.stop(dist, v0, a0, cruise_speed_mps=cruise)

    # ---- one tick of the lower nodes -------------------------------------------------------
    def start_drive(self, route: Route | None = None) -> None:
        """Start a :meth:`step` session along ``route`` (default: the last route planned, or
        the mission): the same node pipeline the simulator drives (the CIM through the
        Navigator, Basic Mobility, Vehicle Path, Vehicle Controller)."""
        from ssti_plan.behaviors.navigator import Navigator
        from ssti_plan.collision import VehicleDims
        from ssti_plan.drive_plan import DrivePlanner, PlanError
        from ssti_plan.nodes.safety_monitor import SafetyMonitor
        from ssti_plan.nodes.vehicle_controller import VehicleController
        from ssti_plan.path import PathError
        from ssti_plan.pipeline import Pipeline

        r = route or self._last_route
        if r is None:
            out = self.mission() if self.checkpoints else None
            if out is None or not out.ok:
                raise PlannerError("step: plan a route (or load a mission) first", "route")
            r = out.route
        assert r is not None
        if self._drive_planner is None:
            self._drive_planner = DrivePlanner(
                self._net(), self._speed_mission(), self.vehicle,
                comfort=cfgmap.lane_change_comfort(self.config),
                default_lane_width_m=self.config.map.default_lane_width_m)
        try:
            plan = self._drive_planner.plan(r)
        except (PlanError, PathError) as exc:
            raise PlannerError(f"route: cannot be driven: {exc}", "route") from None
        v = self.vehicle
        ctl = VehicleController(cfgmap.profile_limits(self.config),
                                cfgmap.steering_params(self.config),
                                cfgmap.speed_controller_params(self.config),
                                acc=cfgmap.acc_params(self.config),
                                safety=SafetyMonitor(
                                    VehicleDims(v.length_m, v.width_m, v.rear_overhang_m),
                                    cfgmap.safety_params(self.config)))
        if self._cim_params is None:
            self._cim_params = cfgmap.cim_params(self.config)
        checkpoints = [leg.checkpoint for leg in r.legs if leg.checkpoint is not None]
        navigator = Navigator(MultiLaneRoute.build(self.routes.graph, r), self.routes,
                              self._drive_planner, plan, checkpoints, v,
                              params=self._cim_params,
                              lane_change_config=cfgmap.cim_lane_change_config(self.config),
                              receding_config=cfgmap.receding_lane_change_config(self.config),
                              turnaround_config=cfgmap.cim_turnaround_config(self.config))
        pipe = Pipeline(plan, ctl, v.length_m - v.rear_overhang_m, v.width_m, navigator)
        self._drive = DriveSession(r, plan, pipe)

    def start_pose(self) -> tuple[float, float, float]:
        """Where the drive session's path starts: x [m], y [m], yaw [rad] (starts the drive
        along the last route if none is running)."""
        if self._drive is None:
            self.start_drive()
        assert self._drive is not None
        return self._drive.start_pose()

    def step(self, world: WorldState) -> StepResult:
        """One tick of the node pipeline the simulator drives, for ``world.dt_s`` (see
        :meth:`ssti_plan.api_drive.DriveSession.step`); starts the drive along the last route
        if none is running."""
        world = checked_world(world)
        if self._drive is None:
            self.start_drive()
        assert self._drive is not None
        return self._drive.step(world, 1.0 / self.config.sim.control_hz)

    # ---- closed loop -----------------------------------------------------------------------
    def simulate(self, scenario: Any, base_dir: str | Path | None = None,
                 progress: Callable[[Any], None] | None = None) -> Any:
        """Run a scenario (a :class:`ssti_plan.sim.scenario.Scenario`, scenario YAML text or a
        path) closed loop with this Planner's config (plus the scenario's own overrides).
        ``progress``: called with a :class:`ssti_plan.sim.progress.SimProgress` every
        simulated second and at the end. Returns the simulator's ``RunResult``
        (``to_json()`` gives run.json)."""
        from ssti_plan.sim.scenario import Scenario, load_scenario, parse_scenario
        from ssti_plan.sim.simulator import Simulation

        if isinstance(scenario, Scenario):
            sc = scenario
        elif isinstance(scenario, str) and _looks_like_text(scenario) or (
                isinstance(scenario, str) and scenario.lstrip().startswith("{")):
            sc = parse_scenario(scenario)
        else:
            sc, base = load_scenario(scenario)
            base_dir = base_dir or base
        cfg = self.config
        if sc.config:
            flat = _flatten(cfg.model_dump(mode="json"))
            flat.update(sc.config)
            cfg = load_config(overrides=flat).config
        return Simulation(sc, cfg, base_dir).run(progress=progress)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


__all__ = [
    "AccQuery",
    "LeadState",
    "Command",
    "LaneChangeQuery",
    "MapInfo",
    "ObjectState",
    "Planner",
    "PlannerError",
    "ProfileQuery",
    "RouteOutcome",
    "StepResult",
    "TurnaroundQuery",
    "WorldState",
]
