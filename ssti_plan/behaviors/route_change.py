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

from rndf import WaypointId
from ssti_plan.cim import CimEgo, CimParams, CimWorld
from ssti_plan.cim.gap import GapCheck, check_gap
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.mlr import MultiLaneRoute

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
