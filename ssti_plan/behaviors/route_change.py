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


def _target_lane(mlr: MultiLaneRoute, ego: CimEgo, mark: Mark) -> int | None:
    """The MLR lane (in the ego's group) a route lane-change mark ``a.b.c->d.e.f`` goes into;
    None for a CIM change (its label names lanes, not waypoints) or a lane not beside."""
    parts = mark.label.split("->")
    if len(parts) != 2:
        return None
    try:
        to = WaypointId.parse(parts[1])
    except ValueError:
        return None
    return next((j for j in mlr.group(ego.lane) if mlr[j].lane == to.lane_id), None)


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
