"""Decisions 1 and 2 in progress: the change into the target lane, the drive past the
obstacle (a lost track replaced by the next object not yet passed), the change back into the
home lane once it is clear and its gap accepted; on a detour (decision 6a), the reroute from
past the obstacle."""

from __future__ import annotations

from dataclasses import replace

from ssti_plan.cim.blockage import _reroute_now
from ssti_plan.cim.candidate import slow_return
from ssti_plan.cim.change import _change
from ssti_plan.cim.gap import wait_for_gap
from ssti_plan.cim.lanes import home_entry, lane_room_m, same_lane, side_of, turn_signal
from ssti_plan.cim.objects import _find, _first_in, _nearest_ahead
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimMode, CimState, CimWorld, Decision, SeenObject
from ssti_plan.messages import BehaviorKind
from ssti_plan.mlr import MultiLaneRoute

#: the braking a slow return may ask for to come down to its speed before the change back [m/s^2]
SLOW_RETURN_BRAKE_MPS2 = 2.0


def _avoiding(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, st: CimState,
              p: CimParams) -> Decision | None:
    """Decisions 1/2 in progress: change into the target lane, drive past, change back. None
    when the manoeuvre no longer applies (the general evaluation takes over)."""
    assert st.home_lane is not None and st.target_lane is not None
    # the rear bumper this far past the obstacle's front before the change back: a slow return
    # (its change fits before the exit only slowly) starts nearer the obstacle
    gap_m = p.return_gap_m if st.return_speed_mps is None else p.static_return_gap_m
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
            obj = _first_in(objs, -p.rear_m - gap_m + 0.01, p.view_range_m)
            if obj is not None:
                st = replace(st, obstacle_id=obj.id)
    if obj is not None and (st.detour or st.return_speed_mps is not None):
        st = _slow_update(mlr, ego, world, obj, st, p)
        gap_m = p.return_gap_m if st.return_speed_mps is None else p.static_return_gap_m
    ahead = _nearest_ahead(world.in_lane(ego.lane), p)
    if ahead is not None and (obj is None or obj.s_front_m + p.rear_m + gap_m > 0):
        blocking = ahead.s_back_m - p.front_m < p.lane_change_m(ego.v_mps) + p.obstacle_margin_m
        if blocking and (not ahead.moving or ahead.speed_mps < world.desired_speed_mps):
            return None  # a new obstacle in this lane: evaluate afresh
    if obj is not None and obj.s_front_m + p.rear_m + gap_m > 0:
        return Decision(BehaviorKind.DRIVE_LANE,
                        f"driving past {st.obstacle_id} on lane {mlr[ego.lane].lane}", st,
                        target_lane=ego.lane, speed_cap_mps=st.return_speed_mps)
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
    hit = _first_in(home_objs, -p.rear_m - gap_m + 0.01, p.front_m + lc)
    if hit is not None and hit.id != st.obstacle_id:
        return Decision(BehaviorKind.DRIVE_LANE,
                        f"past {st.obstacle_id}, home lane not clear ({hit.id}): stay", st,
                        target_lane=ego.lane, signal=turn_signal(side_of(mlr, ego.lane, home)),
                        speed_cap_mps=st.return_speed_mps)
    wait = wait_for_gap(mlr, ego, world, home, st, p)
    if wait is not None:
        return wait
    slow = "" if st.return_speed_mps is None else f" at {st.return_speed_mps:.1f} m/s"
    return _change(mlr, ego, home, CimState(CimMode.RETURN, target_lane=home, since_s=ego.t_s,
                                            return_speed_mps=st.return_speed_mps),
                   f"past {st.obstacle_id}: change back into lane {mlr[home].lane}{slow}",
                   BehaviorKind.CHANGE_LANE, p)


def _slow_update(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, obj: SeenObject,
                 st: CimState, p: CimParams) -> CimState:
    """Driving past a stationary obstacle on a detour or a slow return: the slow return
    reckoned again with the obstacle as now seen. Its far end, hidden from behind, is seen
    from beside (a 1 m box taken for 4.5 m long when the car stood behind it, 17 m before the
    exit: surprise seed 9015), so a detour becomes a slow return once one fits and the car can
    still slow down to its speed (``SLOW_RETURN_BRAKE_MPS2``) before the change back starts;
    a slow return's speed follows the obstacle's extent."""
    back = mlr.lane_changes_to_exit(ego.lane).count
    if not back or obj.moving:
        return st
    room = lane_room_m(mlr, ego.lane, ego.s_m)
    slow = slow_return(obj, back, room, max(world.desired_speed_mps, abs(ego.v_mps)), p)
    if slow is None:
        return st
    start_m = max(obj.s_front_m + p.rear_m + p.static_return_gap_m, 0.0)
    v = abs(ego.v_mps)
    if v * v - 2.0 * SLOW_RETURN_BRAKE_MPS2 * start_m > slow[1] ** 2:
        return st  # too fast to come down to it before the change back starts
    return replace(st, detour=False, return_speed_mps=slow[1])
