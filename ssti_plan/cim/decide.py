"""The CIM's decision: a pure function of (MLR, ego, tracked objects per MLR lane, state).

The decisions of the paper, in the order they are tried each deliberative tick:

1. an obstacle ahead in the current lane while the current lane is not the one the route
   exits from: change toward the exit lane now (earlier than the route would have);
2. a stationary obstacle (in the exit lane, or decision 1 impossible): look at the
   same-direction lanes (the adjacent ones and, when both are blocked, all of them: a
   multi-lane change around it); keep the lanes that are free, where the change fits before
   the obstacle and where there is room to pass it and change back before the exit; pick the
   one with the shortest distance to the exit including the lane changes (ties: the left
   lane, then the one crossing fewer lanes); none: the road is blocked (6);
3. a mover at least as fast as the desired speed: carry on;
4. a slower mover: pass when, with the mover at constant speed, the ego gets back in front
   of it (``return_gap_m``) and then to the exit lane before the exit on a free lane (the
   checks of 2), else follow it with ACC;
5. mid-pass the mover sped up and there is no room any more: abort, slow below its speed and
   pull back into the home lane behind it once it is ``merge_gap_m`` ahead;
6. every same-direction lane blocked: stop, back up once if the space behind is free (to see
   all lanes and gain room), re-check (a lane found open: change into it); still blocked:
   wait while an approaching mover in an opposing lane would reach the turn area within
   ``approach_clear_s`` or a mover stands in it (a static object there is the turnaround
   planner's obstacle), then a U-turn into the furthest opposing lane when it is >= 2 R_min
   away, else a multi-point turn; during it, hold at a cusp for a mover that would reach
   the turn area before the remaining moves are done;
7. after the turnaround: request a route to the same destination excluding the blocked
   points (the caller builds a new MLR and resets the state).

Every lane change is gap-checked first (:mod:`ssti_plan.cim.gap`): a lane refused only for
its gap is waited for (follow, signal, re-check every tick), not treated as blocked.

The function never mutates anything: the next state is part of the returned
:class:`~ssti_plan.cim.types.Decision`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ssti_plan.cim import machine
from ssti_plan.cim.gap import lane_change_gap, wait_for_gap
from ssti_plan.cim.lanes import (
    home_entry,
    lane_behind_m,
    lane_room_m,
    reroute_request,
    room_to_exit,
    same_lane,
    side_of,
    station_on,
    turn_signal,
)
from ssti_plan.cim.params import DEFAULT_PARAMS, CimParams
from ssti_plan.cim.turn import turnaround_progress
from ssti_plan.cim.types import (
    BackupOrder,
    CimEgo,
    CimMode,
    CimState,
    CimWorld,
    Decision,
    LaneChangeOrder,
    PassPlan,
    SeenObject,
    Side,
    TurnaroundRequest,
)
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.mlr import MultiLaneRoute


@dataclass(frozen=True)
class Candidate:
    """A lane the ego could use to get around an obstacle (decisions 2 and 4).

    lane: MLR index; side / count: the change from the ego lane; room_m: free distance along
    it before the exit (or its end) [m]; need_m: distance the manoeuvre needs [m];
    cost_m: distance to the exit including the lane changes [m]; reason: why it was
    rejected ("" when usable: free, the change fits before the obstacle, room to come back);
    pass_plan: the pass's numbers for a mover (decision 4).
    """

    lane: int
    side: Side
    count: int
    room_m: float
    need_m: float
    cost_m: float
    reason: str
    pass_plan: PassPlan | None = None

    @property
    def usable(self) -> bool:
        return not self.reason


def decide(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, current: CimState,
           params: CimParams = DEFAULT_PARAMS) -> Decision:
    """The next behaviour and why (see the module docstring). The change of mode is one of
    the state machine's (:mod:`ssti_plan.cim.machine`), checked in strict mode."""
    d = _decide(mlr, ego, world, current, params)
    machine.check(current.mode, d.state.mode, d.reason)
    return d


def _decide(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, current: CimState,
            params: CimParams) -> Decision:
    p = params
    ml = mlr[ego.lane]
    if ml.role == "opposing" or ml.lane is None:
        if current.mode is CimMode.TURNAROUND:
            return turnaround_progress(mlr, ego, world, current, params)
        if current.mode is CimMode.REROUTE:
            # the request again: a reroute that failed is retried (and ends as unreachable
            # after the Navigator's max_reroute_failures), never waited for
            return Decision(BehaviorKind.STOP, "waiting for the new route", current,
                            reroute=reroute_request(mlr, current))
        where = "a zone" if ml.lane is None else "an opposing lane"
        return Decision(BehaviorKind.DRIVE_LANE, f"in {where}: route following only",
                        CimState(since_s=ego.t_s))
    st = current
    if st.mode is CimMode.BACK_UP:
        if not world.maneuver_done and ego.t_s - st.since_s < p.maneuver_timeout_s:
            return Decision(BehaviorKind.BACK_UP, "backing up", st)
        st = CimState(backed_up=True, since_s=ego.t_s, blocked_lane=st.blocked_lane,
                      blocked_s_m=st.blocked_s_m, blocked_since_s=st.blocked_since_s)
    if st.mode is CimMode.TURNAROUND:
        return turnaround_progress(mlr, ego, world, st, p)
    if st.mode is CimMode.REROUTE:
        return Decision(BehaviorKind.STOP, "waiting for the new route", st,
                        reroute=reroute_request(mlr, st))
    if st.mode is CimMode.RETURN and st.target_lane is not None \
            and world.stalled_id is not None:
        # standing mid-change behind a stationary object for stopped_lead_timeout_s (it was
        # not seen when the change began: a box the tracker split): the change is given up
        # and the road evaluated afresh from the lane the car is in (a way out, not a wait)
        st = CimState(since_s=ego.t_s, backed_up=st.backed_up)
    if st.mode is CimMode.RETURN and st.target_lane is not None:
        if not same_lane(mlr, ego.lane, st.target_lane):
            home = home_entry(mlr, ego, st.target_lane)
            if home is not None and not world.changing:
                # not being driven yet (its plan failed, or it waits): re-check the gap
                wait = wait_for_gap(mlr, ego, world, home, st, p)
                if wait is not None:
                    return wait
            return _change(mlr, ego, st.target_lane, st, "changing back into the home lane",
                           BehaviorKind.CHANGE_LANE, p)
        st = CimState(since_s=ego.t_s)
    if st.mode in (CimMode.AVOID, CimMode.PASS) and st.target_lane is not None \
            and mlr[st.target_lane].lane in world.unplannable \
            and not same_lane(mlr, ego.lane, st.target_lane):
        # the change into it cannot be planned from here: evaluate afresh (it is blocked)
        st = CimState(backed_up=st.backed_up, since_s=ego.t_s)
    if st.mode is CimMode.PASS:
        return _passing(mlr, ego, world, st, p)
    if st.mode is CimMode.ABORT:
        return _aborting(mlr, ego, world, st, p)
    if st.mode is CimMode.AVOID:
        d = _avoiding(mlr, ego, world, st, p)
        if d is not None:
            return d
        st = CimState(since_s=ego.t_s)
    return _evaluate(mlr, ego, world, st, p)


# ---- the general evaluation (decisions 1-4, 6) ------------------------------------------------
def _evaluate(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
              p: CimParams) -> Decision:
    entry = _entry_blocked(mlr, ego, world, st, p)
    if entry is not None:
        return entry
    if st.entry_wait_since_s is not None:
        # the road after the exit looks clear: the wait ends once it has for ENTRY_CLEAR_S
        # (a barrier whose track flickered to moving for a tick restarted the wait at every
        # flicker, and it never reached entry_wait_s: UCFE 60.1, campaign seeds 3073, 3082)
        clear = ego.t_s if st.entry_clear_since_s is None else st.entry_clear_since_s
        if ego.t_s - clear >= ENTRY_CLEAR_S:
            st = replace(st, entry_wait_since_s=None, entry_clear_since_s=None)
        else:
            st = replace(st, entry_clear_since_s=clear)
    blocker = _nearest_ahead(world.in_lane(ego.lane), p)
    if blocker is None and world.stalled_id is not None and world.stalled_gap_m is not None:
        # the car has stood behind it for stopped_lead_timeout_s, but it lies on no lane of
        # the MLR (past where the route leaves the road, in the turn into a zone: UCFE 1.1.4
        # -> 61.0.8 runs through a car parked after 1.1.4, campaign seed 3047): it is in the
        # way all the same, on the lane the car is in
        s_back = p.front_m + world.stalled_gap_m
        blocker = SeenObject(world.stalled_id, ego.lane, s_back, s_back + 1.0, 0.0, False)
    keep = replace(st, mode=CimMode.ROUTE) if st.mode in (CimMode.FOLLOW, CimMode.WAIT) else st
    if blocker is None:
        return Decision(BehaviorKind.DRIVE_LANE, "lane ahead clear",
                        replace(keep, blocked_since_s=None, gap_since_s=None))
    desired = world.desired_speed_mps
    # a mover coming the wrong way in our lane is gone around like a stationary obstacle; a
    # lead the ego has stood behind for longer than stopped_lead_timeout_s is a blockage
    static = (not blocker.moving or blocker.speed_mps < p.static_speed_mps
              or blocker.id == world.stalled_id)
    if not static and blocker.speed_mps >= desired - p.faster_margin_mps:
        return Decision(BehaviorKind.DRIVE_LANE,
                        f"mover {blocker.id} ahead at {blocker.speed_mps:.1f} m/s is not slower "
                        f"than the desired {desired:.1f} m/s: carry on", keep, lead_id=blocker.id)
    need = mlr.lane_changes_to_exit(ego.lane)
    if need.count > 0 and need.side is not None:
        nb = mlr[ego.lane].left if need.side == "left" else mlr[ego.lane].right
        if nb is not None:
            cand = _candidate(mlr, ego, world, blocker, nb, p, toward_exit=True)
            if cand.usable:
                return _change(mlr, ego, nb, CimState(CimMode.RETURN, target_lane=nb,
                                                      obstacle_id=blocker.id, since_s=ego.t_s),
                               f"obstacle {blocker.id} ahead and lane {mlr[ego.lane].lane} is not "
                               "the exit lane: change toward the exit lane early",
                               BehaviorKind.CHANGE_LANE, p)
    cands = candidates(mlr, ego, world, blocker, p, passing=not static)
    usable = [c for c in cands if c.usable]
    if usable:
        best = min(usable, key=lambda c: (round(c.cost_m, 6), c.side != "left", c.count))
        if static:
            nxt = CimState(CimMode.AVOID, home_lane=ego.lane, target_lane=best.lane,
                           obstacle_id=blocker.id, backed_up=st.backed_up, since_s=ego.t_s)
            why = (f"stationary obstacle {blocker.id} {blocker.s_back_m - p.front_m:.1f} m "
                   f"ahead: lane {mlr[best.lane].lane} free with room "
                   f"({best.need_m:.0f} of {best.room_m:.0f} m)")
            if st.backed_up:
                why += " (found after backing up)"
            return _change(mlr, ego, best.lane, nxt, why, BehaviorKind.CHANGE_LANE, p)
        nxt = CimState(CimMode.PASS, home_lane=ego.lane, target_lane=best.lane,
                       obstacle_id=blocker.id, since_s=ego.t_s)
        d = _change(mlr, ego, best.lane, nxt,
                    f"slower mover {blocker.id} at {blocker.speed_mps:.1f} m/s: pass on lane "
                    f"{mlr[best.lane].lane} ({best.need_m:.0f} of {best.room_m:.0f} m)",
                    BehaviorKind.PASS, p)
        return replace(d, pass_plan=best.pass_plan)
    why = "; ".join(f"{mlr[c.lane].lane}: {c.reason}" for c in cands) or "no other lane"
    # a lane that is only refused for its gap (a mover in it): stay behind the obstacle in this
    # lane, signal, re-check every tick (a static one: for at most blocked_timeout_s, then
    # decision 6)
    gap_lane = next((c for c in cands if c.reason.startswith(GAP)), None)
    gap_since = ego.t_s if st.gap_since_s is None else st.gap_since_s
    if gap_lane is None:
        gap_since = None
    signal = TurnSignal.OFF if gap_lane is None else turn_signal(gap_lane.side)
    if not static:
        return Decision(BehaviorKind.FOLLOW,
                        f"slower mover {blocker.id} at {blocker.speed_mps:.1f} m/s, no room to "
                        f"pass ({why}): follow it", replace(keep, mode=CimMode.FOLLOW,
                                                            obstacle_id=blocker.id,
                                                            gap_since_s=gap_since),
                        lead_id=blocker.id, signal=signal)
    if gap_since is not None and ego.t_s - gap_since <= p.blocked_timeout_s:
        return Decision(BehaviorKind.FOLLOW,
                        f"stationary obstacle {blocker.id} ahead, waiting for a gap ({why}): "
                        "stay behind it", replace(keep, mode=CimMode.FOLLOW,
                                                  obstacle_id=blocker.id, gap_since_s=gap_since),
                        lead_id=blocker.id, signal=signal)
    detour = _detour(mlr, ego, blocker, cands, p)
    if detour is not None:
        return _change(mlr, ego, detour.lane, CimState(
            CimMode.AVOID, home_lane=ego.lane, target_lane=detour.lane, obstacle_id=blocker.id,
            backed_up=st.backed_up, since_s=ego.t_s, blocked_lane=ego.lane,
            blocked_s_m=ego.s_m + blocker.s_back_m, blocked_lanes=(ego.lane,), detour=True),
            f"stationary obstacle {blocker.id} ahead ({why}): detour on lane "
            f"{mlr[detour.lane].lane}, which goes on past the exit, then a new route from there",
            BehaviorKind.CHANGE_LANE, p)
    return _blocked(mlr, ego, world, replace(st, gap_since_s=None), blocker, cands, p)


def _detour(mlr: MultiLaneRoute, ego: CimEgo, blocker: SeenObject, cands: list[Candidate],
            p: CimParams) -> Candidate | None:
    """A lane refused for a stationary obstacle only because the car could not come back
    before the exit, while the lane itself goes on far enough to get past the obstacle (its
    own end, not the route's exit): the nearest such lane (None: none). Driving past and
    asking for a route from there beats standing behind the obstacle: with no opposing lane
    to turn into, the reroute from behind it found none (the lane point ahead of the car was
    the excluded one), although the lane beside led on (DARPA sample 1.2 -> 3.1 blocked 17 m
    before the exit, surprise seed 9015). Only where there is no opposing lane to turn into:
    elsewhere the turnaround and the route from behind the blockage stay the way on (the
    detour lane may lead nowhere, and the car cannot turn back once past)."""
    if mlr.opposing_lanes(ego.lane, ego.s_m).furthest is not None:
        return None
    best: Candidate | None = None
    for c in cands:
        if not c.reason.startswith(NO_ROOM) or c.count != 1:
            continue
        ml = mlr[c.lane]
        s_c = station_on(mlr, ego.lane, ego.s_m, c.lane)
        lane_left = ml.polyline.length_m - s_c if ml.heading_sign > 0 else s_c
        past = blocker.s_front_m + p.rear_m + p.return_gap_m + p.exit_margin_m
        if lane_left >= past and (best is None or c.cost_m < best.cost_m):
            best = c
    return best


#: a car standing further than this behind a blockage drives up to it before deciding that
#: it cannot turn around (the opposing lane may only begin nearer the blockage) [m]
APPROACH_GAP_M = 8.0

#: the wait before an exit for the blocked road after it ends when the road has looked
#: clear this long [s]
ENTRY_CLEAR_S = 2.0

#: a static object this close after the entry of the road the route turns into blocks the
#: turn: the car would stop in the intersection behind it [m]
ENTRY_BLOCK_M = 20.0


def _entry_blocked(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
                   p: CimParams) -> Decision | None:
    """Decision 6 before the exit: when every same-direction lane of the road the route turns
    into has a stationary object within ``ENTRY_BLOCK_M`` of its entry, stop before the exit
    (``exit_margin_m`` short of it) and, at rest, ask for a route that avoids the blocked
    points, instead of turning in and being stranded in the intersection. None: the entry is
    open (or the exit is still far: more than the stopping distance and 40 m)."""
    if not world.next_entry:
        return None
    to_exit = mlr.remaining_distance_m(ego.lane, ego.s_m)
    v = abs(ego.v_mps)
    if to_exit > max(40.0, v * v / (2.0 * 1.5) + 15.0):
        return None
    blocking: dict[int, SeenObject] = {}
    lanes = {o.lane for o in world.next_entry}
    for j in lanes:
        for o in world.next_entry:
            if o.lane == j and not o.moving and o.s_back_m <= ENTRY_BLOCK_M \
                    and (j not in blocking or o.s_back_m < blocking[j].s_back_m):
                blocking[j] = o
    same = mlr.same_direction(next(iter(lanes)))
    # (a free lane beside the blocked one: turn in; the CIM changes lanes there. Known gap:
    # when the barrier is too close to the entry for that change, the car is stuck in front
    # of it: the route cannot ask to enter the free lane directly)
    if not same or any(j not in blocking for j in same):
        return None
    first = min(blocking.values(), key=lambda o: o.s_back_m)
    ml = mlr[first.lane]
    at = ml.s_start_m + ml.heading_sign * max(first.s_back_m, 0.0)
    why = (f"the road after the exit ({', '.join(str(mlr[j].lane) for j in same)}) is "
           f"blocked at {first.id}, {max(first.s_back_m, 0.0):.1f} m after its entry")
    base = replace(st, mode=CimMode.ROUTE, blocked_lane=first.lane, blocked_s_m=at,
                   blocked_lanes=tuple(sorted(blocking)),
                   blocked_since_s=ego.t_s if st.blocked_since_s is None
                   else st.blocked_since_s)
    stop_ahead = max(to_exit - p.front_m - p.exit_margin_m, 0.0)
    if v > p.stopped_mps:
        return Decision(BehaviorKind.STOP, f"{why}: stop before the exit", base,
                        stop_ahead_m=stop_ahead, speed_cap_mps=None)
    since = ego.t_s if st.entry_wait_since_s is None else st.entry_wait_since_s
    if ego.t_s - since < p.entry_wait_s:
        # at rest before the exit: a stopped car may go again; wait a while, then reroute
        return Decision(BehaviorKind.STOP, f"{why}: wait for it to clear "
                        f"({ego.t_s - since:.0f} of {p.entry_wait_s:.0f} s)",
                        replace(base, entry_wait_since_s=since, entry_clear_since_s=None),
                        stop_ahead_m=stop_ahead, speed_cap_mps=None)
    return _reroute_now(mlr, base, ego, f"{why}: turning in would strand the car "
                        f"(it did not clear in {p.entry_wait_s:.0f} s)")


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
    cost = room_to_exit(mlr, lane, s_c) + (count + back) * lc
    reason = ""
    # the lanes crossed on the way (a multi-lane change crosses them before the obstacle)
    i0 = same.index(ego.lane)
    crossed = [same[i0 + (j if k > 0 else -j)] for j in range(1, count)]
    for j, mid in enumerate(crossed, start=1):
        hit = _first_in(world.in_lane(mid), -p.rear_m - p.back_clear_m, p.front_m + j * lc)
        if hit is not None:
            reason = f"blocked: lane {mlr[mid].lane} on the way has {hit.id}"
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
            reason = f"blocked by {hit.id}"
    if not reason and count * lc_min > gap - p.obstacle_margin_m and not passing:
        reason = (f"too close: {count} change(s) need {count * lc_min:.1f} m, "
                  f"{gap - p.obstacle_margin_m:.1f} m left")
    if not reason and not math.isfinite(need):
        reason = "not faster than the mover"
    if not reason and need > room - p.exit_margin_m:
        reason = f"{NO_ROOM}need {need:.1f} m, {room - p.exit_margin_m:.1f} m before the exit"
    return Candidate(lane, side, count, room, need, cost, reason, plan)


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


# ---- manoeuvres in progress -------------------------------------------------------------------
def _avoiding(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
              p: CimParams) -> Decision | None:
    """Decisions 1/2 in progress: change into the target lane, drive past, change back. None
    when the manoeuvre no longer applies (the general evaluation takes over)."""
    assert st.home_lane is not None and st.target_lane is not None
    if not same_lane(mlr, ego.lane, st.target_lane):
        if home_entry(mlr, ego, st.target_lane) is None:
            return None
        return _change(mlr, ego, st.target_lane, st, f"changing lanes around {st.obstacle_id}",
                       BehaviorKind.CHANGE_LANE, p)
    obj = _find(mlr, world, st.home_lane, st.obstacle_id)
    if obj is None:
        # a lost track is no passed obstacle: the tracker can split a parked car into a
        # new track and drop the old one while the car is still 50 m short of it (seen on
        # the static lane change once the receding NMPC changed the viewing angle), and the
        # car then changed back into it. An object in the home lane that the car has not yet
        # passed takes the place of the one lost.
        home_lane = home_entry(mlr, ego, st.home_lane)
        if home_lane is not None:
            objs = world.in_lane(home_lane) + tuple(o for o in world.unconfirmed
                                                    if o.lane == home_lane)
            obj = _first_in(objs, -p.rear_m - p.return_gap_m + 0.01, p.view_range_m)
            if obj is not None:
                st = replace(st, obstacle_id=obj.id)
    ahead = _nearest_ahead(world.in_lane(ego.lane), p)
    if ahead is not None and (obj is None or obj.s_front_m + p.rear_m + p.return_gap_m > 0):
        blocking = ahead.s_back_m - p.front_m < p.lane_change_m(ego.v_mps) + p.obstacle_margin_m
        if blocking and (not ahead.moving or ahead.speed_mps < world.desired_speed_mps):
            return None  # a new obstacle in this lane: evaluate afresh
    if obj is not None and obj.s_front_m + p.rear_m + p.return_gap_m > 0:
        return Decision(BehaviorKind.DRIVE_LANE,
                        f"driving past {st.obstacle_id} on lane {mlr[ego.lane].lane}", st,
                        target_lane=ego.lane)
    home = home_entry(mlr, ego, st.home_lane)
    if st.detour:
        # past it with no room to come back before the exit: a route from this lane
        blocked = home if home is not None else st.blocked_lane
        return _reroute_now(mlr, replace(st, mode=CimMode.ROUTE, blocked_lane=blocked,
                                         blocked_lanes=(blocked,) if blocked is not None
                                         else (), detour=False), ego,
                            f"past {st.obstacle_id} on the detour lane {mlr[ego.lane].lane}")
    if home is None or home == ego.lane:
        return Decision(BehaviorKind.DRIVE_LANE, f"past {st.obstacle_id}: stay", CimState(
            since_s=ego.t_s))
    lc = p.lane_change_m(ego.v_mps)
    # an object just seen (a track too young to be classified) counts too: a box the
    # tracker split as the car drew level left the old track and started a new one there,
    # and the car changed back in front of it and stood (a surprise-debris run)
    home_objs = world.in_lane(home) + tuple(o for o in world.unconfirmed if o.lane == home)
    hit = _first_in(home_objs, -p.rear_m - p.return_gap_m + 0.01, p.front_m + lc)
    if hit is not None and hit.id != st.obstacle_id:
        return Decision(BehaviorKind.DRIVE_LANE,
                        f"past {st.obstacle_id}, home lane not clear ({hit.id}): stay", st,
                        target_lane=ego.lane, signal=turn_signal(side_of(mlr, ego.lane, home)))
    wait = wait_for_gap(mlr, ego, world, home, st, p)
    if wait is not None:
        return wait
    return _change(mlr, ego, home, CimState(CimMode.RETURN, target_lane=home, since_s=ego.t_s),
                   f"past {st.obstacle_id}: change back into lane {mlr[home].lane}",
                   BehaviorKind.CHANGE_LANE, p)


def _passing(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
             p: CimParams) -> Decision:
    """Decision 4 in progress, with the abort of decision 5."""
    assert st.home_lane is not None and st.target_lane is not None
    obj = _find(mlr, world, st.home_lane, st.obstacle_id)
    home = home_entry(mlr, ego, st.home_lane) or st.home_lane
    if obj is None:
        return _change(mlr, ego, home, CimState(CimMode.RETURN, target_lane=home,
                                                since_s=ego.t_s),
                       f"{st.obstacle_id} no longer seen: change back", BehaviorKind.CHANGE_LANE,
                       p)
    rel = obj.s_front_m + p.rear_m + p.return_gap_m
    back_wait: Decision | None = None
    if rel <= 0:
        lc = p.lane_change_m(ego.v_mps)
        hit = _first_in(world.in_lane(home), -p.rear_m - p.return_gap_m + 0.01, p.front_m + lc)
        back_wait = wait_for_gap(mlr, ego, world, home, st, p)
        if (hit is None or hit.id == obj.id) and back_wait is None:
            return _change(mlr, ego, home, CimState(CimMode.RETURN, target_lane=home,
                                                    since_s=ego.t_s),
                           f"passed {obj.id}: change back in front of it",
                           BehaviorKind.CHANGE_LANE, p)
    v_pass = max(world.desired_speed_mps, abs(ego.v_mps))
    dv = v_pass - obj.speed_mps
    lane = home_entry(mlr, ego, st.target_lane) or st.target_lane
    room = lane_room_m(mlr, lane, station_on(mlr, ego.lane, ego.s_m, lane))
    back = mlr.lane_changes_to_exit(lane).count
    t_pass = max(rel, 0.0) / dv if dv > 0 else math.inf
    need = v_pass * t_pass + back * p.lane_change_m(v_pass)
    plan = PassPlan(obj.id, obj.speed_mps, v_pass, t_pass, need, room)
    if not math.isfinite(need) or need > room - p.exit_margin_m:
        cap = max(obj.speed_mps - p.abort_speed_margin_mps, 0.0)
        return Decision(BehaviorKind.ABORT_PASS,
                        f"{obj.id} sped up to {obj.speed_mps:.1f} m/s: no room to pass "
                        f"(need {need:.0f} m, {room - p.exit_margin_m:.0f} m left): abort",
                        replace(st, mode=CimMode.ABORT, since_s=ego.t_s), target_lane=ego.lane,
                        speed_cap_mps=cap, pass_plan=plan)
    side = side_of(mlr, home, lane)
    if back_wait is not None:  # stay in the passing lane and re-check every tick
        return Decision(BehaviorKind.PASS, f"passed {obj.id}; {back_wait.reason}", st,
                        target_lane=lane, signal=back_wait.signal, pass_plan=plan)
    return Decision(BehaviorKind.PASS, f"passing {obj.id}", st, target_lane=lane,
                    signal=turn_signal(side), pass_plan=plan,
                    lane_change=None if same_lane(mlr, ego.lane, lane) else _order(mlr, ego, lane,
                                                                                    p))


def _aborting(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
              p: CimParams) -> Decision:
    """Decision 5: slow down, let the mover go, pull back in behind it."""
    assert st.home_lane is not None
    obj = _find(mlr, world, st.home_lane, st.obstacle_id)
    home = home_entry(mlr, ego, st.home_lane) or st.home_lane
    if same_lane(mlr, ego.lane, home):
        return Decision(BehaviorKind.DRIVE_LANE, "back in the home lane", CimState(
            since_s=ego.t_s))
    wait = wait_for_gap(mlr, ego, world, home, st, p)
    if (obj is None or obj.s_back_m >= p.front_m + p.merge_gap_m) and wait is None:
        return _change(mlr, ego, home, CimState(CimMode.RETURN, target_lane=home,
                                                since_s=ego.t_s),
                       f"{st.obstacle_id} is ahead: pull back into lane {mlr[home].lane} "
                       "behind it", BehaviorKind.CHANGE_LANE, p)
    if obj is None:  # gone, but no gap to return into yet: keep the lane and slow down
        assert wait is not None
        return Decision(BehaviorKind.ABORT_PASS, f"aborting the pass; {wait.reason}", st,
                        target_lane=ego.lane, speed_cap_mps=None, signal=wait.signal)
    cap = max(obj.speed_mps - p.abort_speed_margin_mps, 0.0)
    return Decision(BehaviorKind.ABORT_PASS, f"aborting the pass: let {obj.id} go ahead", st,
                    target_lane=ego.lane, speed_cap_mps=cap)


# ---- decision 6 ------------------------------------------------------------------------------
def _blocked(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
             blocker: SeenObject, cands: list[Candidate], p: CimParams) -> Decision:
    why = "; ".join(f"{mlr[c.lane].lane}: {c.reason}" for c in cands) or "no other lane"
    blocked_s = ego.s_m + blocker.s_back_m  # station on the ego lane (same-direction lane)
    since = ego.t_s if st.blocked_since_s is None else st.blocked_since_s
    abreast = tuple(j for j in mlr.same_direction(ego.lane)
                    if j == ego.lane or any(
                        (not o.moving or abs(o.speed_mps) < p.static_speed_mps)
                        and o.s_back_m - 10.0 <= blocker.s_back_m <= o.s_front_m + 10.0
                        for o in world.in_lane(j)))
    base = replace(st, mode=CimMode.ROUTE, blocked_lane=ego.lane, blocked_s_m=blocked_s,
                   blocked_since_s=since, blocked_lanes=abreast)
    # a WAIT (for the turn area to clear) lasts at most blocked_timeout_s
    wait_since = st.since_s if st.mode is CimMode.WAIT else ego.t_s
    if ego.t_s - wait_since > p.blocked_timeout_s:
        why_wait = (f"all lanes blocked ({why}); the turn area did not clear in "
                    f"{ego.t_s - wait_since:.0f} s (blocked_timeout_s "
                    f"{p.blocked_timeout_s:.0f} s)")
    else:
        why_wait = ""
    if abs(ego.v_mps) > p.stopped_mps:
        return Decision(BehaviorKind.STOP, f"all lanes blocked at {blocker.id} ({why}): stop",
                        base, lead_id=blocker.id, speed_cap_mps=0.0)
    behind = [o for o in world.in_lane(ego.lane) if o.s_front_m <= 0.0]
    free_behind = min([-o.s_front_m - p.rear_m for o in behind] + [world.room_behind_m])
    # back up at least backup_distance_m, and enough for a lane change to fit in front
    gap = blocker.s_back_m - p.front_m
    want = max(p.backup_distance_m,
               p.min_lane_change_m + p.obstacle_margin_m + p.backup_clear_m - gap)
    dist = min(want, free_behind - p.backup_clear_m, p.max_space_behind_m - p.backup_clear_m,
               lane_behind_m(mlr, ego) - p.rear_m)
    opp = mlr.opposing_lanes(ego.lane, ego.s_m)
    nxt = mlr[ego.lane].next
    if (opp.furthest is None or opp.lateral_m is None) and nxt is not None \
            and mlr[nxt].lane == mlr[ego.lane].lane \
            and mlr[ego.lane].heading_sign * (mlr[ego.lane].s_end_m - ego.s_m) \
            < p.turn_area_ahead_m:
        # the lane's next stretch (the MLR splits a lane where the route's view changes) has
        # the opposing lane, and it begins within the turn area: turn into that one
        nxt_opp = mlr.opposing_lanes(nxt, mlr[nxt].s_start_m)
        if nxt_opp.furthest is not None and nxt_opp.lateral_m is not None:
            opp = nxt_opp
    prv = mlr[ego.lane].prev
    if (opp.furthest is None or opp.lateral_m is None) and prv is not None \
            and mlr[prv].lane == mlr[ego.lane].lane \
            and mlr[ego.lane].heading_sign * (ego.s_m - mlr[ego.lane].s_start_m) \
            < p.turn_area_behind_m:
        # likewise the stretch just behind (the RNDF's opposing lane is not seen beside a
        # bend's waypoints): the turn area reaches back into it
        prv_opp = mlr.opposing_lanes(prv, mlr[prv].s_end_m)
        if prv_opp.furthest is not None and prv_opp.lateral_m is not None:
            opp = prv_opp
    if (opp.furthest is None or opp.lateral_m is None) and gap > APPROACH_GAP_M \
            and nxt is not None and mlr[nxt].lane == mlr[ego.lane].lane \
            and mlr.opposing_lanes(nxt).furthest is not None \
            and ego.s_m + blocker.s_back_m > mlr[ego.lane].s_end_m:
        # no opposing lane here, but the road has one where the blockage stands: drive up
        # to it (the turnaround is decided there)
        return Decision(BehaviorKind.STOP,
                        f"all lanes blocked at {blocker.id} ({why}); the road has an opposing "
                        "lane nearer the blockage: approach it", base, lead_id=blocker.id)
    if not cands and (opp.furthest is None or opp.lateral_m is None):
        # one lane and nowhere to turn: backing up gains nothing; only another route can,
        # once the blockage has stood for stopped_lead_timeout_s (a car stopped ahead in
        # traffic is no reason to end the mission: rerouting at once took a stop-and-go car
        # for a blockage, campaign seed 3189)
        if ego.t_s - since < p.stopped_lead_timeout_s:
            return Decision(BehaviorKind.STOP, f"the only lane is blocked at {blocker.id}: "
                            f"waiting {p.stopped_lead_timeout_s:.0f} s to see it stay",
                            base, lead_id=blocker.id, speed_cap_mps=0.0)
        return _reroute_now(mlr, base, ego, "the only lane is blocked at "
                            f"{blocker.id} and there is no opposing lane to turn into")
    if not st.backed_up and dist >= p.backup_distance_m:
        return Decision(BehaviorKind.BACK_UP,
                        f"all lanes blocked at {blocker.id} ({why}): back up {dist:.1f} m "
                        "to see all lanes and gain room",
                        replace(base, mode=CimMode.BACK_UP, since_s=ego.t_s),
                        backup=BackupOrder(dist, min(free_behind, p.max_space_behind_m)))
    if opp.furthest is None or opp.lateral_m is None:
        # nowhere to turn: the only way on is another route (decision 7) or none
        return _reroute_now(mlr, base, ego, f"all lanes blocked ({why}) and no opposing lane "
                            "to turn into")
    wait = replace(base, mode=CimMode.WAIT, since_s=wait_since)

    def waiting(reason: str, lead_id: str | None = None) -> Decision:
        if why_wait:  # waited long enough: the next step is another route (or none)
            return _reroute_now(mlr, base, ego, why_wait)
        return Decision(BehaviorKind.WAIT, reason, wait, lead_id=lead_id)

    closure: list[SeenObject] = []
    for lane in opp.lanes:
        for o in world.in_lane(lane):
            if o.s_front_m < -p.turn_area_behind_m:
                continue  # behind the turn area (gone, or going away)
            if (not o.moving or abs(o.speed_mps) < p.static_speed_mps) \
                    and o.s_back_m >= blocker.s_back_m - 1.0:
                closure.append(o)  # abreast the blockage or beyond: part of the closure
                continue
            in_area = o.s_back_m < p.turn_area_ahead_m
            approaching = o.moving and o.speed_mps < -p.static_speed_mps
            if approaching:
                t_in = max(o.s_back_m - p.turn_area_ahead_m, 0.0) / -o.speed_mps
                if t_in < p.approach_clear_s:
                    return waiting(f"all lanes blocked; {o.id} approaching in opposing lane "
                                   f"{mlr[lane].lane} (in the turn area in {t_in:.1f} s): "
                                   "wait", o.id)
            elif in_area and o.moving:
                # a mover standing or driving in the turn area will leave: wait for it; a
                # static object there is an obstacle for the turnaround planner (it turns
                # around it), not something to wait for
                return waiting(f"all lanes blocked; {o.id} stands in the turn area on lane "
                               f"{mlr[lane].lane}: wait")
    for o in world.unconfirmed:
        if o.lane in opp.lanes and o.s_front_m > -p.turn_area_behind_m \
                and o.s_back_m < p.turn_area_ahead_m + p.view_range_m:
            return waiting(f"all lanes blocked; a new object {o.id} in opposing lane "
                           f"{mlr[o.lane].lane}: wait until it is classified", o.id)
    kind = (BehaviorKind.U_TURN if opp.lateral_m >= 2.0 * p.min_turn_radius_m
            else BehaviorKind.K_TURN)
    same = mlr.same_direction(ego.lane)
    right_of_me = same[same.index(ego.lane) + 1:]
    # the rectangle from the ego lane's right edge to the furthest opposing lane's far edge,
    # in lanes of about the ego lane's width (the turnaround Road's uniform lanes)
    lane_w = mlr[ego.lane].width_m
    width = opp.lateral_m + 0.5 * lane_w + 0.5 * mlr[opp.furthest].width_m
    ahead = min([o.s_back_m for j in same for o in world.in_lane(j) if o.s_back_m > 0.0]
                + [o.s_back_m for o in closure if o.s_back_m > 0.0],
                default=p.turn_area_ahead_m)
    req = TurnaroundRequest(
        kind=kind, lane=ego.lane, opposing_lane=opp.furthest, lateral_m=opp.lateral_m,
        lanes_each_way=max(1, round(width / (2.0 * lane_w))), road_width_m=width,
        space_ahead_m=max(min(ahead, p.turn_area_ahead_m) - p.turn_margin_m, 0.0),
        space_behind_m=max(min(free_behind + p.rear_m, p.max_space_behind_m)
                           - p.turn_margin_m, 0.0))
    note = () if not right_of_me else (f"{len(right_of_me)} lane(s) right of the ego",)
    return Decision(kind, f"all lanes blocked ({why}); opposing lanes clear: {kind.value} "
                    f"(furthest opposing lane {opp.lateral_m:.1f} m "
                    f"{'>=' if kind is BehaviorKind.U_TURN else '<'} 2 R_min "
                    f"{2 * p.min_turn_radius_m:.1f} m)",
                    replace(base, mode=CimMode.TURNAROUND, turn=kind, since_s=ego.t_s),
                    target_lane=opp.furthest, signal=TurnSignal.LEFT, turnaround=req, notes=note)


def _reroute_now(mlr: MultiLaneRoute, base: CimState, ego: CimEgo, why: str) -> Decision:
    """Decision 7 without a turnaround: ask for a route from where the car stands that
    avoids the blocked points (none: the goal is unreachable)."""
    st = replace(base, mode=CimMode.REROUTE, since_s=ego.t_s)
    return Decision(BehaviorKind.STOP, f"{why}: reroute around the blockage", st,
                    reroute=reroute_request(mlr, st))


# ---- gap acceptance (issue 15.4) ---------------------------------------------------------------
#: the reason prefix of a lane refused only for its gap (a mover in it): waited for, not a block
GAP = "gap: "
#: the reason prefix of a lane refused only for the room to come back before the exit
NO_ROOM = "not enough room: "


# ---- helpers ---------------------------------------------------------------------------------
def _find(mlr: MultiLaneRoute, world: CimWorld, lane: int, obj_id: str | None
          ) -> SeenObject | None:
    """The object ``obj_id`` as placed on RNDF lane ``lane`` (any group's entry of it)."""
    return next((o for o in world.objects if o.id == obj_id and same_lane(mlr, o.lane, lane)),
                None)


def _nearest_ahead(objs: tuple[SeenObject, ...], p: CimParams) -> SeenObject | None:
    ahead = [o for o in objs if o.s_back_m > 0.0 and o.s_back_m - p.front_m <= p.view_range_m]
    return min(ahead, key=lambda o: o.s_back_m, default=None)


def _first_in(objs: tuple[SeenObject, ...], lo_m: float, hi_m: float) -> SeenObject | None:
    hits = [o for o in objs if o.s_front_m > lo_m and o.s_back_m < hi_m]
    return min(hits, key=lambda o: o.s_back_m, default=None)


def _order(mlr: MultiLaneRoute, ego: CimEgo, to_lane: int, p: CimParams) -> LaneChangeOrder:
    same = mlr.same_direction(ego.lane)
    count = abs(same.index(to_lane) - same.index(ego.lane))
    length = count * p.lane_change_m(ego.v_mps)
    s_to = station_on(mlr, ego.lane, ego.s_m, to_lane)
    return LaneChangeOrder(ego.lane, to_lane, side_of(mlr, ego.lane, to_lane), count, ego.s_m,
                           s_to + length)


def _change(mlr: MultiLaneRoute, ego: CimEgo, to_lane: int | None, state: CimState,
            reason: str, kind: BehaviorKind, p: CimParams) -> Decision:
    if to_lane is not None:
        to_lane = home_entry(mlr, ego, to_lane)
    if to_lane is None:
        return Decision(BehaviorKind.DRIVE_LANE, reason + " (target lane not beside: stay)",
                        CimState(since_s=ego.t_s))
    if to_lane == ego.lane:
        return Decision(BehaviorKind.DRIVE_LANE, reason, state, target_lane=to_lane)
    order = _order(mlr, ego, to_lane, p)
    return Decision(kind, reason, state, target_lane=to_lane, signal=turn_signal(order.side),
                    lane_change=order)
