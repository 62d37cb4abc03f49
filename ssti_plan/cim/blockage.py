"""Every same-direction lane blocked (decision 6): stop, back up once, wait while the turn
area is not clear (for at most ``blocked_timeout_s``), then a U-turn or a multi-point turn
into the furthest opposing lane; nowhere to turn, or waited too long: the reroute of
decision 7 from where the car stands (:func:`_reroute_now`). And the detour of decision 6a
(no opposing lane: a lane beside that goes on past the obstacle, then a route from there)."""

from __future__ import annotations

from dataclasses import replace

from ssti_plan.cim.candidate import NO_ROOM, Candidate
from ssti_plan.cim.lanes import lane_behind_m, reroute_request, station_on
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import (
    BackupOrder,
    CimEgo,
    CimMode,
    CimState,
    CimWorld,
    Decision,
    SeenObject,
    TurnaroundRequest,
)
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.mlr import MultiLaneRoute

#: a car standing further than this behind a blockage drives up to it before deciding that
#: it cannot turn around (the opposing lane may only begin nearer the blockage) [m]
APPROACH_GAP_M = 8.0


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
