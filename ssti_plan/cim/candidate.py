"""The lanes the ego could use to get around an obstacle (decisions 2 and 4): every other
same-direction lane (the adjacent ones, and the lanes beyond when both are blocked) evaluated
as a :class:`Candidate` - the lanes crossed, the change's gap, the target lane over the
manoeuvre (statics, and movers over a pass), the change before the obstacle, the room to come
back before the exit - with the reason it is refused ("" when usable)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ssti_plan.cim.gap import lane_change_gap
from ssti_plan.cim.lanes import lane_room_m, room_to_exit, station_on
from ssti_plan.cim.objects import _first_in
from ssti_plan.cim.params import DEFAULT_PARAMS, CimParams
from ssti_plan.cim.types import CimEgo, CimWorld, PassPlan, SeenObject, Side
from ssti_plan.mlr import MultiLaneRoute

# ---- gap acceptance (issue 15.4) ---------------------------------------------------------------
#: the reason prefix of a lane refused only for its gap (a mover in it): waited for, not a block
GAP = "gap: "
#: the reason prefix of a lane refused only for the room to come back before the exit
NO_ROOM = "not enough room: "


@dataclass(frozen=True)
class Candidate:
    """A lane the ego could use to get around an obstacle (decisions 2 and 4).

    lane: MLR index; side / count: the change from the ego lane; room_m: free distance along
    it before the exit (or its end) [m]; need_m: distance the manoeuvre needs [m];
    cost_m: distance to the exit including the lane changes [m]; reason: why it was
    rejected ("" when usable: free, the change fits before the obstacle, room to come back);
    pass_plan: the pass's numbers for a mover (decision 4); return_speed_mps: for a
    stationary obstacle whose change back fits before the exit only when driven slowly, the
    speed of that slow return (None: at speed) [m/s].
    """

    lane: int
    side: Side
    count: int
    room_m: float
    need_m: float
    cost_m: float
    reason: str
    pass_plan: PassPlan | None = None
    return_speed_mps: float | None = None

    @property
    def usable(self) -> bool:
        return not self.reason


def candidates(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, blocker: SeenObject,
               params: CimParams = DEFAULT_PARAMS, passing: bool = False) -> list[Candidate]:
    """Every other same-direction lane, evaluated for getting around ``blocker`` (the
    adjacent ones first; lanes further away only when both adjacent lanes are blocked)."""
    same = mlr.same_direction(ego.lane)
    me = same.index(ego.lane)
    adjacent = [j for j in same if abs(same.index(j) - me) == 1]
    out = [_candidate(mlr, ego, world, blocker, j, params, passing=passing) for j in adjacent]
    if all(c.reason.startswith("blocked") for c in out):
        far = [j for j in same if abs(same.index(j) - me) > 1]
        out += [_candidate(mlr, ego, world, blocker, j, params, passing=passing) for j in far]
    return out


def _candidate(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, blocker: SeenObject, lane: int,
               p: CimParams, passing: bool = False, toward_exit: bool = False) -> Candidate:
    same = mlr.same_direction(ego.lane)
    k = same.index(lane) - same.index(ego.lane)
    side: Side = "right" if k > 0 else "left"
    count = abs(k)
    v_pass = max(world.desired_speed_mps, abs(ego.v_mps))
    lc = p.lane_change_m(v_pass)
    lc_min = p.min_lane_change_m
    s_c = station_on(mlr, ego.lane, ego.s_m, lane)
    room = lane_room_m(mlr, lane, s_c)
    back = mlr.lane_changes_to_exit(lane).count
    gap = blocker.s_back_m - p.front_m
    plan: PassPlan | None = None
    v_return: float | None = None
    exit_margin = p.exit_margin_m
    if toward_exit:
        need = count * lc
    elif passing:
        dv = v_pass - blocker.speed_mps
        rel = blocker.s_front_m + p.rear_m + p.return_gap_m
        t_pass = rel / dv if dv > 0 else math.inf
        need = v_pass * t_pass + back * lc
        plan = PassPlan(blocker.id, blocker.speed_mps, v_pass, t_pass, need, room)
    else:
        need = blocker.s_front_m + p.rear_m + p.return_gap_m + back * lc
        if back and need > room - exit_margin:
            slow = slow_return(blocker, back, room, v_pass, p)
            if slow is not None:
                need, v_return = slow
                exit_margin = p.slow_exit_margin_m
    cost = room_to_exit(mlr, lane, s_c) + (count + back) * lc
    reason = ""
    # the lanes crossed on the way (a multi-lane change crosses them before the obstacle)
    i0 = same.index(ego.lane)
    crossed = [same[i0 + (j if k > 0 else -j)] for j in range(1, count)]
    for j, mid in enumerate(crossed, start=1):
        hit = _first_in(world.in_lane(mid), -p.rear_m - p.back_clear_m, p.front_m + j * lc)
        if hit is not None:
            reason = (f"{GAP}lane {mlr[mid].lane} on the way has the mover {hit.id}"
                      if _driving(hit, p) and not passing
                      else f"blocked: lane {mlr[mid].lane} on the way has {hit.id}")
            break
    if not reason and mlr[lane].lane in world.unplannable:
        reason = f"blocked: no lane change into {mlr[lane].lane} could be planned from here"
    if not reason:  # the change itself: gap acceptance against the lane's movers
        verdict = lane_change_gap(ego, world, lane, p, count)
        if not verdict.accepted:
            reason = f"{GAP}{verdict.reason}"
    if not reason:  # the lane over the manoeuvre: statics, and movers over a pass
        hit = _lane_conflict(world.in_lane(lane), need if passing else
                             max(need, blocker.s_front_m + p.return_gap_m), v_pass, p,
                             need / v_pass if plan else None)
        if hit is not None:
            # (a car driving in the lane beside the obstacle is no blockage of that lane: it
            # goes by, and the change waits for it; counted as one, every lane read blocked
            # and the car backed up 6-13 m for a car going past, external CommonRoad seeds)
            reason = f"{GAP}the mover {hit.id} is in the way" \
                if _driving(hit, p) and not passing else f"blocked by {hit.id}"
    if not reason and count * lc_min > gap - p.obstacle_margin_m and not passing:
        reason = (f"too close: {count} change(s) need {count * lc_min:.1f} m, "
                  f"{gap - p.obstacle_margin_m:.1f} m left")
    if not reason and not math.isfinite(need):
        reason = "not faster than the mover"
    if not reason and need > room - exit_margin:
        reason = f"{NO_ROOM}need {need:.1f} m, {room - exit_margin:.1f} m before the exit"
    return Candidate(lane, side, count, room, need, cost, reason, plan, v_return)


def slow_return(blocker: SeenObject, back: int, room_m: float, v_max_mps: float,
                p: CimParams) -> tuple[float, float] | None:
    """The slow return past the stationary ``blocker`` (see :class:`CimParams`,
    ``static_return_gap_m``): ``(need_m, speed_mps)``, the distance it needs from the ego's
    rear axle and the highest speed (at most ``v_max_mps``, at least ``slow_return_min_mps``,
    0.1 m/s steps down) whose ``back`` lane changes fit between the rear bumper
    ``static_return_gap_m`` past the obstacle and ``slow_exit_margin_m`` before the exit
    ``room_m`` ahead, plus the distance driven while the wheels swing from one lock to the
    other (the change ends counter-steering, the turn at the exit begins at once: at 3.4 m/s
    and 2 m before a right turn the steering saturated for 2 s and the car ran 0.6 m off the
    road, DARPA sample 1.2.4 -> 3.1.1); None when even the slowest does not fit."""
    past = blocker.s_front_m + p.rear_m + p.static_return_gap_m
    free = room_m - p.slow_exit_margin_m - past
    swing_s = 2.0 * math.atan(p.wheelbase_m / p.min_turn_radius_m) / p.max_steer_rate_radps

    def fits(v: float) -> bool:
        return back * p.lane_change_m(v) + v * swing_s <= free

    lo, hi = p.slow_return_min_mps, max(v_max_mps, p.slow_return_min_mps)
    if not fits(lo):
        return None
    if not fits(hi):
        for _ in range(30):  # the change's length grows with the speed: bisect
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
        hi = max(math.floor(lo * 10.0) / 10.0, p.slow_return_min_mps)
    return past + back * p.lane_change_m(hi) + hi * swing_s, hi


def _driving(o: SeenObject, p: CimParams) -> bool:
    """A mover going the lane's way (not a stationary object, not one coming towards the
    car)."""
    return o.moving and o.speed_mps >= p.static_speed_mps


def _lane_conflict(objs: tuple[SeenObject, ...], reach_m: float, v_mps: float, p: CimParams,
                   horizon_s: float | None) -> SeenObject | None:
    """The first object in a target lane that is in the way: a static one overlapping
    [behind the rear bumper - back_clear, reach + front], or a mover whose constant-speed
    position meets the ego's (driving at ``v_mps`` from now) within the pass horizon."""
    lo = -p.rear_m - p.back_clear_m
    hi = reach_m + p.front_m
    for o in sorted(objs, key=lambda o: o.s_back_m):
        if not o.moving or abs(o.speed_mps) < p.static_speed_mps:
            if o.s_front_m > lo and o.s_back_m < hi:
                return o
            continue
        if o.s_front_m > lo and o.s_back_m < p.front_m + p.back_clear_m:
            return o  # alongside or close behind
        t_end = horizon_s if horizon_s is not None and math.isfinite(horizon_s) else \
            reach_m / max(v_mps, 0.1)
        n = max(int(math.ceil(t_end / p.pass_horizon_step_s)), 1)
        for i in range(n + 1):
            t = i * t_end / n
            e_lo, e_hi = v_mps * t - p.rear_m - 1.0, v_mps * t + p.front_m + 1.0
            if o.s_back_m + o.speed_mps * t < e_hi and o.s_front_m + o.speed_mps * t > e_lo:
                return o
    return None
