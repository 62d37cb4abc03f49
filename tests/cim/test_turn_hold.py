"""Issue 15.5: reaction during a turnaround. The turn area is re-checked every tick; a mover
approaching it that arrives before the remaining moves are done makes the car hold at a cusp
(speed 0) until it has passed (by its constant-speed prediction, also while its track is
lost), stopped, or the hold timed out; then the remaining moves go on. In closed loop: a car
that starts moving while the ego is in its K-turn, at three seeds and positions."""

from __future__ import annotations

import pytest

from ssti_plan.cim import CimEgo, CimMode, CimParams, CimState, CimWorld, SeenObject, decide
from ssti_plan.cim.turn import turn_area_mover
from ssti_plan.messages import BehaviorKind
from tests.cim.scenario_runs import jitter_m, run_scenario

P = CimParams()
V = 10.0
EGO = CimEgo(0, 30.0, 0.0, t_s=50.0)


def car(id_: str, lane: int, s_back: float, speed: float) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + 4.5, speed, True)


def turning() -> CimState:
    return CimState(CimMode.TURNAROUND, turn=BehaviorKind.K_TURN, since_s=40.0, blocked_lane=0,
                    blocked_s_m=50.0, blocked_since_s=30.0)


def test_oncoming_mover_reaching_the_turn_area_within_the_remaining_moves(road):
    mlr = road(1, n_opp=1)
    oncoming = car("o", 1, 60.0, -8.0)  # (60 - 25) / 8 = 4.4 s to the turn area
    w = CimWorld((oncoming,), V, turn_remaining_s=10.0)
    hit = turn_area_mover(mlr, EGO, w, P)
    assert hit is not None and hit[0].id == "o"
    assert hit[1] == pytest.approx((60.0 - P.turn_area_ahead_m) / 8.0)
    # the moves left end before it arrives (0 s + margin 3 s < 4.4 s): no hold
    assert turn_area_mover(mlr, EGO, CimWorld((oncoming,), V, turn_remaining_s=0.0), P) is None


def test_passed_stopped_or_leaving_movers_are_not_held_for(road):
    mlr = road(1, n_opp=1)
    for o in (car("past", 1, -P.turn_area_behind_m - 5.0, -8.0),   # gone by
              car("stopped", 1, 40.0, -0.2),                       # standing far away
              car("ahead", 0, 40.0, 8.0),                          # same way, ahead, leaving
              car("split", 1, 14.0, -0.7)):                        # a static object's split
        assert turn_area_mover(mlr, EGO, CimWorld((o,), V, turn_remaining_s=20.0), P) is None


def test_a_mover_from_behind_in_the_ego_lane_is_held_for(road):
    mlr = road(1, n_opp=1)
    o = car("r", 0, -40.0, 8.0)  # its front at -35.5: (35.5 - 12) / 8 s to the turn area
    hit = turn_area_mover(mlr, EGO, CimWorld((o,), V, turn_remaining_s=10.0), P)
    assert hit is not None and hit[1] == pytest.approx((35.5 - P.turn_area_behind_m) / 8.0)


def test_hold_until_it_has_passed_then_go_on(road):
    mlr = road(1, n_opp=1)
    oncoming = car("o", 1, 60.0, -8.0)
    d = decide(mlr, EGO, CimWorld((oncoming,), V, turn_remaining_s=10.0), turning())
    assert d.kind is BehaviorKind.WAIT and d.state.mode is CimMode.TURNAROUND
    assert d.speed_cap_mps == 0.0 and d.target_lane == 1 and d.lead_id == "o"
    # at constant speed its front is past the turn area after (64.5 + 12) / 8 s
    until = EGO.t_s + (64.5 + P.turn_area_behind_m) / 8.0
    assert d.state.hold_since_s == EGO.t_s and d.state.hold_until_s == pytest.approx(until)
    # its track is lost for a moment: still holding
    lost = decide(mlr, CimEgo(0, 30.0, 0.0, t_s=EGO.t_s + 2.0), CimWorld((), V, turn_remaining_s=8.0), d.state)
    assert lost.kind is BehaviorKind.WAIT
    # past it (predicted, and not seen any more): the remaining moves go on
    on = decide(mlr, CimEgo(0, 30.0, 0.0, t_s=until + 0.1), CimWorld((), V, turn_remaining_s=8.0), lost.state)
    assert on.kind is BehaviorKind.K_TURN and on.state.hold_since_s is None


def test_hold_ends_after_its_timeout(road):
    mlr = road(1, n_opp=1)
    slow = car("o", 1, 160.0, -2.5)  # far and slow: (160 - 25) / 2.5 = 54 s away
    w = CimWorld((slow,), V, turn_remaining_s=200.0)
    d = decide(mlr, EGO, w, turning())
    assert d.kind is BehaviorKind.WAIT
    late = CimEgo(0, 30.0, 0.0, t_s=EGO.t_s + P.turn_hold_timeout_s + 0.1)
    assert decide(mlr, late, w, d.state).kind is BehaviorKind.K_TURN


def test_a_finished_turnaround_reroutes_even_with_a_mover_coming(road):
    mlr = road(1, n_opp=1)
    w = CimWorld((car("o", 1, 60.0, -8.0),), V, maneuver_done=True, turn_remaining_s=0.0)
    d = decide(mlr, EGO, w, turning())
    assert d.kind is BehaviorKind.STOP and d.reroute is not None


# ---- closed loop ---------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_k_turn_holds_for_a_car_that_starts_moving(seed):
    shift = jitter_m(seed, 5.0)
    _, res = run_scenario("cim_turn_hold_oncoming", shift_m=shift, seed=seed,
                          ids=("oncoming",))
    assert res.expectations_met, (shift, res.expectation_failures)
    assert res.completed and res.collisions == 0 and res.road_violations == 0
    hold = next(e for e in res.events if e.kind == "turn_hold")
    resume = next(e for e in res.events if e.kind == "turn_resume")
    assert resume.t_s > hold.t_s
    assert res.min_clearance_m > 0.3, (shift, res.min_clearance_m)


CONE = """\
name: turn-static-cone
map: darpa_sample
mission: [13]
start: {waypoint: 4.1.5}
traffic:
  - {kind: static, id: barrier, waypoint: 4.1.5, offset_m: 40, length_m: 2.0, width_m: 3.0}
  - {kind: static, id: cone, waypoint: 4.1.5, offset_m: 30, lateral_m: 5.5, length_m: 1.0,
     width_m: 1.0}
end: {time_limit_s: 400}
expect:
  completed: true
  events_in_order: [blocked, back_up, k_turn, turnaround_plan, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, wait, turn_hold]
  max_collisions: 0
  max_road_violations: 0
"""


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_static_cone_in_the_turn_area_is_turned_around_not_waited_for(seed, tmp_path):
    # as cim_k_turn with a cone in 4.2 inside the turn area: it used to be a WAIT until
    # blocked_timeout_s; now the turnaround planner gets it as an obstacle
    path = tmp_path / "cone.yaml"
    path.write_text(CONE, "utf-8")
    _, res = run_scenario(path, shift_m=jitter_m(seed, 2.0), seed=seed, ids=("cone",))
    assert res.expectations_met, res.expectation_failures
    plan = next(e for e in res.events if e.kind == "turnaround_plan")
    assert "static obstacle" in plan.detail
