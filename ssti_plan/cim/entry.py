"""Decision 6 before the exit: the road the route turns into blocked just after its entry on
every same-direction lane - stop before the exit, wait (at most ``entry_wait_s``) for it to
clear, then the reroute of decision 7; the wait ends once the road has looked clear for
:data:`ENTRY_CLEAR_S`."""

from __future__ import annotations

from dataclasses import replace

from ssti_plan.cim.blockage import _reroute_now
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimMode, CimState, CimWorld, Decision, SeenObject
from ssti_plan.messages import BehaviorKind
from ssti_plan.mlr import MultiLaneRoute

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
