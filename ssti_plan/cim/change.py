"""A lane change decided: its :class:`~ssti_plan.cim.types.LaneChangeOrder` (from the ego's
lane and station to the target lane, over the lanes crossed) and the
:class:`~ssti_plan.cim.types.Decision` that carries it, with the turn signal (or the lane kept
when the target lane is not beside), and the slow return's speed cap where the state has one."""

from __future__ import annotations

from ssti_plan.cim.lanes import home_entry, side_of, station_on, turn_signal
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimState, Decision, LaneChangeOrder
from ssti_plan.messages import BehaviorKind
from ssti_plan.mlr import MultiLaneRoute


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
                    lane_change=order, speed_cap_mps=state.return_speed_mps)
