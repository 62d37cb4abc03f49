"""The slow return (decision 2, "slow down when too short"): a stationary obstacle shortly
before the exit, with no room to come back at speed, is passed slowly and the car changes back
at the highest speed whose lane change fits before the exit; with no room even slowly it is a
blockage. And a detour becomes a slow return once the obstacle, seen from beside, turns out
shorter than it looked from behind (surprise seed 9015: a 1 m box first taken for 4.5 m).

The synthetic straight road (stations = x, tests/cim/conftest.py): lane 0 is the route's exit
lane (exit abreast ``exit_x_m``), lane 1 the passing lane on its left."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.cim import CimEgo, CimMode, CimParams, CimState, CimWorld, SeenObject, decide
from ssti_plan.cim.candidate import slow_return
from ssti_plan.messages import BehaviorKind

P = CimParams()
V = 10.0  # desired speed [m/s]
#: the time the wheels take from one lock to the other [s]: the slow return leaves room for
#: the distance driven meanwhile before the exit
SWING_S = 2.0 * math.atan(P.wheelbase_m / P.min_turn_radius_m) / P.max_steer_rate_radps


def change_m(v: float, back: int = 1) -> float:
    """What a slow return at ``v`` needs beyond its start: the changes and the swing."""
    return back * P.lane_change_m(v) + v * SWING_S


def box(id_: str, lane: int, s_back: float, length: float = 4.5) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + length, 0.0, False)


def world(*objs: SeenObject) -> CimWorld:
    return CimWorld(tuple(objs), V, False)


def test_room_at_speed_needs_no_slow_return(road):
    # ego at x = 10, obstacle 30 m ahead (x 40-44.5), exit far away
    d = decide(road(2, exit_x_m=190.0), CimEgo(0, 10.0, V), world(box("o", 0, 30.0)),
               CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 1
    assert d.state.return_speed_mps is None and d.speed_cap_mps is None


def test_room_only_slowly_is_a_slow_return_at_the_fastest_speed_that_fits(road):
    # at speed the change back needs 34.5 + 1 + 6 + 29.1 = 70.6 m of the 52 m to the exit
    # (x = 62); slowly it needs 36.5 m and a change of at most 52 - 2 - 36.5 = 13.5 m
    obj = box("o", 0, 30.0)
    d = decide(road(2, exit_x_m=62.0), CimEgo(0, 10.0, V), world(obj), CimState())
    assert d.kind is BehaviorKind.CHANGE_LANE and d.target_lane == 1, d.reason
    v = d.state.return_speed_mps
    assert v is not None and P.slow_return_min_mps <= v < V
    assert d.speed_cap_mps == v and "coming back slowly" in d.reason
    free = 52.0 - P.slow_exit_margin_m - (obj.s_front_m + P.rear_m + P.static_return_gap_m)
    assert change_m(v) <= free < change_m(v + 0.1)  # the fastest that fits


def test_no_room_even_slowly_is_no_slow_return(road):
    # 40 m to the exit: 36.5 m to the return's start leave 1.5 m, less than any change. The
    # passing lane goes on past the exit and there is no opposing lane: the detour (decision
    # 6a); with an opposing lane to turn into, a blockage
    d = decide(road(2, exit_x_m=50.0), CimEgo(0, 10.0, V), world(box("o", 0, 30.0)),
               CimState())
    assert "not enough room" in d.reason and d.state.return_speed_mps is None
    assert d.kind is BehaviorKind.CHANGE_LANE and d.state.detour, d.reason
    d = decide(road(2, n_opp=1, exit_x_m=50.0), CimEgo(0, 10.0, V),
               world(box("o", 0, 30.0)), CimState())
    assert "not enough room" in d.reason and d.kind is not BehaviorKind.CHANGE_LANE, d.reason


def _avoiding(return_speed: float | None, detour: bool = False) -> CimState:
    return CimState(CimMode.AVOID, home_lane=0, target_lane=1, obstacle_id="o",
                    return_speed_mps=return_speed, detour=detour, blocked_lane=0 if detour
                    else None, blocked_lanes=(0,) if detour else ())


def test_slow_return_drives_past_at_its_speed_and_changes_back_nearer_the_obstacle(road):
    mlr = road(2, exit_x_m=80.0)
    # the obstacle's front 3 m behind the rear axle: the rear bumper 2 m past it, more than
    # the slow return's 1 m, less than the 6 m of a return at speed
    obj = box("o", 0, -7.5)
    ego = CimEgo(1, 50.0, 2.0)
    at_speed = decide(mlr, ego, world(obj), _avoiding(None))
    assert at_speed.kind is BehaviorKind.DRIVE_LANE and "driving past" in at_speed.reason
    slow = decide(mlr, ego, world(obj), _avoiding(2.0))
    assert slow.kind is BehaviorKind.CHANGE_LANE and slow.target_lane == 0, slow.reason
    assert slow.state.mode is CimMode.RETURN and slow.speed_cap_mps == slow.state.return_speed_mps
    assert slow.state.return_speed_mps is not None
    # beside the obstacle: driving past, capped
    beside = decide(mlr, ego, world(box("o", 0, -2.0)), _avoiding(2.0))
    assert beside.kind is BehaviorKind.DRIVE_LANE and beside.speed_cap_mps is not None


def test_the_return_in_progress_keeps_the_slow_speed(road):
    st_ = CimState(CimMode.RETURN, target_lane=0, return_speed_mps=1.8)
    d = decide(road(2, exit_x_m=80.0), CimEgo(1, 60.0, 1.8), world(), st_)
    assert d.kind is BehaviorKind.CHANGE_LANE and d.speed_cap_mps == 1.8


def test_a_detour_becomes_a_slow_return_when_the_obstacle_turns_out_short(road):
    mlr = road(2, exit_x_m=62.0)
    # beside the obstacle (1 m long now, x 40-41), 24 m before the exit
    obj = box("o", 0, 2.0, length=1.0)
    d = decide(mlr, CimEgo(1, 38.0, 3.0), world(obj), _avoiding(None, detour=True))
    assert d.kind is BehaviorKind.DRIVE_LANE and "driving past" in d.reason, d.reason
    assert not d.state.detour and d.state.return_speed_mps is not None
    assert d.speed_cap_mps == d.state.return_speed_mps


def test_a_detour_stays_one_when_the_car_cannot_slow_down_in_time(road):
    mlr = road(2, exit_x_m=53.0)
    obj = box("o", 0, 2.0, length=1.0)
    # 12 m/s, 5 m before the return would start: it cannot come down to 1-2 m/s
    d = decide(mlr, CimEgo(1, 38.0, 12.0), world(obj), _avoiding(None, detour=True))
    assert d.state.detour and d.state.return_speed_mps is None, d.reason
    assert d.speed_cap_mps is None


@settings(max_examples=200, deadline=None)
@given(s_back=st.floats(0.0, 60.0), length=st.floats(0.5, 6.0), room=st.floats(0.0, 120.0),
       v_max=st.floats(0.0, 25.0), back=st.integers(1, 3))
def test_slow_return_fits_and_is_the_fastest_in_its_bounds(s_back: float, length: float,
                                                             room: float, v_max: float,
                                                             back: int) -> None:
    obj = box("o", 0, s_back, length)
    out = slow_return(obj, back, room, v_max, P)
    past = obj.s_front_m + P.rear_m + P.static_return_gap_m
    free = room - P.slow_exit_margin_m - past
    if out is None:
        assert change_m(P.slow_return_min_mps, back) > free
        return
    need, v = out
    assert P.slow_return_min_mps <= v <= max(v_max, P.slow_return_min_mps) + 1e-9
    assert need == pytest.approx(past + change_m(v, back))
    assert need <= room - P.slow_exit_margin_m + 1e-9
    if v + 0.1 <= v_max:  # 0.1 m/s faster would not fit
        assert change_m(v + 0.1, back) > free - 1e-9
    # more room never makes it slower
    more = slow_return(obj, back, room + 5.0, v_max, P)
    assert more is not None and more[1] >= v - 1e-9


def test_slow_return_of_a_short_box_before_the_exit() -> None:
    # a 1 m box seen from beside, 20 m of lane from its front to the exit: back at 1-2.5 m/s
    obj = box("o", 0, 0.0, length=1.0)
    out = slow_return(obj, 1, 1.0 + 20.0, 4.47, P)
    assert out is not None and 1.0 <= out[1] <= 2.5, out
    assert math.isclose(out[0], 1.0 + P.rear_m + P.static_return_gap_m + change_m(out[1]))
    # as it looked from behind (4.5 m long), no slow return fits
    assert slow_return(box("o", 0, 0.0, length=4.5), 1, 1.0 + 20.0, 4.47, P) is None
    # seed 9015's place, 16.3 m from its front to the exit: no room even at 1 m/s (11.3 m of
    # change, 1.25 m of swing, 1 m overhang, 1 m gap and 2 m margin: 16.5 m)
    assert slow_return(obj, 1, 1.0 + 16.3, 4.47, P) is None
