"""Settings of the CIM's decisions (frozen, SI units)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from maneuvers import minimal_lane_change_m, shortest_lane_change_m


@dataclass(frozen=True)
class CimParams:
    """Margins and thresholds of the decisions.

    front_m: rear axle to front bumper [m]; rear_m: rear axle to rear bumper [m];
    width_m: vehicle width [m]; min_turn_radius_m: R_min [m] (U-turn rule: 2 R_min).
    view_range_m: objects further ahead than this are not acted on [m].
    static_speed_mps: a mover slower than this counts as stationary [m/s].
    faster_margin_mps: a mover at least (desired - this) fast is "faster": carry on [m/s].
    lane_width_m, max_lat_accel_mps2, max_steer_rate_radps, wheelbase_m: the lane change
        the CIM reckons with is the one lane-change model's (maneuvers.lane_change_length):
        at v, the shortest the car can drive, :meth:`lane_change_m` (lateral acceleration,
        turn radius and steer-rate limits, over a lane width); ``min_lane_change_m`` is the
        shortest at any speed, the quintic at R_min [m], [m/s^2], [rad/s], [m].
    obstacle_margin_m: the lane change must end this far before the obstacle's rear [m].
    return_gap_m: the ego's rear bumper must be this far past the obstacle's front before
        changing back in front of it [m]; merge_gap_m: when pulling back behind a mover, its
        rear must be this far ahead of the ego's front bumper [m].
    back_clear_m: a target lane must be free this far behind the ego's rear bumper [m].
    exit_margin_m: the last lane change must end this far before the exit [m].
    static_return_gap_m / slow_exit_margin_m / slow_return_min_mps: a slow return around a
        stationary obstacle, when the change back at speed does not fit before the exit
        (decision 2, "slow down when too short"): the car drives past and changes back at the
        highest speed, at least ``slow_return_min_mps``, whose lane change fits between the
        rear bumper ``static_return_gap_m`` past the obstacle's front and
        ``slow_exit_margin_m`` before the exit [m], [m], [m/s] (the quintic's first third
        moves the car less than a fifth of a lane over: the rear clears the obstacle's side).
    abort_speed_margin_mps: while aborting a pass, the ego stays this much slower than the
        mover [m/s].
    stopped_mps: standstill threshold [m/s].
    backup_distance_m: the shortest back-up in front of a blockage; it is longer when a lane
        change (min_lane_change_m + obstacle_margin_m + backup_clear_m) does not fit in front
        [m]; backup_clear_m: kept free behind the rear bumper after backing up [m]; max_space_behind_m: the most free
        space behind the CIM reports for a turnaround [m].
    approach_clear_s: an approaching mover in an opposing lane that reaches the turn area
        within this is waited for (about a multi-point turn's duration) [s]; turn_area_behind_m / turn_area_ahead_m: the turn area
        along the road, from the ego's rear axle [m].
    turn_margin_m: kept between the turnaround rectangle and the blockage [m].
    pass_horizon_step_s: time step of the pass-window check against movers in the passing
        lane [s].
    stopped_lead_timeout_s: standing behind a stationary object ahead on the path (a stopped
        "lead" the CIM did not see as a blockage: just after an exit, inside an
        intersection) for longer than this makes it a blockage (decision 6) [s] (config
        ``cim.stopped_lead_timeout_s``).
    max_cut_in_decel_mps2: gap acceptance (ssti_plan.cim.gap): no lane change may make a car
        in the target lane (or the ego behind a slower one) brake harder than this, with
        everything at constant speed over the change [m/s^2] (config
        ``cim.max_cut_in_decel_mps2``); the gaps must also stay at least ``merge_gap_m``.
    lane_change_min_speed_mps (class constant): the lowest speed a lane change is driven at
        (the Navigator's NMPC target speed when slower); the gap check's ego speed [m/s].
    turn_hold_margin_s (class constant): during a turnaround, an approaching mover in an
        opposing lane that reaches the turn area within the remaining moves' time plus this
        makes the car hold at the current cusp [s]; turn_hold_timeout_s (class constant): such
        a hold ends after this, the remaining moves go on [s].
    blocked_timeout_s (class constant): every waiting state of decision 6 ends after this (measured from when
        the blockage was declared): a WAIT for the turn area, a STOP with no opposing lane,
        becomes a reroute request excluding the blocked points [s].
    entry_wait_s (class constant): stopped before an exit because the road after it is
        blocked, the car waits this long at rest for the blockage to clear (a stopped car
        that goes again) before asking for a route around it [s].
    maneuver_timeout_s (class constant): a back-up or a turnaround not finished after this is taken as done
        (the CIM re-checks / reroutes from where the car is) [s].
    """

    front_m: float = 3.8
    rear_m: float = 1.0
    width_m: float = 1.9
    min_turn_radius_m: float = 6.0
    view_range_m: float = 60.0
    static_speed_mps: float = 0.5
    faster_margin_mps: float = 0.3
    lane_width_m: float = 3.66
    max_lat_accel_mps2: float = 2.5
    max_steer_rate_radps: float = 0.7
    wheelbase_m: float = 2.8
    obstacle_margin_m: float = 2.0
    return_gap_m: float = 6.0
    merge_gap_m: float = 4.0
    back_clear_m: float = 8.0
    exit_margin_m: float = 5.0
    static_return_gap_m: float = 1.0
    slow_exit_margin_m: float = 2.0
    slow_return_min_mps: float = 1.0
    abort_speed_margin_mps: float = 1.0
    stopped_mps: float = 0.1
    backup_distance_m: float = 6.0
    backup_clear_m: float = 2.0
    max_space_behind_m: float = 15.0
    approach_clear_s: float = 30.0
    turn_area_behind_m: float = 12.0
    turn_area_ahead_m: float = 25.0
    turn_margin_m: float = 1.0
    pass_horizon_step_s: float = 0.25
    stopped_lead_timeout_s: float = 8.0
    max_cut_in_decel_mps2: float = 2.0
    # fixed (not in the config): the waiting states' ends
    blocked_timeout_s: ClassVar[float] = 60.0
    entry_wait_s: ClassVar[float] = 20.0
    maneuver_timeout_s: ClassVar[float] = 120.0
    lane_change_min_speed_mps: ClassVar[float] = 4.0
    turn_hold_margin_s: ClassVar[float] = 3.0
    turn_hold_timeout_s: ClassVar[float] = 60.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"CimParams.{name} must be finite and >= 0, got {value!r}")
        for name in ("pass_horizon_step_s", "lane_width_m", "min_turn_radius_m",
                     "max_lat_accel_mps2", "max_steer_rate_radps", "wheelbase_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"CimParams.{name} must be > 0")

    @property
    def min_lane_change_m(self) -> float:
        """The shortest lane change at any speed (slowing down) [m]."""
        return shortest_lane_change_m(self.lane_width_m, self.min_turn_radius_m)

    def lane_change_m(self, v_mps: float) -> float:
        """Length of one lane change at speed ``v_mps`` [m]: the shortest the car can drive
        at that speed (the one lane-change model, maneuvers.lane_change_length)."""
        return minimal_lane_change_m(abs(v_mps), self.lane_width_m, self.min_turn_radius_m,
                                     self.max_lat_accel_mps2, self.max_steer_rate_radps,
                                     self.wheelbase_m)


#: the defaults (``decide``'s and the turnaround's when no parameters are given)
DEFAULT_PARAMS = CimParams()
