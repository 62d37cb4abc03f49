"""Gap acceptance before a lane change (issue 15.4): the target lane's movers, ahead of the ego
and behind it, predicted at constant speed over the change.

The ego drives the change at a constant speed ``v_e`` (its speed, at least the lowest speed a
change is driven at) for ``T = length / v_e``. In route coordinates from the ego's rear axle
(:mod:`ssti_plan.cim.types`), an object at ``s_back, s_front`` moving at ``v_o``:

* behind the ego: the gap from its front to the ego's rear bumper is
  ``g(t) = (v_e t - rear) - (s_front + v_o t)``; it must stay at least ``min_gap_m`` over the
  change, and when it is faster (``v_o > v_e``) the braking it needs to stay behind the ego,
  ``(v_o - v_e)^2 / (2 g(T))``, must not exceed ``max_decel_mps2``;
* ahead: the gap from the ego's front bumper to its rear, ``g(t) = (s_back + v_o t) -
  (v_e t + front)``, likewise, with the braking the *ego* needs when it is faster;
* alongside now (overlapping the ego's length): rejected.

Both gaps are linear in t, so their smallest value over [0, T] is at an end.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from ssti_plan.cim.lanes import side_of, turn_signal
from ssti_plan.cim.params import DEFAULT_PARAMS, CimParams
from ssti_plan.cim.types import CimEgo, CimState, CimWorld, Decision, SeenObject
from ssti_plan.messages import BehaviorKind
from ssti_plan.mlr import MultiLaneRoute


@dataclass(frozen=True)
class GapCheck:
    """The verdict on one lane change's gap.

    accepted; reason: why not ("" when accepted); object_id: the object that decided it;
    required_decel_mps2: the hardest braking a car needs because of the change (the rear car
    behind the ego, or the ego behind a slower car ahead) [m/s^2]; duration_s: the change's
    duration T [s]; gap_end_m: that car's bumper-to-bumper gap at T [m] (inf: none).
    """

    accepted: bool
    reason: str
    object_id: str | None
    required_decel_mps2: float
    duration_s: float
    gap_end_m: float


def braking_needed_mps2(v_rel_mps: float, gap_m: float) -> float:
    """The constant deceleration that closes a speed difference ``v_rel_mps`` (follower
    faster than leader, > 0) within ``gap_m``: v_rel^2 / (2 gap) (0 when the follower is not
    faster; inf when there is no gap)."""
    if v_rel_mps <= 0.0:
        return 0.0
    if gap_m <= 0.0:
        return math.inf
    return v_rel_mps * v_rel_mps / (2.0 * gap_m)


def check_gap(objects: Iterable[SeenObject], length_m: float, speed_mps: float,
              front_m: float, rear_m: float, min_gap_m: float, max_decel_mps2: float
              ) -> GapCheck:
    """Gap acceptance for a change of ``length_m`` [m] at ``speed_mps`` [m/s] (> 0) into the
    lane whose objects are ``objects`` (see the module docstring). ``front_m`` / ``rear_m``:
    the ego's rear axle to its front / rear bumper [m]."""
    v_e = max(speed_mps, 1e-3)
    t_end = length_m / v_e
    worst = GapCheck(True, "", None, 0.0, t_end, math.inf)
    for o in sorted(objects, key=lambda o: abs(o.s_back_m)):
        v_o = o.speed_mps
        if o.s_front_m > -rear_m and o.s_back_m < front_m:
            return GapCheck(False, f"{o.id} alongside", o.id, math.inf, t_end, 0.0)
        if o.s_front_m <= -rear_m:   # behind: it must not run into the ego's rear
            g0 = -rear_m - o.s_front_m
            g_end = g0 + (v_e - v_o) * t_end
            decel = braking_needed_mps2(v_o - v_e, g_end)
            who = f"{o.id} behind at {v_o:.1f} m/s"
        else:                        # ahead: the ego must not run into it
            g0 = o.s_back_m - front_m
            g_end = g0 + (v_o - v_e) * t_end
            decel = braking_needed_mps2(v_e - v_o, g_end)
            who = f"{o.id} ahead at {v_o:.1f} m/s"
        g_min = min(g0, g_end)
        if g_min < min_gap_m:
            return GapCheck(False, f"gap to {who}: {g_min:.1f} m < {min_gap_m:.1f} m "
                            f"within the {t_end:.1f} s change", o.id, decel, t_end, g_end)
        if decel > max_decel_mps2:
            return GapCheck(False, f"cut-in: {who} would brake {decel:.1f} m/s^2 > "
                            f"{max_decel_mps2:.1f} m/s^2 (gap {g_end:.1f} m after the "
                            f"{t_end:.1f} s change)", o.id, decel, t_end, g_end)
        if decel > worst.required_decel_mps2:
            worst = GapCheck(True, "", o.id, decel, t_end, g_end)
    return worst


def lane_change_gap(ego: CimEgo, world: CimWorld, lane: int, p: CimParams = DEFAULT_PARAMS,
                    count: int = 1) -> GapCheck:
    """Gap acceptance of a change from the ego's lane into MLR lane ``lane`` (``count`` lanes
    over): the movers in it, ahead and behind, at constant speed over the change, driven at
    the ego's speed (at least ``lane_change_min_speed_mps``, or the desired speed when that
    is lower) over ``count`` lane-change lengths (:func:`ssti_plan.cim.gap.check_gap`)."""
    v = max(abs(ego.v_mps), min(world.desired_speed_mps, p.lane_change_min_speed_mps), 0.5)
    movers = [o for o in world.in_lane(lane)
              if o.moving and abs(o.speed_mps) >= p.static_speed_mps]
    return check_gap(movers, count * p.lane_change_m(v), v, p.front_m, p.rear_m, p.merge_gap_m,
                     p.max_cut_in_decel_mps2)


def wait_for_gap(mlr: MultiLaneRoute, ego: CimEgo, world: CimWorld, lane: int, st: CimState,
                  p: CimParams) -> Decision | None:
    """None when the change into ``lane`` has an acceptable gap; else stay in the current lane
    with the signal on (the state kept: re-checked next tick)."""
    if lane == ego.lane or lane not in mlr.same_direction(ego.lane):
        return None
    gap = lane_change_gap(ego, world, lane, p)
    if gap.accepted:
        return None
    return Decision(BehaviorKind.DRIVE_LANE,
                    f"waiting for a gap to change into lane {mlr[lane].lane}: {gap.reason}", st,
                    target_lane=ego.lane, signal=turn_signal(side_of(mlr, ego.lane, lane)))
