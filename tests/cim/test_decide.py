"""Decision-table tests of the pure CIM function, one per branch of issue 8's decisions 1-7,
with the edge cases (obstacle exactly at the exit, zero-length segments, equal distances on
both sides). Expected numbers are computed by hand from the synthetic road (stations = x)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from ssti_plan.cim import (
    CimEgo,
    CimMode,
    CimParams,
    CimState,
    CimWorld,
    SeenObject,
    decide,
    lane_room_m,
)
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.mlr import MultiLaneRoute

P = CimParams()
V = 10.0  # desired speed [m/s]; a lane change at it is the model's minimal 29.1 m
LC = P.lane_change_m(V)


def box(id_: str, lane: int, s_back: float, speed: float = 0.0, length: float = 4.5
        ) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + length, speed, speed != 0.0)


def world(*objs: SeenObject, done: bool = False) -> CimWorld:
    return CimWorld(tuple(objs), V, done)


# ---- route following, decision 3 --------------------------------------------------------------
def test_clear_lane_drives_on(road):
    d = decide(road(2), CimEgo(0, 20.0, V), world(), CimState())
    assert d.kind is BehaviorKind.DRIVE_LANE and d.state.mode is CimMode.ROUTE
    assert "clear" in d.reason


def test_obstacle_beyond_view_range_is_ignored(road):
    far = box("far", 0, P.front_m + P.view_range_m + 0.5)
    d = decide(road(2), CimEgo(0, 0.0, V), world(far), CimState())
    assert d.kind is BehaviorKind.DRIVE_LANE


@pytest.mark.parametrize("speed", [V, V + 3.0, V - P.faster_margin_mps])
def test_faster_mover_carry_on(road, speed):
    d = decide(road(2), CimEgo(0, 10.0, V), world(box("m", 0, 20.0, speed)), CimState())
    assert d.kind is BehaviorKind.DRIVE_LANE and "carry on" in d.reason
    assert d.lead_id == "m"


# ---- decision 1 -------------------------------------------------------------------------------
def test_obstacle_in_non_exit_lane_changes_toward_exit_early(road):
    # the route exits from lane 1 (left); the ego is in lane 0 with an obstacle ahead
    mlr = road(2, route_lane=1)
    d = decide(mlr, CimEgo(0, 10.0, V), world(box("o", 0, 60.0)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 1
    assert d.signal is TurnSignal.LEFT and "exit lane early" in d.reason
    assert d.lane_change is not None and d.lane_change.side == "left"
    assert d.lane_change.end_s_m == pytest.approx(10.0 + LC)
    assert d.state.mode is CimMode.RETURN


def test_decision_one_on_the_darpa_map(darpa_mlr):
    # route 1.1.1 -> 1.2.6: on lane 1.1 the route must change right into 1.2 to exit
    mlr = darpa_mlr("1.1.1", "1.2.6")
    on_11 = next(i for i, ml in enumerate(mlr.lanes) if str(ml.lane) == "1.1"
                 and ml.s_end_m - ml.s_start_m > 100)
    d = decide(mlr, CimEgo(on_11, 150.0, V), world(box("o", on_11, 50.0)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE
    assert str(mlr[d.target_lane].lane) == "1.2" and d.signal is TurnSignal.RIGHT


# ---- decision 2 -------------------------------------------------------------------------------
def test_static_obstacle_in_exit_lane_uses_free_adjacent_lane(road):
    d = decide(road(2), CimEgo(0, 10.0, V), world(box("parked", 0, 50.0)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 1
    assert d.state.mode is CimMode.AVOID and d.state.home_lane == 0
    assert d.state.obstacle_id == "parked"


def test_equal_distances_both_sides_prefers_left(road):
    mlr = road(3, route_lane=1)
    d = decide(mlr, CimEgo(1, 10.0, V), world(box("o", 1, 50.0)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 2  # the left lane
    assert d.signal is TurnSignal.LEFT


def test_shorter_side_wins_when_the_left_lane_ends_early(road):
    # the left lane ends at x = 70: no room to pass and come back (need 54.5 + 6 + 30 m)
    mlr = road(3, route_lane=1, ends_m={2: 70.0})
    d = decide(mlr, CimEgo(1, 10.0, V), world(box("o", 1, 50.0)), CimState())
    assert d.target_lane == 0 and d.signal is TurnSignal.RIGHT


def test_both_adjacent_blocked_multi_lane_change(road):
    # ego in the right lane; the middle lane is blocked abreast the obstacle, the left is free
    mlr = road(3, route_lane=0)
    objs = world(box("o", 0, 55.0), box("mid", 1, 55.0))
    d = decide(mlr, CimEgo(0, 10.0, V), objs, CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 2
    assert d.lane_change is not None and d.lane_change.count == 2
    assert d.lane_change.end_s_m == pytest.approx(10.0 + 2 * LC)


def test_multi_lane_change_refused_when_the_crossed_lane_is_occupied_early(road):
    mlr = road(3, route_lane=0)
    objs = world(box("o", 0, 55.0), box("mid", 1, 20.0))  # within the first change
    d = decide(mlr, CimEgo(0, 10.0, 0.0), objs, CimState())
    assert d.kind is not BehaviorKind.CHANGE_LANE


def test_obstacle_exactly_at_the_exit_leaves_no_room_to_return(road):
    # obstacle's rear at the exit station, and the lanes end just after it: passing it needs
    # room beyond the exit that no lane has -> blocked
    mlr = road(2, exit_x_m=120.0, length_m=125.0)
    ego = CimEgo(0, 60.0, V)
    d = decide(mlr, ego, world(box("o", 0, 120.0 - 60.0)), CimState())
    assert d.kind is BehaviorKind.STOP and "not enough room" in d.reason
    assert not d.state.detour


def test_no_room_to_return_before_the_exit_on_a_lane_that_goes_on_is_a_detour(road):
    """The lane beside goes on past the exit: change into it, drive past the obstacle, then
    ask for a route from there with the blocked point of the home lane excluded (surprise
    seed 9015: the car stood behind debris 17 m before its exit and was reported
    unreachable, although the lane beside led on)."""
    mlr = road(2, exit_x_m=120.0)
    d = decide(mlr, CimEgo(0, 60.0, V), world(box("o", 0, 120.0 - 60.0)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 1, d.reason
    assert d.state.detour and d.state.mode is CimMode.AVOID and "detour" in d.reason
    assert d.reroute is None
    # in the lane beside, still short of the obstacle: drive on past it
    st = d.state
    d2 = decide(mlr, CimEgo(1, 100.0, V), world(box("o", 0, 20.0)), st)
    assert d2.kind is BehaviorKind.DRIVE_LANE and d2.reroute is None, d2.reason
    # past it: a new route from this lane, excluding the home lane's waypoint past the box
    d3 = decide(mlr, CimEgo(1, 135.0, V), world(box("o", 0, -15.0)), d2.state)
    assert d3.reroute is not None, d3.reason
    assert d3.state.mode is CimMode.REROUTE
    assert {str(w) for w in d3.reroute.waypoints} == {"1.1.4"}


def test_obstacle_too_close_to_change_lanes(road):
    d = decide(road(2), CimEgo(0, 10.0, V), world(box("o", 0, P.front_m + 5.0)), CimState())
    assert d.kind is BehaviorKind.STOP and "too close" in d.reason


def test_zero_length_segment_does_not_break_the_decision(darpa_mlr):
    # the MLR no longer makes a lane's last waypoint a stretch of its own (it made this one:
    # 1.2.6, past the end of 1.1 beside it); one of no length is built here
    built = darpa_mlr("1.2.1", "1.2.6")
    last = built.route_order[-1]
    lanes = tuple(replace(ml, s_start_m=ml.s_end_m) if ml.index == last else ml
                  for ml in built.lanes)
    mlr = MultiLaneRoute(lanes, built.route_order, built.segments)
    zero = next(i for i, ml in enumerate(mlr.lanes) if ml.s_start_m == ml.s_end_m)
    s = mlr[zero].s_start_m
    assert lane_room_m(mlr, zero, s) == 0.0
    assert decide(mlr, CimEgo(zero, s, V), world(), CimState()).kind is BehaviorKind.DRIVE_LANE
    d = decide(mlr, CimEgo(zero, s, V), world(box("o", zero, 30.0)), CimState())
    assert d.kind is BehaviorKind.STOP  # no room at all: blocked, stop first


# ---- decision 4 -------------------------------------------------------------------------------
def test_slower_mover_with_room_is_passed(road):
    vo = 4.0
    d = decide(road(2, exit_x_m=400.0, length_m=400.0), CimEgo(0, 10.0, V),
               world(box("slow", 0, 20.0, vo)), CimState())
    assert d.kind is BehaviorKind.PASS and d.target_lane == 1
    assert d.state.mode is CimMode.PASS and d.pass_plan is not None
    # ego rear bumper 6 m past the mover's front: (24.5 + 1 + 6) m relative at 6 m/s
    t = (24.5 + P.rear_m + P.return_gap_m) / (V - vo)
    assert d.pass_plan.pass_time_s == pytest.approx(t)
    assert d.pass_plan.need_m == pytest.approx(V * t + LC)


def test_slower_mover_without_room_is_followed(road):
    d = decide(road(2, exit_x_m=90.0), CimEgo(0, 10.0, V), world(box("slow", 0, 20.0, 4.0)),
               CimState())
    assert d.kind is BehaviorKind.FOLLOW and d.lead_id == "slow"
    assert d.state.mode is CimMode.FOLLOW and "no room" in d.reason


def test_slower_mover_with_a_mover_in_the_passing_lane_is_followed(road):
    # a slower car in the passing lane ahead would be caught up during the pass
    objs = world(box("slow", 0, 20.0, 4.0), box("other", 1, 40.0, 4.5))
    d = decide(road(2, exit_x_m=400.0, length_m=400.0), CimEgo(0, 10.0, V), objs, CimState())
    assert d.kind is BehaviorKind.FOLLOW and "blocked by other" in d.reason


# ---- decision 5 -------------------------------------------------------------------------------
def _passing_state() -> CimState:
    return CimState(CimMode.PASS, home_lane=0, target_lane=1, obstacle_id="slow")


def test_mid_pass_mover_speeds_up_abort(road):
    mlr = road(2, exit_x_m=150.0)
    # alongside, the mover now at 9.5 m/s: 0.5 m/s relative leaves no room
    d = decide(mlr, CimEgo(1, 60.0, V), world(box("slow", 0, -2.0, 9.5)), _passing_state())
    assert d.kind is BehaviorKind.ABORT_PASS and d.state.mode is CimMode.ABORT
    assert d.speed_cap_mps == pytest.approx(9.5 - P.abort_speed_margin_mps)


def test_mid_pass_with_room_continues(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    d = decide(mlr, CimEgo(1, 60.0, V), world(box("slow", 0, -2.0, 4.0)), _passing_state())
    assert d.kind is BehaviorKind.PASS and d.signal is TurnSignal.LEFT


def test_abort_pulls_back_behind_once_the_mover_is_ahead(road):
    st = replace(_passing_state(), mode=CimMode.ABORT)
    mlr = road(2, exit_x_m=150.0)
    still = decide(mlr, CimEgo(1, 60.0, 7.0), world(box("slow", 0, 2.0, 10.0)), st)
    assert still.kind is BehaviorKind.ABORT_PASS
    ahead = P.front_m + P.merge_gap_m + 0.1
    back = decide(mlr, CimEgo(1, 70.0, 7.0), world(box("slow", 0, ahead, 10.0)), st)
    assert back.kind is BehaviorKind.CHANGE_LANE and back.target_lane == 0
    assert back.signal is TurnSignal.RIGHT and back.state.mode is CimMode.RETURN


def test_pass_complete_changes_back_in_front(road):
    mlr = road(2, exit_x_m=400.0, length_m=400.0)
    gone = -(P.rear_m + P.return_gap_m) - 4.5 - 0.1  # its front 6.1 m behind the rear bumper
    d = decide(mlr, CimEgo(1, 120.0, V), world(box("slow", 0, gone, 4.0)), _passing_state())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 0
    assert "in front" in d.reason


# ---- decisions 1/2 in progress ----------------------------------------------------------------
def test_avoidance_drives_past_then_returns(road):
    st = CimState(CimMode.AVOID, home_lane=0, target_lane=1, obstacle_id="o")
    mlr = road(2)
    past = decide(mlr, CimEgo(1, 50.0, V), world(box("o", 0, -3.0)), st)
    assert past.kind is BehaviorKind.DRIVE_LANE and "driving past" in past.reason
    done = decide(mlr, CimEgo(1, 70.0, V), world(box("o", 0, -20.0)), st)
    assert done.kind is BehaviorKind.CHANGE_LANE and done.target_lane == 0
    back = decide(mlr, CimEgo(0, 100.0, V), world(), done.state)
    assert back.kind is BehaviorKind.DRIVE_LANE and back.state.mode is CimMode.ROUTE


# ---- decision 6 -------------------------------------------------------------------------------
def _all_blocked(lanes: int = 2) -> tuple[SeenObject, ...]:
    return tuple(box(f"b{k}", k, 15.0) for k in range(lanes))


def test_blocked_while_moving_stops_first(road):
    d = decide(road(2, n_opp=1), CimEgo(0, 10.0, 3.0), world(*_all_blocked()), CimState())
    assert d.kind is BehaviorKind.STOP and "all lanes blocked" in d.reason


def test_blocked_at_rest_backs_up_when_clear_behind(road):
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), world(*_all_blocked()), CimState())
    assert d.kind is BehaviorKind.BACK_UP and d.backup is not None
    assert d.backup.distance_m == P.backup_distance_m and d.state.mode is CimMode.BACK_UP


def test_no_back_up_with_a_car_close_behind(road):
    behind = box("tail", 0, -P.rear_m - 4.0 - 4.5)  # its front 4 m behind the rear bumper
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), world(*_all_blocked(), behind),
               CimState())
    assert d.kind is BehaviorKind.K_TURN  # 2 lanes of 3.66 m: 5.49 m < 12 m


def test_after_back_up_a_lane_found_open(road):
    mlr = road(3, route_lane=0)
    st = CimState(CimMode.BACK_UP)
    objs = world(box("b0", 0, 55.0), box("b1", 1, 55.0), done=True)  # lane 2 free
    d = decide(mlr, CimEgo(0, 10.0, 0.0), objs, st)
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 2
    assert "after backing up" in d.reason


def test_after_back_up_still_blocked_k_turn(darpa_mlr):
    mlr = darpa_mlr("4.1.1", "4.1.7")  # one lane each way, 4.7 m apart
    d = decide(mlr, CimEgo(0, 300.0, 0.0), world(box("b", 0, 12.0)), CimState(backed_up=True))
    assert d.kind is BehaviorKind.K_TURN and d.turnaround is not None
    assert d.turnaround.lateral_m == pytest.approx(4.70, abs=0.01)
    assert d.turnaround.opposing_lane == 1 and d.signal is TurnSignal.LEFT
    assert d.turnaround.space_ahead_m == pytest.approx(12.0 - P.turn_margin_m)
    # kerb to kerb: the centre distance plus half of each lane (3.66 m wide)
    assert d.turnaround.road_width_m == pytest.approx(4.70 + 3.6576, abs=0.01)
    assert d.turnaround.lanes_each_way == 1


@pytest.mark.parametrize(("r_min", "kind"), [(5.49 / 2, BehaviorKind.U_TURN),
                                              (5.49 / 2 + 0.01, BehaviorKind.K_TURN)])
def test_u_turn_rule_two_r_min(road, r_min, kind):
    # one same-direction lane and one opposing: centres 3.66 m apart; scale with 2 lanes
    mlr = road(2, n_opp=1)  # ego lane 0 -> opposing at y = 7.32: 7.32 m
    lat = 2 * 3.66
    p = replace(P, min_turn_radius_m=lat / 2 if kind is BehaviorKind.U_TURN else lat / 2 + 0.01)
    d = decide(mlr, CimEgo(0, 30.0, 0.0), world(*_all_blocked()), CimState(backed_up=True), p)
    assert d.kind is kind
    del r_min


def test_approaching_mover_in_opposing_lane_is_waited_for(road):
    mlr = road(2, n_opp=1)
    coming = box("car", 2, 60.0, -8.0)  # reaches the turn area (25 m) in 35/8 = 4.4 s
    d = decide(mlr, CimEgo(0, 30.0, 0.0), world(*_all_blocked(), coming),
               CimState(backed_up=True))
    assert d.kind is BehaviorKind.WAIT and d.state.mode is CimMode.WAIT
    assert "approaching" in d.reason


def test_distant_approaching_mover_does_not_delay_the_turn(road):
    mlr = road(2, n_opp=1)
    coming = box("car", 2, 25.0 + 8.0 * P.approach_clear_s + 1.0, -8.0)
    d = decide(mlr, CimEgo(0, 30.0, 0.0), world(*_all_blocked(), coming),
               CimState(backed_up=True))
    assert d.kind is BehaviorKind.K_TURN


def test_opposing_mover_gone_past_does_not_delay(road):
    gone = box("car", 2, -P.turn_area_behind_m - 10.0, -8.0)
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), world(*_all_blocked(), gone),
               CimState(backed_up=True))
    assert d.kind is BehaviorKind.K_TURN


def test_a_static_object_in_the_turn_area_is_turned_around_not_waited_for(road):
    """Issue 15.2: a parked car in the turn area is an obstacle for the turnaround planner
    (it picks another turn), not traffic to wait for; a car that stopped there (a mover at
    rest) will leave and is waited for."""
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), world(*_all_blocked(), box("x", 2, 5.0)),
               CimState(backed_up=True))
    assert d.kind in (BehaviorKind.K_TURN, BehaviorKind.U_TURN)
    stopped = SeenObject("x", 2, 5.0, 9.5, 0.0, True)
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), world(*_all_blocked(), stopped),
               CimState(backed_up=True))
    assert d.kind is BehaviorKind.WAIT and "turn area" in d.reason


def test_blocked_without_opposing_lanes_stops(road):
    d = decide(road(2), CimEgo(0, 30.0, 0.0), world(*_all_blocked()), CimState(backed_up=True))
    assert d.kind is BehaviorKind.STOP and "no opposing lane" in d.reason


# ---- decision 7 -------------------------------------------------------------------------------
def test_turnaround_done_requests_reroute_excluding_the_blockage(darpa_mlr):
    mlr = darpa_mlr("4.1.1", "4.1.7")
    turn = decide(mlr, CimEgo(0, 300.0, 0.0), world(box("b", 0, 12.0)),
                  CimState(backed_up=True))
    busy = decide(mlr, CimEgo(1, 300.0, 1.0), world(), turn.state)
    assert busy.kind is BehaviorKind.K_TURN
    done = decide(mlr, CimEgo(1, 300.0, 0.0), world(done=True), turn.state)
    assert done.reroute is not None and done.state.mode is CimMode.REROUTE
    # the blockage is at station 312 of 4.1: its next waypoint (4.1.3 at ~?) is excluded
    poly = mlr[0].polyline
    nxt = next(w for w, s in zip(poly.ids, poly.stations, strict=True) if s >= 312.0)
    assert nxt in done.reroute.waypoints
    assert all(s >= 312.0 - 1e-6 for w, s in zip(poly.ids, poly.stations, strict=True)
               if w in done.reroute.waypoints)


def test_reroute_request_covers_every_same_direction_lane(road):
    mlr = road(2, n_opp=1)
    st = CimState(CimMode.TURNAROUND, blocked_lane=0, blocked_s_m=45.0, turn=BehaviorKind.U_TURN)
    d = decide(mlr, CimEgo(2, 30.0, 0.0), world(done=True), st)
    lanes = {str(w.lane_id) for w in d.reroute.waypoints}
    assert lanes == {"1.1", "1.2"}
    # waypoints every 50 m: the first past 45 m is the one at 50 m, on both lanes
    assert sorted(w.c for w in d.reroute.waypoints) == [2, 2]


def test_opposing_lane_ego_just_follows_route(road):
    d = decide(road(2, n_opp=1), CimEgo(2, 30.0, V), world(), CimState())
    assert d.kind is BehaviorKind.DRIVE_LANE and "opposing" in d.reason


def test_lane_change_length_is_the_one_model():
    """The CIM's lane change is the model's minimal length at its speed (maneuvers'
    lane_change_length with the vehicle of the params), the shortest at any speed at rest."""
    from maneuvers import VehicleParams, lane_change_length

    veh = VehicleParams(min_turn_radius_m=P.min_turn_radius_m, wheelbase_m=P.wheelbase_m,
                        max_lat_accel_mps2=P.max_lat_accel_mps2,
                        max_steer_rate_radps=P.max_steer_rate_radps)
    for v in (0.5, 4.47, 10.0, 15.0):
        want = lane_change_length(v, P.lane_width_m, veh).minimal_m
        assert P.lane_change_m(v) == pytest.approx(want)
        assert P.lane_change_m(-v) == pytest.approx(want)
    assert P.lane_change_m(0.0) == pytest.approx(P.min_lane_change_m)
    assert P.lane_change_m(10.0) > P.lane_change_m(4.47) > P.min_lane_change_m


def test_params_reject_negative_values():
    with pytest.raises(ValueError, match="return_gap_m"):
        CimParams(return_gap_m=-1.0)


def test_back_up_far_enough_for_a_lane_change_to_fit(road):
    # gap 5 m: the change needs 11.3 + 2 m and 2 m stay free behind: back up 15.3 - 5 m
    d = decide(road(2, n_opp=1), CimEgo(0, 40.0, 0.0), world(box("o", 0, P.front_m + 5.0)),
               CimState())
    assert d.kind is BehaviorKind.BACK_UP and d.backup is not None
    want = P.min_lane_change_m + P.obstacle_margin_m + P.backup_clear_m - 5.0
    assert d.backup.distance_m == pytest.approx(want)


def test_wrong_way_mover_in_our_lane_is_gone_around_like_a_static_obstacle(road):
    d = decide(road(2), CimEgo(0, 10.0, V), world(box("ghost", 0, 50.0, -1.2)), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.state.mode is CimMode.AVOID


def test_unconfirmed_object_in_opposing_lane_delays_the_turn(road):
    new = box("new", 2, 40.0, 0.0)
    w = CimWorld(_all_blocked(), V, False, (new,))
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), w, CimState(backed_up=True))
    assert d.kind is BehaviorKind.WAIT and "classified" in d.reason


def test_avoidance_finds_its_obstacle_in_the_next_group(darpa_mlr):
    # regression: the obstacle placed on the home lane's entry of a later MLR group was not
    # found, so the CIM thought it passed and changed back into it
    mlr = darpa_mlr("6.1.1", "6.1.13")  # group 0: 6.1 alone; group 1: 6.2 beside 6.1
    home0 = 0
    st = CimState(CimMode.AVOID, home_lane=home0, target_lane=1, obstacle_id="o")
    home1 = next(i for i in mlr.group(1) if str(mlr[i].lane) == "6.1")
    d = decide(mlr, CimEgo(1, 100.0, V), world(box("o", home1, 5.0)), st)
    assert d.kind is BehaviorKind.DRIVE_LANE and "driving past" in d.reason


def test_a_return_that_stands_behind_a_stationary_object_is_given_up(road):
    """Mid-change back into the home lane 0, stopped behind an object the change was not
    planned for: once the Navigator reports it stalled (stopped_lead_timeout_s at rest
    behind it), the CIM leaves RETURN and decides afresh from the lane it is in; without
    that report it keeps changing back (and stood there for ever)."""
    st = CimState(CimMode.RETURN, target_lane=0, since_s=0.0)
    ego = CimEgo(1, 100.0, 0.0, t_s=30.0)
    debris = box("debris", 0, P.front_m + 1.0, length=1.5)
    keep = decide(road(2), ego, world(debris), st)
    assert keep.kind is BehaviorKind.CHANGE_LANE and keep.state.mode is CimMode.RETURN
    stalled = replace(world(debris), stalled_id="debris")
    out = decide(road(2), ego, stalled, st)
    assert out.state.mode is not CimMode.RETURN
    assert not (out.kind is BehaviorKind.CHANGE_LANE and out.target_lane == 0)


def test_a_stalled_lead_on_no_mlr_lane_is_a_blocker_on_the_car_s_lane(road):
    """The car has stood behind an object on its path for stopped_lead_timeout_s, but the
    object lies on no MLR lane (past the exit, in the turn into a zone: UCFE 1.1.4 -> 61.0.8
    runs through a car parked after 1.1.4): without its gap the CIM saw the lane ahead clear
    for ever; with it the car's lane is blocked there (one lane: stop, then a reroute once it
    has stood stopped_lead_timeout_s)."""
    ego = CimEgo(0, 100.0, 0.0, t_s=30.0)
    blind = replace(world(), stalled_id="parked")
    assert decide(road(1), ego, blind, CimState()).kind is BehaviorKind.DRIVE_LANE
    seen = replace(world(), stalled_id="parked", stalled_gap_m=2.0)
    d = decide(road(1), ego, seen, CimState())
    assert d.kind is BehaviorKind.STOP and d.lead_id == "parked", d.reason
    assert d.state.blocked_s_m == pytest.approx(100.0 + P.front_m + 2.0)
    later = decide(road(1), replace(ego, t_s=30.0 + P.stopped_lead_timeout_s + 0.1), seen,
                   d.state)
    assert later.reroute is not None, later.reason
