"""U-turns and multi-point turns as drive runs: the road rectangle is built from the MLR's
current and opposing lanes (the CIM's :class:`~ssti_plan.cim.TurnaroundRequest`), the
turnaround OCP (``maneuvers.plan_turnaround``: the paper's U-turn / K-turn rule) is solved in
the rectangle's frame, checked for feasibility inside the rectangle, transformed to the map
frame, and cut at the cusps into one run per move with the gear of the move.

Road frame: origin on the right kerb abreast the ego's rear axle, x along the ego's heading,
y to its left; the ego lane's centre is at y = lane width / 2 (the Road's convention), so the
rectangle is placed by the ego's own pose (the CIM requests the turn at rest, aligned in its
lane).

Static obstacles in the turn area (``plan(..., obstacles=...)``): each becomes the road-frame
axis-aligned box around it, clipped to the rectangle, and the OCP keeps the car clear of it;
a box across the whole road shortens the rectangle instead. When no turn is found with them
the alternatives are tried in order: more moves, then turning earlier (backing up straight
first, into the room before an obstacle) or later (driving straight ahead first, into the
room after it), the smaller shift first. The plan's message says which one was taken; a
failure names the obstacles that the turn without them would have hit.

The real road (``plan(..., region=...)``): the rectangle is straight, the road may bend, so
its corners can leave the road. Given the drivable area near the car in the map frame
(``turn_region``: the ego lane's and the opposing lanes' polygons, the ground between them,
grown by a margin), the car's oriented box at every sample of the plan (4 poses per
interval) must lie inside it; a plan that leaves it is not returned. The alternatives are
then, in order: a shorter rectangle (the part of the road around the car where the
rectangle stays inside the region), then, in that part, more moves and turning earlier /
later. A failure says where the rectangle leaves the region.

Elsewhere along the lane (``plan(..., lane=...)``, issue 15.2/15.3): when no turn fits where
the car stands (a bend, a static object in the turn area), the places along the ego lane up
to ``max_backup_m`` back and ``max_ahead_m`` ahead are rated (``turn_stations``: the
rectangle aligned with the lane there, cut to the region and before the blockage; the
geometric construction's moves there and the drive to it) and the best few are planned; the
plan's first run drives there along the lane (backing up or driving on, ``approach_path``,
clear of the static obstacles and inside the region). Only when none works does it fail,
naming what it tried. A straight move ahead or a drive along the lane that the controller
would not drive to its end (a static obstacle on its path within the ACC's standstill gap,
``lead_stop``) is not planned (the OCP's own moves are not checked so).

The margin: every plan is first looked for ``region_margin_m`` inside the region (the
controller overshoots cusps by a few decimetres), then, when none fits so, on the region
itself. The region the Navigator passes is ``lane_paths_region`` of the corner-filleted lane
paths the car drives (the simulator's road: the raw waypoints' polygons reach beyond it on
the outside of a bend).

The parts, one module each: ``turnaround_moves`` (the road frame, the trajectory cut into
moves), ``turnaround_options`` (the static obstacles in the turn area, the ways of turning
around them), ``turnaround_region`` (the drivable region, the footprint's check against it,
the straight part of the road), ``turnaround_stations`` (the places along the lane); this
module holds :class:`TurnaroundBehavior`, which plans with them (the order of its attempts:
``TurnaroundBehavior.plan``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import shapely

from maneuvers import (
    Road,
    TurnaroundConfig,
    TurnaroundKind,
    TurnaroundResult,
    VehicleParams,
    check_feasibility,
    construct,
    footprint_corners,
    plan_turnaround,
)
from maneuvers import Trajectory as ManeuverTrajectory
from maneuvers.turnaround import phase_sequence
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import make_run
from ssti_plan.behaviors.turnaround_moves import RoadFrame, move_path, road_for, split_moves
from ssti_plan.behaviors.turnaround_options import (
    STATIC_MAX_SPEED_MPS,
    AreaBox,
    TurnOption,
    _car_box,
    _hit_boxes,
    _more_moves,
    _sweep_blocker,
    _within,
    merge_boxes,
    option_road,
    room_start,
    shift_options,
    straight_move,
    turn_area_boxes,
    usable_range,
)
from ssti_plan.behaviors.turnaround_region import (
    REGION_TOLERANCE_M2,
    RegionMiss,
    StraightPart,
    _centroid,
    footprint_outside,
    straight_part,
    with_margin,
)
from ssti_plan.behaviors.turnaround_stations import TurnStation, turn_stations
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.path import ReferencePath
from ssti_plan.perception.types import ObstacleBox
from ssti_plan.pipeline import lead_on_path

DEFAULT_TURNAROUND_CONFIG = TurnaroundConfig(edge_margin_m=0.25)
"""The closed-loop turnarounds without a config file; ``turnaround.cim_edge_margin_m``'s
default equals it (tests/api/test_config_sections.py)."""

MAX_OBSTACLE_SLOTS = 4
"""Obstacle boxes the OCP takes at most when the config's slots are too few (beyond it the
pairs whose bounding box adds the least area are merged)."""
MORE_MOVES_ITERATIONS = 100
"""The iteration cap of the "more moves" attempts (their seeds, from a construction that an
obstacle stopped, are rough; a full budget for two long problems cost seconds)."""
ALTERNATIVES_WORK = 6000
"""The solver work the alternatives of one ``plan`` may spend after the first attempt, in
IPOPT iterations times phases (an iteration's cost grows about linearly with the phase
count): each alternative's iteration cap is what is left divided by the phases it may solve;
below ``MIN_ALTERNATIVE_ITERATIONS`` it is skipped. The turns found by alternatives in the
tests and the seeded cases used 500-5600."""
MIN_ALTERNATIVE_ITERATIONS = 40
"""An alternative with a smaller iteration cap than this is not solved (the probes' cap)."""
PLAN_SPEED_MARGIN_MPS = 0.3
"""A turnaround move's speed cap along its path is the OCP's speed there plus this [m/s]."""
MIN_MOVE_CAP_MPS = 0.6
"""...and at least this, so that the car sets off where the OCP starts from rest [m/s]."""
REGION_MARGIN_M = 0.25
"""``TurnaroundBehavior.region_margin_m``'s default [m]: the controller overshoots a cusp by
a few decimetres."""
MAX_BACKUP_M = 30.0
"""``TurnaroundBehavior.max_backup_m``'s default [m]."""
MAX_AHEAD_M = 15.0
"""``TurnaroundBehavior.max_ahead_m``'s default [m]."""
MAX_STATIONS = 3
"""``TurnaroundBehavior.max_stations``'s default."""
LEAD_STEP_M = 0.5
"""``lead_stop`` looks for the lead every this far along a forward run [m]."""
LEAD_GAP_M = 6.0
"""``TurnaroundBehavior.lead_gap_m``'s default [m]: the controller's ACC stops the car its
standstill gap (5 m) plus its creep margin (0.5 m) short of a stopped lead on the path."""


class TurnaroundBehavior:
    """Plans turnarounds (the OCPs are cached inside ``maneuvers`` per phase count)."""

    def __init__(self, vehicle: VehicleParams, config: TurnaroundConfig | None = None,
                 lat_accel_mps2: float = 2.0, *, region_margin_m: float = REGION_MARGIN_M,
                 max_backup_m: float = MAX_BACKUP_M, max_ahead_m: float = MAX_AHEAD_M,
                 max_stations: int = MAX_STATIONS, lead_gap_m: float = LEAD_GAP_M) -> None:
        for name, v in (("region_margin_m", region_margin_m), ("max_backup_m", max_backup_m),
                        ("max_ahead_m", max_ahead_m)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"TurnaroundBehavior: {name} must be finite and >= 0, got {v}")
        if max_stations < 0:
            raise ValueError(f"TurnaroundBehavior: max_stations must be >= 0, got {max_stations}")
        self.vehicle = vehicle
        self.config = config or DEFAULT_TURNAROUND_CONFIG
        self.lat_accel_mps2 = lat_accel_mps2
        self.region_margin_m = region_margin_m
        """Kept between the plan's footprint and the region's edge where the road allows it
        (the controller overshoots cusps by a few decimetres); less when it does not [m]."""
        self.max_backup_m = max_backup_m
        """How far back along the lane a turn may start when none fits where the car
        stands [m]."""
        self.max_ahead_m = max_ahead_m
        """How far ahead along the lane (towards the blockage) a turn may start [m]."""
        self.max_stations = max_stations
        """Places along the lane tried at most per margin (the best first)."""
        self.lead_gap_m = lead_gap_m
        """A straight move ahead or a drive along the lane must end at least this far before
        a static obstacle on its path (``lead_stop``) [m]."""
        self.last: TurnaroundResult | None = None
        self.tried: tuple[str, ...] = ()
        """The options of the last ``plan``, in order, each with its outcome."""
        self._work: int | None = None
        """What the alternatives of the running ``plan`` may still spend (None before its
        first attempt; ``ALTERNATIVES_WORK`` after it)."""
        self._memo: dict[tuple[object, ...], TurnaroundResult] = {}
        """The solves of the running ``plan`` by problem (a later pass reuses them)."""

    def plan(self, request: TurnaroundRequest, ego: EgoState,
             obstacles: Sequence[ObstacleBox] = (), *,
             region: shapely.Geometry | None = None,
             lane: ReferencePath | None = None) -> BehaviorPlan:
        """One run per move; a typed failure, with the reason, when no turnaround is found.

        obstacles: map-frame boxes in or near the turn area (and along the lane behind the
        car, up to ``max_backup_m``); the static ones (speed <= ``STATIC_MAX_SPEED_MPS``)
        are avoided, the others ignored (traffic is the CIM's).
        region: the drivable area near the car, map frame (``turn_region`` /
        ``lane_paths_region``); the plan's swept footprint lies inside it, ``region_margin_m``
        inside it where a turn fits so, else on it. None: the rectangle alone.
        lane: the ego lane's centreline in the direction of travel (map frame). Given with
        the region, a turn that fits nowhere from where the car stands is looked for at other
        places along the lane (``turn_stations``: up to ``max_backup_m`` back, up to
        ``max_ahead_m`` ahead, where the rectangle aligned with the lane there lies on the
        road, the fewest moves and the shortest way there first): the plan's first run
        drives there along the lane (``approach_path``: clear of the static obstacles, inside
        the region), the turn's moves follow.

        The order, cheap first: ``region_margin_m`` inside the region, the turn from where
        the car stands (``_plan_here(quick=True)``: the rectangle, a shorter one where the road
        bends) then at most ``max_stations`` places along the lane; the same on the region
        itself; then from where the car stands with every alternative (more moves, turning
        earlier or later around obstacles). The work is bounded: the first attempt has its
        own caps, everything after it shares ``ALTERNATIVES_WORK`` (a problem already solved
        in an earlier pass is not solved again).
        """
        self._work, self._memo = None, {}
        try:
            return self._plan_passes(request, ego, obstacles, region, lane)
        finally:
            self._memo = {}

    def _plan_passes(self, request: TurnaroundRequest, ego: EgoState,
                     obstacles: Sequence[ObstacleBox], region: shapely.Geometry | None,
                     lane: ReferencePath | None) -> BehaviorPlan:
        """``plan``'s passes (see there)."""
        passes = [(self.region_margin_m, True)] if region is not None \
            and self.region_margin_m > 0 else []
        passes += [(0.0, True), (0.0, False)]
        tried: list[str] = []
        solve_s = 0.0
        first: BehaviorPlan | None = None
        places = 0
        for k, (margin, quick) in enumerate(passes):
            reg = region if region is None or margin <= 0 else with_margin(
                region, margin, ego, self.vehicle)
            note = f" ({margin:.2f} m inside the drivable region)" if margin > 0 else ""
            # the first pass's options as _plan_here names them; the later ones say which
            prefix = "" if k == 0 else \
                "here, on the region itself: " if quick else "here, around the obstacles: "
            res = self._plan_here(request, ego, obstacles, region=reg, quick=quick)
            solve_s += res.solve_time_s
            tried.extend(f"{prefix}{t}" for t in self.tried)
            if res.success:
                self.tried = tuple(tried)
                return replace(res, solve_time_s=solve_s)
            first = first if first is not None and quick else res
            if reg is None or lane is None or self.max_stations == 0 or not quick:
                continue
            stations = turn_stations(request, ego, obstacles, reg, lane, self.vehicle,
                                     self.config, self.max_backup_m, self.max_ahead_m)
            if not stations:
                tried.append(f"along the lane{note}: no place within {self.max_backup_m:.0f} m "
                             f"back or {self.max_ahead_m:.0f} m ahead where the road is "
                             "straight and wide enough for a turn, reached clear of obstacles")
            for st in stations[:self.max_stations]:
                places += 1
                here = replace(ego, x_m=st.x_m, y_m=st.y_m, yaw_rad=st.yaw_rad, v_mps=0.0,
                               steer_rad=0.0)
                res = self._plan_here(st.request, here, obstacles, region=reg, quick=True)
                solve_s += res.solve_time_s
                tried.extend(f"{st.name}{note}: {t}" for t in self.tried)
                if res.success:
                    res = self._approached(res, st, solve_s, note)
                    held = self.lead_stop(res.runs[:1], obstacles)
                    if not held:
                        self.tried = tuple(tried)
                        return res
                    tried.append(f"{st.name}{note}: {held}")
        self.tried = tuple(tried)
        assert first is not None
        if lane is None or region is None:
            return replace(first, solve_time_s=solve_s)
        return replace(first, solve_time_s=solve_s, message=(
            f"turnaround: no turn fits where the car stands nor at {places} place(s) along "
            f"the lane (up to {self.max_backup_m:.0f} m back, {self.max_ahead_m:.0f} m ahead); "
            f"where it stands: {first.message.removeprefix('turnaround: ')[:400]}; "
            f"tried: {'; '.join(tried)}"))

    def lead_stop(self, runs: Sequence[DriveRun], obstacles: Sequence[ObstacleBox]) -> str:
        """Why a forward run of ``runs`` would not be driven to its end ("" when every one
        would): a static obstacle on its path ahead (``pipeline.lead_on_path``: beyond the
        end along the end's tangent too) is the controller's stopped lead, and its ACC holds
        the car ``lead_gap_m`` short of it."""
        statics = [ob for ob in obstacles if ob.speed_mps <= STATIC_MAX_SPEED_MPS]
        if not statics:
            return ""
        front = self.vehicle.length_m - self.vehicle.rear_overhang_m
        for k, run in enumerate(runs):
            if run.gear is not Gear.DRIVE:
                continue
            end = run.path.length_m
            for s_m in np.append(np.arange(0.0, end - 0.05, LEAD_STEP_M), end - 0.05):
                lead, lead_id = lead_on_path(run, max(float(s_m), 0.0), front,
                                             self.vehicle.width_m, statics)
                short = end - s_m - (lead.gap_m - self.lead_gap_m) if lead is not None else 0.0
                if short > 0.05:
                    return (f"move {k + 1} would be held {short:.1f} m short of its end by "
                            f"static obstacle {lead_id!r} on its path (the controller stops "
                            f"{self.lead_gap_m:.1f} m short of a stopped lead)")
        return ""

    def _straight_run(self, ego: EgoState, distance_m: float) -> DriveRun:
        """The forward run straight ahead of the car by ``distance_m`` [m] (map frame)."""
        c, sn = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
        path = ReferencePath.from_points(np.array([[ego.x_m, ego.y_m],
                                                   [ego.x_m + c * distance_m,
                                                    ego.y_m + sn * distance_m]]), ds_m=0.5)
        return make_run(path, Gear.DRIVE, self.config.max_speed_mps, self.lat_accel_mps2)

    def _approached(self, res: BehaviorPlan, st: TurnStation, solve_s: float, note: str
                    ) -> BehaviorPlan:
        """The turn at station ``st`` with the drive there along the lane as its first move
        (the moves' marks renumbered)."""
        gear = Gear.REVERSE if st.distance_m > 0 else Gear.DRIVE
        cap = self.vehicle.max_reverse_speed_mps if gear is Gear.REVERSE \
            else self.config.max_speed_mps
        kind = res.detail or "k_turn"
        n = len(res.runs) + 1
        first = make_run(st.path, gear, cap, self.lat_accel_mps2,
                         (Mark(0.0, "turnaround", f"{kind} move 1/{n}", st.path.length_m,
                               "left"),))
        runs = [first]
        for k, run in enumerate(res.runs):
            marks = tuple(replace(m, label=f"{kind} move {k + 2}/{n}")
                          if m.kind == "turnaround" else m for m in run.marks)
            runs.append(replace(run, marks=marks))
        msg = res.message.replace(f"in {len(res.runs)} move(s)", f"in {n} move(s)", 1)
        return replace(res, runs=tuple(runs), solve_time_s=solve_s,
                       message=f"{msg}, {st.name}{note}")

    def _plan_here(self, request: TurnaroundRequest, ego: EgoState,
                   obstacles: Sequence[ObstacleBox] = (), *,
                   region: shapely.Geometry | None = None, quick: bool = False
                   ) -> BehaviorPlan:
        """The turn from where the car stands: one run per move (see the module docstring);
        a typed failure when no turnaround is feasible or the solution leaves the rectangle.

        obstacles: map-frame boxes in or near the turn area; the static ones (speed <=
        ``STATIC_MAX_SPEED_MPS``) are avoided, the others ignored (traffic is the CIM's).
        region: the drivable area near the car, map frame (``turn_region``); when given the
        plan's swept footprint lies inside it (``shapely.prepare`` is applied to it). None:
        the rectangle alone.

        quick: only the rectangle and, where the road bends, the shorter one around the car;
        no more moves, no turning earlier or later (the caller tries places along the lane
        first).

        The work is bounded: at most 1 + 1 (shorter rectangle) + 1 (more moves) +
        ``MAX_SHIFT_OPTIONS`` calls of ``plan_turnaround``, each with its attempt count and
        iteration caps; the alternatives skip the phase counts below the construction's.
        """
        self.tried = ()
        try:
            road, frame = road_for(request, ego)
        except ValueError as exc:
            return failed(BehaviorStatus.INVALID, f"turnaround road: {exc}")
        every = turn_area_boxes(obstacles, road, frame)
        x_lo, x_hi, boxes = usable_range(road, every, self.vehicle)
        if len(boxes) > self.config.max_obstacles:
            boxes = merge_boxes(boxes, MAX_OBSTACLE_SLOTS, _car_box(road, self.vehicle))
        config = self.config if len(boxes) <= self.config.max_obstacles else replace(
            self.config, max_obstacles=MAX_OBSTACLE_SLOTS)
        free_area = Road(road.width_m, road.lanes_each_way, road.space_ahead_m,
                         road.space_behind_m, tuple(a.box for a in every)).region()
        if region is not None:
            shapely.prepare(region)
            c = footprint_corners(np.array([ego.x_m]), np.array([ego.y_m]),
                                  np.array([ego.yaw_rad]), self.vehicle)
            here = shapely.Polygon(c[0])
            off = here.difference(region)
            if off.area >= REGION_TOLERANCE_M2:
                x, y = _centroid(off)
                return failed(BehaviorStatus.INFEASIBLE,
                              f"turnaround: the car where it stands is not inside the drivable "
                              f"region ({off.area:.2f} m2 outside near ({x:.1f}, {y:.1f}))")
        m = config.edge_margin_m
        tried: list[str] = []
        solve_s = 0.0
        fail: BehaviorPlan | None = None  # the first option's failure
        base: TurnaroundResult | None = None  # the last turn from where the car stands
        miss: tuple[str, RegionMiss] | None = None  # the first plan that left the region
        straight: StraightPart | None = None
        lo, hi = x_lo, x_hi  # the road-frame range the options turn in

        def capped(option: TurnOption, oroad: Road) -> int | None | str:
            """The iteration cap of ``option`` within the work left (``self._work``, shared
            by the calls of one ``plan``): the option's own for the first attempt (None:
            ``plan_turnaround``'s caps), a reason string when too little is left."""
            work = self._work
            if work is None:
                return option.iterations
            geo = construct(oroad, self.vehicle, margin_m=m, max_moves=2 * config.phase_limit)
            n = geo.n_moves if geo.reached_heading else None
            counts = list(option.phase_counts or phase_sequence(config, n, option.probes))
            if oroad.opposing_distance_m >= 2.0 * self.vehicle.min_turn_radius_m:
                counts.append(1)
            if not counts:
                return option.iterations  # nothing to solve: plan_turnaround says why
            cap = min(option.iterations or config.max_iterations, work // sum(counts))
            if cap < MIN_ALTERNATIVE_ITERATIONS:
                return (f"not solved: the alternatives' work budget ({ALTERNATIVES_WORK} "
                        f"iteration-phases) is spent")
            return cap

        def attempt(option: TurnOption) -> tuple[BehaviorPlan | None, RegionMiss | None]:
            """The plan of ``option`` (None when it fails, recorded in ``tried``) and where
            a plan feasible in the rectangle leaves the region."""
            nonlocal solve_s, fail, base
            blocker = _sweep_blocker(road, self.vehicle, option.start_x_m, boxes,
                                     (x_lo, x_hi)) if option.start_x_m else ""
            if not blocker and option.start_x_m > 0:
                blocker = self.lead_stop([self._straight_run(ego, option.start_x_m)], obstacles)
            if blocker:
                tried.append(f"{option.name}: {blocker}")
                return None, None
            oroad = option_road(road, option, boxes)
            key = (oroad, config, option.phase_counts, option.probes)
            res = self._memo.get(key)  # the same problem in an earlier pass: not solved again
            if res is None:
                cap = capped(option, oroad)
                if isinstance(cap, str):
                    tried.append(f"{option.name}: {cap}")
                    return None, None
                res = plan_turnaround(oroad, self.vehicle, config,
                                      phase_counts=option.phase_counts, iterations=cap,
                                      probes=option.probes)
                self._memo[key] = res
                self._work = ALTERNATIVES_WORK if self._work is None else self._work - sum(
                    a.iterations * a.n_phases for a in res.attempts)
                solve_s += res.solve_time_s
            if option.base:
                base = res
            self.last = res
            if not res.feasible or res.trajectory is None:
                why = res.reason or res.result.message
                tried.append(f"{option.name}: {why}")
                fail = fail or failed(BehaviorStatus.SOLVER_FAILED, f"turnaround: {why}")
                return None, None
            tr = res.trajectory
            tr = ManeuverTrajectory(tr.t_s, tr.x_m + option.start_x_m, tr.y_m, tr.yaw_rad,
                                    tr.v_mps, tr.steer_rad, tr.accel_mps2, tr.gear)
            if option.start_x_m:
                pre = straight_move(road, self.vehicle, option.start_x_m)
                tr = ManeuverTrajectory.concatenate([pre, tr.shifted(float(pre.t_s[-1]))])
            viol = check_feasibility(tr, self.vehicle, free_area)
            if viol:
                tried.append(f"{option.name}: {viol[0].message}")
                fail = fail or failed(BehaviorStatus.INFEASIBLE,
                                      f"turnaround: {viol[0].message}", trajectory=tr)
                return None, None
            out = None if region is None else footprint_outside(tr, frame, self.vehicle, region)
            if out is not None:
                tried.append(f"{option.name}: {out.describe()}")
                fail = fail or failed(BehaviorStatus.INFEASIBLE, f"turnaround: {out.describe()}",
                                      trajectory=tr)
                return None, out
            note = "" if option.name == "as requested" else f", {option.name}"
            if every:
                note += f", clear of static obstacle(s) {', '.join(a.name for a in every)}"
            tried.append(f"{option.name}: ok")
            return self._runs(tr, frame, res, note, solve_s), None

        queue = [TurnOption("as requested", 0.0, x_lo, x_hi, base=True)]
        stages = [] if quick else ["more", "shifts"]
        while queue or stages:
            if not queue:
                stage = stages.pop(0)
                if stage == "more" and (every or straight is not None) and base is not None \
                        and not base.feasible:
                    more = _more_moves(config, base)
                    if more:
                        queue = [TurnOption(f"more moves ({', '.join(map(str, more))})", 0.0,
                                            lo, hi, more, MORE_MOVES_ITERATIONS)]
                elif stage == "shifts" and boxes:
                    queue = shift_options(road, self.vehicle, config, lo, hi, boxes)
                continue
            option = queue.pop(0)
            name = option.name
            plan, out = attempt(option)
            if plan is not None:
                self.tried = tuple(tried)
                return plan
            if out is None or straight is not None:
                continue
            # the rectangle is straight, the road is not: the part of it that stays inside
            miss = (name, out)
            assert region is not None
            straight = straight_part(road, frame, self.vehicle, region, x_lo, x_hi, m)
            if straight.empty:
                tried.append(f"a shorter rectangle: {straight.describe(road)}")
                continue
            lo, hi = straight.x_min_m, straight.x_max_m
            rest = [o for o in (_within(q, lo, hi, self.vehicle, m) for q in queue) if o]
            part = f"x {lo:.1f}..{hi:.1f} m, the part of the road straight enough for it"
            short = [TurnOption(f"in a shorter rectangle ({part})", 0.0, lo, hi,
                                probes=False, base=True)] if straight.at_car else []
            s0 = None if quick else room_start(road, self.vehicle, config, lo, hi)
            if s0 is not None and abs(s0) > 1e-3:
                how = "earlier, backing up first" if s0 < 0 else "later, driving ahead first"
                short.append(TurnOption(f"turning {abs(s0):.1f} m {how}, in a shorter "
                                        f"rectangle ({part})", s0, lo, hi, probes=False))
            queue = short + ([] if quick else rest)
        self.tried = tuple(tried)
        if miss is not None:
            assert straight is not None
            names = ", ".join(a.name for a in every)
            return failed(BehaviorStatus.INFEASIBLE,
                          f"turnaround: the road is not wide or straight enough here for a turn "
                          f"inside the drivable region: {straight.describe(road)}; "
                          f"{miss[0]}: {miss[1].describe()}"
                          + (f"; static obstacle(s) {names} in the turn area" if every else "")
                          + f"; tried: {'; '.join(tried)}", solve_s)
        if not every:
            assert fail is not None
            return replace(fail, solve_time_s=solve_s)
        return self._blocked(road, every, tried, solve_s)

    def _blocked(self, road: Road, every: tuple[AreaBox, ...], tried: list[str],
                 solve_s: float) -> BehaviorPlan:
        """The failure with static obstacles: the obstacles that the turn planned without
        them would hit (all of them when it hits none), or the road's own reason."""
        free = plan_turnaround(Road(road.width_m, road.lanes_each_way, road.space_ahead_m,
                                    road.space_behind_m), self.vehicle, self.config)
        solve_s += free.solve_time_s
        if not free.feasible or free.trajectory is None:
            return failed(BehaviorStatus.SOLVER_FAILED,
                          f"turnaround: {free.reason or free.result.message} (even without the "
                          f"static obstacle(s) {', '.join(a.name for a in every)})", solve_s)
        hit = _hit_boxes(free.trajectory, self.vehicle, every) or every
        where = "; ".join(f"{a.name} at x {a.box.x_min_m:.1f}..{a.box.x_max_m:.1f} m, "
                          f"y {a.box.y_min_m:.1f}..{a.box.y_max_m:.1f} m" for a in hit)
        return failed(BehaviorStatus.INFEASIBLE,
                      f"turnaround blocked by static obstacle(s) {', '.join(a.name for a in hit)} "
                      f"in the turn area ({where}, road frame); tried: {'; '.join(tried)}", solve_s)

    def _runs(self, tr: ManeuverTrajectory, frame: RoadFrame, res: TurnaroundResult, note: str,
              solve_s: float) -> BehaviorPlan:
        """The drive runs of the road-frame trajectory ``tr``, one per move."""
        xm, ym = frame.to_map(np.asarray(tr.x_m), np.asarray(tr.y_m))
        kind = "u_turn" if res.kind is TurnaroundKind.U_TURN else "k_turn"
        runs: list[DriveRun] = []
        moves = split_moves(tr)
        for k, (i0, i1, gear) in enumerate(moves):
            path = move_path(xm[i0:i1 + 1], ym[i0:i1 + 1],
                             np.asarray(tr.yaw_rad[i0:i1 + 1]) + frame.yaw_rad,
                             np.asarray(tr.steer_rad[i0:i1 + 1]), gear,
                             self.vehicle.wheelbase_m)
            if path is None:
                continue
            g = Gear.DRIVE if gear > 0 else Gear.REVERSE
            cap = self.config.max_speed_mps if gear > 0 else self.vehicle.max_reverse_speed_mps
            v_move = np.abs(np.asarray(tr.v_mps[i0:i1 + 1]))
            cap = min(cap, float(np.max(v_move)) + 0.5)
            run = make_run(path, g, cap, self.lat_accel_mps2,
                           (Mark(0.0, "turnaround", f"{kind} move {k + 1}/{len(moves)}",
                                 path.length_m, "left"),))
            # no faster along the move than the OCP planned (plus PLAN_SPEED_MARGIN_MPS, at
            # least MIN_MOVE_CAP_MPS to set off): its steering turns at the car's rate limit
            # per second, so a car driving the path faster than planned reaches the full-lock
            # arc with the wheels still coming round (0.4 m outside it)
            seg = np.hypot(np.diff(xm[i0:i1 + 1]), np.diff(ym[i0:i1 + 1]))
            s_tr = np.concatenate([[0.0], np.cumsum(seg)])
            along = np.maximum(np.interp(run.path.s_m, s_tr, v_move) + PLAN_SPEED_MARGIN_MPS,
                               MIN_MOVE_CAP_MPS)
            runs.append(replace(run, v_cap_mps=np.minimum(run.v_cap_mps, along)))
        if not runs:
            return failed(BehaviorStatus.INVALID, "turnaround trajectory has no moves")
        return BehaviorPlan(BehaviorStatus.OK, tuple(runs), tr, solve_s,
                            f"{kind} in {len(runs)} move(s){note}", kind)
