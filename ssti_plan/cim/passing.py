"""A pass in progress (decision 4) and its abort (decision 5): past the mover, the change back
in front of it; the pass re-checked every tick with the mover at constant speed, and aborted
when it no longer fits before the exit (slow below its speed, pull back in behind it once it
is ``merge_gap_m`` ahead)."""

from __future__ import annotations

import math
from dataclasses import replace

from ssti_plan.cim.change import _change, _order
from ssti_plan.cim.gap import wait_for_gap
from ssti_plan.cim.lanes import home_entry, lane_room_m, same_lane, side_of, station_on, turn_signal
from ssti_plan.cim.objects import _find, _first_in
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimMode, CimState, CimWorld, Decision, PassPlan
from ssti_plan.messages import BehaviorKind
from ssti_plan.mlr import MultiLaneRoute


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
