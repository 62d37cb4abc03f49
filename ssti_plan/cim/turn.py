"""A turnaround in progress (decision 6, issue 15.5): the turn area re-checked every tick,
holding at a cusp for a mover that would reach it before the moves are done."""

from __future__ import annotations

from dataclasses import replace

from ssti_plan.cim.lanes import reroute_request
from ssti_plan.cim.params import DEFAULT_PARAMS, CimParams
from ssti_plan.cim.types import CimEgo, CimMode, CimState, CimWorld, Decision, SeenObject
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.mlr import MultiLaneRoute

#: during a turnaround, a mover is held for from this speed [m/s]: a split track of a static
#: object can show 0.7 m/s, a car coming at walking pace is not in a hurry
HOLD_MOVER_MPS = 2.0


def turnaround_progress(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld,
                         st: CimState, p: CimParams = DEFAULT_PARAMS) -> Decision:
    """A turnaround in progress (issue 15.5): the turn area is re-checked every tick, at the
    cusps and during the moves; a mover approaching it (in an opposing lane from ahead, or
    in a same-direction lane from behind) that reaches it within the remaining moves' time
    (plus ``turn_hold_margin_s``) makes the car hold at a cusp (``WAIT`` in mode
    ``TURNAROUND``: the Navigator chooses the cusp) until it has passed, has stopped, or the
    hold has lasted ``turn_hold_timeout_s``; then the remaining moves go on."""
    kind = st.turn or BehaviorKind.K_TURN
    if not world.maneuver_done and ego.t_s - st.since_s < p.maneuver_timeout_s:
        mover = turn_area_mover(mlr, ego, world, p)
        since = ego.t_s if st.hold_since_s is None else st.hold_since_s
        if ego.t_s - since <= p.turn_hold_timeout_s:
            if mover is not None:
                o, t_in = mover
                v = abs(o.speed_mps)
                t_out = ((o.s_front_m + p.turn_area_behind_m) if o.speed_mps < 0.0
                         else (p.turn_area_ahead_m - o.s_back_m)) / v
                return Decision(BehaviorKind.WAIT,
                                f"{kind.value}: {o.id} approaching in lane "
                                f"{mlr[o.lane].lane} (in the turn area in {t_in:.1f} s): "
                                "hold at the cusp",
                                replace(st, hold_since_s=since,
                                        hold_until_s=ego.t_s + max(t_out, 0.0)),
                                target_lane=o.lane, signal=TurnSignal.LEFT, lead_id=o.id,
                                speed_cap_mps=0.0)
            if st.hold_until_s is not None and ego.t_s < st.hold_until_s \
                    and not _seen_standing(world, p):
                # its track is lost for a moment: it has not passed yet at constant speed
                return Decision(BehaviorKind.WAIT,
                                f"{kind.value}: the mover held for passes the turn area in "
                                f"{st.hold_until_s - ego.t_s:.1f} s: hold at the cusp", st,
                                signal=TurnSignal.LEFT, speed_cap_mps=0.0)
        st = replace(st, hold_since_s=None, hold_until_s=None)
        return Decision(kind, f"{kind.value} in progress", st, signal=TurnSignal.LEFT)
    req = reroute_request(mlr, st)
    return Decision(BehaviorKind.STOP, f"{kind.value} done: reroute around the blockage",
                    replace(st, mode=CimMode.REROUTE, since_s=ego.t_s), reroute=req)



def turn_area_mover(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld,
                    p: CimParams = DEFAULT_PARAMS) -> tuple[SeenObject, float] | None:
    """The mover that will reach the turn area before the turnaround is over, with when [s]:
    approaching it at constant speed (from ahead in an opposing lane, not yet past the turn
    area; from behind in a same-direction lane, its rear behind the ego's rear axle),
    reaching it within ``world.turn_remaining_s`` (unknown:
    ``approach_clear_s``) plus ``turn_hold_margin_s``; the soonest. One that has passed,
    stands (slower than ``static_speed_mps``) or drives away is not waited for."""
    horizon = (p.approach_clear_s if world.turn_remaining_s is None
               else world.turn_remaining_s) + p.turn_hold_margin_s
    best: tuple[SeenObject, float] | None = None
    # young tracks do not count: a new or split track of a static object can show several
    # m/s; a mover whose track is re-created while it passes is covered by the prediction
    # of the hold (``hold_until_s``)
    for o in world.objects:
        if not o.moving or abs(o.speed_mps) < HOLD_MOVER_MPS:
            continue
        if o.speed_mps < 0.0 and o.s_front_m > -p.turn_area_behind_m:      # from ahead
            t_in = max(o.s_back_m - p.turn_area_ahead_m, 0.0) / -o.speed_mps
        elif o.speed_mps > 0.0 and o.s_back_m < 0.0:                       # from behind
            t_in = max(-p.turn_area_behind_m - o.s_front_m, 0.0) / o.speed_mps
        else:
            continue
        if t_in <= horizon and (best is None or t_in < best[1]):
            best = (o, t_in)
    return best



def _seen_standing(world: CimWorld, p: CimParams) -> bool:
    """Whether a tracked object that moved has come to a stop (a mover that stopped far
    away ends a hold)."""
    return any(o.moving and abs(o.speed_mps) < p.static_speed_mps for o in world.objects)
