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

Where the parts live: the lanes around an obstacle in :mod:`ssti_plan.cim.candidate`, every
lane blocked (6, 6a, 7) in :mod:`ssti_plan.cim.blockage`, the road after the exit blocked in
:mod:`ssti_plan.cim.entry`, the manoeuvres in progress in :mod:`ssti_plan.cim.avoid` (1, 2)
and :mod:`ssti_plan.cim.passing` (4, 5), the turnaround in :mod:`ssti_plan.cim.turn`; this
module keeps :func:`decide`'s dispatch by mode and the general evaluation.
"""

from __future__ import annotations

from dataclasses import replace

from ssti_plan.cim import machine
from ssti_plan.cim.avoid import _avoiding
from ssti_plan.cim.blockage import _blocked, _detour
from ssti_plan.cim.candidate import GAP, _candidate, candidates
from ssti_plan.cim.change import _change
from ssti_plan.cim.entry import ENTRY_CLEAR_S, _entry_blocked
from ssti_plan.cim.gap import wait_for_gap
from ssti_plan.cim.lanes import home_entry, reroute_request, same_lane, turn_signal
from ssti_plan.cim.objects import _nearest_ahead
from ssti_plan.cim.params import DEFAULT_PARAMS, CimParams
from ssti_plan.cim.passing import _aborting, _passing
from ssti_plan.cim.turn import turnaround_progress
from ssti_plan.cim.types import CimEgo, CimMode, CimState, CimWorld, Decision, SeenObject
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.mlr import MultiLaneRoute

#: waiting for a gap behind a stationary obstacle, the car stops this much further back than
#: the shortest change needs [m]
GAP_WAIT_SLACK_M = 1.0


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
                           obstacle_id=blocker.id, backed_up=st.backed_up, since_s=ego.t_s,
                           return_speed_mps=best.return_speed_mps)
            why = (f"stationary obstacle {blocker.id} {blocker.s_back_m - p.front_m:.1f} m "
                   f"ahead: lane {mlr[best.lane].lane} free with room "
                   f"({best.need_m:.0f} of {best.room_m:.0f} m)")
            if best.return_speed_mps is not None:
                why += f", coming back slowly at {best.return_speed_mps:.1f} m/s"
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
        # stop where the change still fits in front of the obstacle (driving up to it, the
        # car stood too close to change once the gap opened, and backed up: external
        # CommonRoad seed 2)
        room = gap_lane.count * p.min_lane_change_m + p.obstacle_margin_m + GAP_WAIT_SLACK_M
        return Decision(BehaviorKind.FOLLOW,
                        f"stationary obstacle {blocker.id} ahead, waiting for a gap ({why}): "
                        "stay behind it", replace(keep, mode=CimMode.FOLLOW,
                                                  obstacle_id=blocker.id, gap_since_s=gap_since),
                        lead_id=blocker.id, signal=signal,
                        stop_ahead_m=max(blocker.s_back_m - p.front_m - room, 0.0))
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
