"""Gap acceptance before the route's own lane changes (issue 15.4: "before every lane change").

The CIM checks the gap of the lane changes it orders (around an obstacle, to pass, back);
the route's lane changes (multi-lane roads, toward the next turn) are geometry in the drive
plan that Basic Mobility simply drives. Before one of them starts, the target lane's movers
are checked the same way (:func:`ssti_plan.cim.gap.check_gap`, ahead and behind, at constant
speed over the rest of the change from where the car is now): a change that would cut in
front of a faster car, or into a car alongside, is held: the car stops at the change's start
(or drives on to it) and goes when the gap opens. A change already under way is not held.
"""

from __future__ import annotations

from dataclasses import dataclass

from rndf import LaneId, WaypointId
from ssti_plan.cim import CimEgo, CimParams, CimWorld
from ssti_plan.cim.gap import GapCheck, check_gap
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import Exclusion

#: a route lane change is checked once it starts within this time at the current speed
#: plus the comfortable braking distance [s]
LOOKAHEAD_S = 4.0
#: and at least this far ahead [m]
LOOKAHEAD_MIN_M = 15.0
#: a change the car's rear axle is this far into is under way: not held [m]
STARTED_M = 0.5
#: a change under way is given up for a refused gap while the car's rear axle is at most
#: this far from the centreline of the lane it leaves (a 2 m wide car in a 3.66 m lane
#: still has its whole body in that lane at 0.8 m) [m]
ABORT_LATERAL_M = 0.6
#: the braking assumed when looking ahead for the route's next lane change [m/s^2]
GAP_HOLD_BRAKE_MPS2 = 2.5
#: a route lane change at the mission's start waits this long beyond the tracks'
#: confirmation age (the tracker's first scans) [s]
GAP_SETTLE_S = 0.5
#: a route lane change too near to be held is planned again at most this often [s]
GAP_DEFER_EVERY_S = 1.0
#: a route lane change planned again while the car moves (given up, or too near to be held)
#: starts no nearer than the stop at the hold's braking, plus this reaction time at the
#: car's speed [s], plus this margin [m]
REPLAN_REACTION_S = 1.0
REPLAN_MARGIN_M = 3.0


def change_after_m(v_mps: float, brake_mps2: float) -> float:
    """How far ahead of a car at ``v_mps`` a route lane change planned now may start so
    that its hold can still stop the car before it, braking at ``brake_mps2`` [m]."""
    v = abs(v_mps)
    return v * REPLAN_REACTION_S + v * v / (2.0 * brake_mps2) + REPLAN_MARGIN_M


def too_late_to_hold(hold: RouteChangeHold, v_mps: float, brake_mps2: float) -> bool:
    """The car at ``v_mps`` cannot stop before the held change's start braking at
    ``brake_mps2``: it would drive into the change it holds (a change from where a moving
    car stands, at the start of a mission or after a replan)."""
    v = abs(v_mps)
    return v > 0.5 and hold.stop_ahead_m < v * v / (2.0 * brake_mps2)


@dataclass(frozen=True)
class RouteChangeHold:
    """Hold before a route lane change: stop the rear axle ``stop_ahead_m`` [m] ahead (the
    change's start); ``mark``: the change; ``check``: the refused gap (None: the tracker has
    not run long enough to know what is there)."""

    @property
    def reason(self) -> str:
        return "waiting for the first tracks" if self.check is None else self.check.reason

    stop_ahead_m: float
    mark: Mark
    check: GapCheck | None  # None: the tracks are not settled yet


@dataclass(frozen=True)
class RouteChangeAbort:
    """Give up the route lane change ``mark`` under way: ``check`` refused its gap with the
    car ``lateral_m`` [m] from the centreline of the lane it leaves."""

    mark: Mark
    check: GapCheck
    lateral_m: float

    @property
    def reason(self) -> str:
        return (f"{self.check.reason} ({self.lateral_m:.2f} m into the change, still in the "
                "lane it leaves)")


def _lanes_of(mlr: MultiLaneRoute, ego: CimEgo, mark: Mark
              ) -> tuple[int | None, int | None] | None:
    """The MLR lanes (in the ego's group; None: not in it) a route lane-change mark
    ``a.b.c->d.e.f`` leaves and goes into; None for a CIM change (its label names lanes, not
    waypoints)."""
    parts = mark.label.split("->")
    if len(parts) != 2:
        return None
    try:
        frm, to = WaypointId.parse(parts[0]), WaypointId.parse(parts[1])
    except ValueError:
        return None
    group = mlr.group(ego.lane)
    a = next((j for j in group if mlr[j].lane == frm.lane_id), None)
    b = next((j for j in group if mlr[j].lane == to.lane_id), None)
    return a, b


def route_change_abort(run: DriveRun, s_ego_m: float, mlr: MultiLaneRoute, ego: CimEgo,
                       world: CimWorld, p: CimParams, x_m: float, y_m: float
                       ) -> RouteChangeAbort | None:
    """The route lane change under way on ``run`` (the car's rear axle at station
    ``s_ego_m``, at ``x_m, y_m``) to give up, or None: none under way, the car already
    further than ``ABORT_LATERAL_M`` from the lane it leaves, or the gap to the confirmed
    movers of the target lane still accepted over the rest of the change."""
    for mark in run.marks_of("lane_change"):
        if mark.end_s_m is None or not mark.s_m + STARTED_M < s_ego_m < mark.end_s_m:
            continue
        a, b = _lanes_of(mlr, ego, mark) or (None, None)
        if a is None or b is None:
            return None
        lateral = abs(mlr[a].polyline.project(x_m, y_m).lateral_m)
        if lateral > ABORT_LATERAL_M:
            return None
        v_check = max(abs(ego.v_mps), min(world.desired_speed_mps,
                                          p.lane_change_min_speed_mps), 0.5)
        movers = [o for o in world.in_lane(b)
                  if o.moving and abs(o.speed_mps) >= p.static_speed_mps]
        chk = check_gap(movers, mark.end_s_m - s_ego_m, v_check, p.front_m, p.rear_m,
                        p.merge_gap_m, p.max_cut_in_decel_mps2)
        return None if chk.accepted else RouteChangeAbort(mark, chk, lateral)
    return None


def _target_lane(mlr: MultiLaneRoute, ego: CimEgo, mark: Mark) -> int | None:
    """The MLR lane (in the ego's group) a route lane-change mark ``a.b.c->d.e.f`` goes into;
    None for a CIM change (its label names lanes, not waypoints) or a lane not beside."""
    lanes = _lanes_of(mlr, ego, mark)
    return None if lanes is None else lanes[1]


def route_change_hold(run: DriveRun, s_ego_m: float, mlr: MultiLaneRoute, ego: CimEgo,
                      world: CimWorld, p: CimParams, brake_mps2: float,
                      settled: bool = True) -> RouteChangeHold | None:
    """The hold before the next route lane change on ``run`` ahead of the car (rear axle at
    station ``s_ego_m``), or None when there is none near, it is under way, or its gap is
    accepted. ``settled``: the tracker has run for the tracks' confirmation age (at the
    mission's start a change is held until then: nothing is known yet). Unconfirmed tracks
    in the target lane count as movers (a young track may be a car coming)."""
    v = abs(ego.v_mps)
    horizon = max(LOOKAHEAD_MIN_M, v * LOOKAHEAD_S + v * v / (2.0 * brake_mps2))
    for mark in run.marks_of("lane_change"):
        if mark.end_s_m is None or mark.end_s_m <= s_ego_m:
            continue
        if mark.s_m > s_ego_m + horizon:
            return None
        if s_ego_m > mark.s_m + STARTED_M:
            return None  # under way
        lane = _target_lane(mlr, ego, mark)
        if lane is None:
            return None
        if not settled:
            return RouteChangeHold(max(mark.s_m - s_ego_m, 0.0), mark, None)
        v_check = max(v, min(world.desired_speed_mps, p.lane_change_min_speed_mps), 0.5)
        seen = list(world.in_lane(lane)) + [o for o in world.unconfirmed if o.lane == lane]
        movers = [o for o in seen if o.moving and abs(o.speed_mps) >= p.static_speed_mps]
        chk = check_gap(movers, mark.end_s_m - s_ego_m, v_check, p.front_m, p.rear_m,
                        p.merge_gap_m, p.max_cut_in_decel_mps2)
        if chk.accepted:
            return None
        return RouteChangeHold(max(mark.s_m - s_ego_m, 0.0), mark, chk)
    return None


@dataclass(frozen=True)
class GateReplan:
    """Plan the rest of the mission again from the car's pose, its first lane change at
    least ``change_after_m`` [m] ahead: ``abort`` gave up the change under way, or (None)
    the change held starts nearer than the car can stop; ``why`` for the ``replan`` event."""

    why: str
    change_after_m: float
    abort: RouteChangeAbort | None = None


@dataclass(frozen=True)
class GateHold:
    """Hold before the change: ``hold``; ``new``: the hold begins this tick (a ``gap_wait``
    event)."""

    hold: RouteChangeHold
    new: bool


def _excluded_on(lane: LaneId, ex: Exclusion) -> bool:
    return (any(w.lane_id == lane for w in ex.waypoints)
            or any(st.first.lane_id == lane for st in ex.stretches)
            or any(a.lane_id == lane for a, _ in ex.edges))


class RouteChangeGate:
    """The Navigator's gate before the route's own lane changes, tick by tick: give up a
    change under way whose gap is refused (:func:`route_change_abort`), plan again a held
    change that starts nearer than the car can stop (:func:`too_late_to_hold`: the change
    then starts :func:`change_after_m` ahead, not along a lane with excluded points, where a
    blockage stands), else hold before it (:func:`route_change_hold`). It keeps what the
    ticks share: when the first tick ran (the tracks settle), the change held, the last
    replan for a change too near."""

    def __init__(self, min_track_age_s: float) -> None:
        self.min_track_age_s = min_track_age_s
        self.held: str | None = None        # the label of the change held
        self.t_first: float | None = None   # the first tick that checked a route change
        self.deferred_at: float | None = None  # the last replan of a change too near

    def reset(self) -> None:
        """Not in route mode this tick: no change is held."""
        self.held = None

    def step(self, run: DriveRun, s_run_m: float, mlr: MultiLaneRoute, ego: CimEgo,
             world: CimWorld, p: CimParams, t_s: float, x_m: float, y_m: float,
             exclusion: Exclusion) -> GateReplan | GateHold | None:
        """This tick's verdict for the car (rear axle at station ``s_run_m`` of ``run``, at
        ``x_m, y_m``, time ``t_s``): a replan, a hold, or None (drive on)."""
        after = 0.0 if _excluded_on(mlr[ego.lane].lane, exclusion) \
            else change_after_m(ego.v_mps, GAP_HOLD_BRAKE_MPS2)
        abort = route_change_abort(run, s_run_m, mlr, ego, world, p, x_m, y_m)
        if abort is not None:
            return GateReplan(f"lane change {abort.mark.label} given up: {abort.reason}",
                              after, abort)
        if self.t_first is None:
            self.t_first = t_s
        settled = t_s - self.t_first >= self.min_track_age_s + GAP_SETTLE_S
        hold = route_change_hold(run, s_run_m, mlr, ego, world, p, GAP_HOLD_BRAKE_MPS2,
                                 settled)
        if hold is None:
            self.held = None
            return None
        if after > 0.0 and too_late_to_hold(hold, ego.v_mps, GAP_HOLD_BRAKE_MPS2) and (
                self.deferred_at is None or t_s - self.deferred_at >= GAP_DEFER_EVERY_S):
            # the change starts where the moving car is: planned again to start where the
            # hold can still stop the car (external CommonRoad seed 1: the mission's change
            # began at the start waypoint at 8 m/s, was never held and merged into the car
            # alongside)
            self.deferred_at = t_s
            return GateReplan(
                f"lane change {hold.mark.label} ({hold.reason}) cannot be held at "
                f"{abs(ego.v_mps):.1f} m/s, {hold.stop_ahead_m:.1f} m ahead: it starts "
                f"{after:.0f} m ahead", after)
        new = self.held != hold.mark.label
        self.held = hold.mark.label
        return GateHold(hold, new)
