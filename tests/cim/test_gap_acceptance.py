"""Issue 15.4: gap acceptance before every lane change. The check against closed-form
kinematics (constant-speed prediction over the change, the braking the car behind needs:
v_rel^2 / (2 gap)), the decisions it changes (a pass, an avoidance and the changes back wait
for the gap, signalling, re-checked every tick, with an end), and the scenario with a fast car
approaching in the passing lane, at three seeds and positions."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from ssti_plan import cim
from ssti_plan.cim import CimEgo, CimMode, CimState, CimWorld, SeenObject, decide
from ssti_plan.messages import BehaviorKind, TurnSignal
from tests.cim.scenario_runs import jitter_m, run_scenario

P = cim.CimParams()
V = 10.0  # desired and ego speed [m/s]: a lane change is the model's 29.1 m, T = 2.9 s
T = P.lane_change_m(V) / V
T3 = 3.0  # the closed-form checks of check_gap below hand it a 30 m (3 s) change
CAR = 4.5


def car(id_: str, lane: int, s_back: float, speed: float) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + CAR, speed, speed != 0.0)


def behind(id_: str, lane: int, gap_m: float, speed: float) -> SeenObject:
    """A car whose front is ``gap_m`` behind the ego's rear bumper."""
    return car(id_, lane, -P.rear_m - gap_m - CAR, speed)


def gap(objs, length_m=V * T3, speed_mps=V):
    return cim.check_gap(objs, length_m, speed_mps, P.front_m, P.rear_m, P.merge_gap_m,
                     P.max_cut_in_decel_mps2)


# ---- the check against closed-form kinematics ---------------------------------------------------
def test_braking_needed_is_v_rel_squared_over_twice_the_gap():
    assert cim.braking_needed_mps2(10.0, 25.0) == pytest.approx(100.0 / 50.0)
    assert cim.braking_needed_mps2(0.0, 5.0) == 0.0 and cim.braking_needed_mps2(-3.0, 5.0) == 0.0
    assert cim.braking_needed_mps2(1.0, 0.0) == math.inf


def test_rear_car_predicted_at_constant_speed_over_the_change():
    # 40 m gap, 14 m/s behind a 10 m/s ego for T = 3 s: gap 40 - 4 * 3 = 28 m, braking
    # 4^2 / (2 * 28)
    g = gap([behind("r", 1, 40.0, 14.0)])
    assert g.accepted and g.object_id == "r"
    assert g.duration_s == pytest.approx(T3)
    assert g.gap_end_m == pytest.approx(40.0 - 4.0 * T3)
    assert g.required_decel_mps2 == pytest.approx(16.0 / (2.0 * 28.0))


def test_cut_in_too_tight_for_the_car_behind_is_rejected():
    # 30 m gap, 16 m/s behind: after the change 30 - 6 * 3 = 12 m, braking 36 / 24 = 1.5: ok;
    # at 18 m/s: 30 - 8 * 3 = 6 m, braking 64 / 12 = 5.3 m/s^2 > 2: the cut-in is refused
    assert gap([behind("r", 1, 30.0, 16.0)]).accepted
    g = gap([behind("r", 1, 30.0, 18.0)])
    assert not g.accepted and "cut-in" in g.reason and g.object_id == "r"
    assert g.gap_end_m == pytest.approx(6.0)
    assert g.required_decel_mps2 == pytest.approx(64.0 / 12.0)
    assert g.required_decel_mps2 > P.max_cut_in_decel_mps2


def test_the_boundary_of_the_comfortable_deceleration():
    # braking = dv^2 / (2 (g0 - dv T)) = 2 m/s^2 at dv = 6 m/s: g0 = 9 + 18 = 27 m
    dv = 6.0
    g0 = dv * dv / (2.0 * P.max_cut_in_decel_mps2) + dv * T3
    assert gap([behind("r", 1, g0 + 0.05, V + dv)]).accepted
    assert not gap([behind("r", 1, g0 - 0.05, V + dv)]).accepted


def test_the_reported_cut_in_a_16_mps_car_31_m_behind():
    # issue 15: the ego at 4 m/s (the lowest change speed) pulls out 31 m in front of a
    # 16 m/s car: after 12 m / 4 m/s = 3 s the gap would be 31 - 12 * 3 < 0
    g = cim.check_gap([behind("fast", 1, 31.0, 16.0)], 12.0, 4.0, P.front_m, P.rear_m,
                  P.merge_gap_m, P.max_cut_in_decel_mps2)
    assert not g.accepted and g.gap_end_m == pytest.approx(31.0 - 12.0 * 3.0)


def test_gap_must_stay_above_the_minimum_even_without_braking():
    # a car behind at the ego's speed, 3 m back: no braking needed, but closer than merge_gap
    g = gap([behind("r", 1, 3.0, V)])
    assert not g.accepted and g.required_decel_mps2 == 0.0 and "gap to r" in g.reason


def test_slower_car_ahead_the_ego_would_brake_for():
    # 20 m ahead at 5 m/s: after T the gap is 20 - 5 * 3 = 5 m, the ego brakes 25 / 10 = 2.5
    ahead = car("a", 1, P.front_m + 20.0, 5.0)
    g = gap([ahead])
    assert not g.accepted and g.gap_end_m == pytest.approx(5.0)
    assert g.required_decel_mps2 == pytest.approx(2.5)
    g = gap([replace(ahead, s_back_m=P.front_m + 30.0, s_front_m=P.front_m + 30.0 + CAR)])
    assert g.accepted and g.required_decel_mps2 == pytest.approx(25.0 / 30.0)


def test_alongside_is_rejected_and_an_empty_lane_accepted():
    assert not gap([car("x", 1, -2.0, V)]).accepted
    assert gap([]).accepted and gap([]).object_id is None


def test_lane_change_gap_uses_the_lowest_change_speed_and_only_movers():
    # at rest the change is driven at lane_change_min_speed_mps (4 m/s): 14.7 m take 3.7 s
    w = CimWorld((behind("r", 1, 40.0, 14.0), car("parked", 1, 10.0, 0.0)), V)
    g = cim.lane_change_gap(CimEgo(0, 30.0, 0.0), w, 1, P)
    v_min = P.lane_change_min_speed_mps
    dur = P.lane_change_m(v_min) / v_min
    assert g.duration_s == pytest.approx(dur)
    assert g.gap_end_m == pytest.approx(40.0 - 10.0 * dur) and g.object_id == "r"


# ---- the decisions -------------------------------------------------------------------------------
def _slow_ahead() -> SeenObject:
    return car("slow", 0, 20.0, 4.0)


def test_pass_waits_for_a_fast_car_approaching_in_the_passing_lane(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    objs = CimWorld((_slow_ahead(), behind("fast", 1, 20.0, 18.0)), V)
    d = decide(mlr, CimEgo(0, 10.0, V), objs, CimState())
    assert d.kind is BehaviorKind.FOLLOW and d.lead_id == "slow"
    assert "gap" in d.reason and "fast" in d.reason
    assert d.signal is TurnSignal.LEFT  # waiting to change into 1.2, on the left
    # next tick, the fast car has gone by: pass
    gone = car("fast", 1, 40.0, 18.0)
    d2 = decide(mlr, CimEgo(0, 11.0, V), CimWorld((_slow_ahead(), gone), V), d.state)
    assert d2.kind is BehaviorKind.PASS


def test_avoidance_waits_behind_a_static_obstacle_then_escalates(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    parked = car("parked", 0, 40.0, 0.0)
    w = CimWorld((parked, behind("fast", 1, 10.0, 15.0)), V)
    d = decide(mlr, CimEgo(0, 10.0, V, t_s=5.0), w, CimState())
    assert d.kind is BehaviorKind.FOLLOW and d.lead_id == "parked"
    assert d.state.gap_since_s == 5.0 and d.signal is TurnSignal.LEFT
    # waiting lasts at most blocked_timeout_s, then decision 6 (stop before it, moving)
    late = decide(mlr, CimEgo(0, 10.0, V, t_s=5.0 + P.blocked_timeout_s + 0.1), w, d.state)
    assert late.kind is BehaviorKind.STOP and late.state.gap_since_s is None


def _passing_state() -> CimState:
    return CimState(CimMode.PASS, home_lane=0, target_lane=1, obstacle_id="slow")


def test_change_back_after_a_pass_waits_for_the_gap_in_the_home_lane(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    passed = car("slow", 0, -(P.rear_m + P.return_gap_m) - CAR - 0.1, 4.0)
    dv = 6.0
    g0 = dv * dv / (2.0 * P.max_cut_in_decel_mps2) + dv * T  # the closed-form boundary
    tight = CimWorld((passed, behind("fast", 0, g0 - 0.5, V + dv)), V)
    d = decide(mlr, CimEgo(1, 120.0, V), tight, _passing_state())
    assert d.kind is BehaviorKind.PASS and d.lane_change is None and "gap" in d.reason
    assert d.signal is TurnSignal.RIGHT and d.state.mode is CimMode.PASS
    room = CimWorld((passed, behind("fast", 0, g0 + 0.5, V + dv)), V)
    d = decide(mlr, CimEgo(1, 120.0, V), room, _passing_state())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 0


def test_a_change_back_not_yet_driven_is_rechecked_every_tick(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    st = CimState(CimMode.RETURN, target_lane=0)
    w = CimWorld((behind("fast", 0, 10.0, 16.0),), V)
    d = decide(mlr, CimEgo(1, 100.0, V), w, st)
    assert d.kind is BehaviorKind.DRIVE_LANE and d.state.mode is CimMode.RETURN
    assert d.signal is TurnSignal.RIGHT and "gap" in d.reason
    # once the lower nodes drive the change (its plan was made) it is not taken back
    d = decide(mlr, CimEgo(1, 100.0, V), replace(w, changing=True), st)
    assert d.kind is BehaviorKind.CHANGE_LANE


def test_avoidance_return_waits_for_the_gap(road):
    st = CimState(CimMode.AVOID, home_lane=0, target_lane=1, obstacle_id="o")
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    gone = car("o", 0, -(P.rear_m + P.return_gap_m) - CAR - 1.0, 0.0)
    w = CimWorld((gone, behind("fast", 0, 12.0, 16.0)), V)
    d = decide(mlr, CimEgo(1, 100.0, V), w, st)
    assert d.kind is BehaviorKind.DRIVE_LANE and "gap" in d.reason
    d = decide(mlr, CimEgo(1, 100.0, V), CimWorld((gone,), V), st)
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 0


def test_an_unplannable_lane_counts_as_blocked(road):
    from rndf import LaneId

    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    w = CimWorld((car("parked", 0, 40.0, 0.0),), V, unplannable=(LaneId(1, 2),))
    d = decide(mlr, CimEgo(0, 10.0, 0.0), w, CimState(backed_up=True))
    assert d.kind is not BehaviorKind.CHANGE_LANE and "could be planned" in d.reason


# ---- closed loop ---------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pass_waits_for_the_fast_car_in_closed_loop(seed):
    shift = jitter_m(seed, 5.0)
    scenario, res = run_scenario("cim_gap_pass_fast_rear", shift_m=shift, seed=seed,
                                 ids=("fast",))
    assert res.expectations_met, res.expectation_failures
    assert res.completed and res.collisions == 0 and res.road_violations == 0
    # the pass starts only after the fast car (about 75 m behind at 16 m/s, at least 4.4 s
    # away) has come by
    t_pass = next(e.t_s for e in res.events if e.kind == "pass")
    assert t_pass > 4.4, (shift, t_pass)
