"""The observe adapter against hand-computed placements, and invariants of ``decide`` on
random scenes (hypothesis)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ssti_plan.cim import (
    CimEgo,
    CimMode,
    CimParams,
    CimState,
    CimWorld,
    SeenObject,
    decide,
    locate_ego,
    observe,
)
from ssti_plan.messages import BehaviorKind, TurnSignal
from ssti_plan.perception import ObstacleBox

P = CimParams()


def test_observe_places_a_box_in_its_lane_only(road):
    mlr = road(2, n_opp=1)
    ego = CimEgo(0, 10.0, 5.0)
    w = observe(mlr, ego, [ObstacleBox("p", 40.0, 0.0, 0.0, 4.5, 1.8)], P, 10.0)
    assert [(o.id, o.lane) for o in w.objects] == [("p", 0)]
    o = w.objects[0]
    assert o.s_back_m == pytest.approx(27.75) and o.s_front_m == pytest.approx(32.25)
    assert o.speed_mps == 0.0 and not o.moving


def test_observe_straddling_box_is_in_both_lanes(road):
    mlr = road(2)
    w = observe(mlr, CimEgo(0, 0.0, 0.0), [ObstacleBox("s", 30.0, 1.83, 0.0, 4.5, 1.8)], P, 10.0)
    assert sorted(o.lane for o in w.objects) == [0, 1]


def test_observe_opposing_mover_speed_is_negative_in_route_coordinates(road):
    mlr = road(2, n_opp=1)
    car = ObstacleBox("c", 80.0, 2 * 3.66, math.pi, 4.5, 1.8, vx_mps=-6.0)
    w = observe(mlr, CimEgo(0, 20.0, 0.0), [car], P, 10.0)
    (o,) = w.objects
    assert o.lane == 2 and o.moving
    assert o.speed_mps == pytest.approx(-6.0)
    assert o.s_back_m == pytest.approx(60.0 - 2.25)


def test_locate_ego_in_the_passing_lane(road):
    mlr = road(2)
    found = locate_ego(mlr, 50.0, 3.5, 0.0, 4.0, 1.0, group=0)
    assert found is not None and found.group == 0
    e = found.ego
    assert e.lane == 1 and e.s_m == pytest.approx(50.0)


objects = st.lists(st.tuples(st.integers(0, 4), st.floats(-40.0, 90.0), st.floats(-10.0, 12.0),
                             st.booleans()), max_size=6)
modes = st.sampled_from(list(CimMode))


@settings(max_examples=150, deadline=None)
@given(objs=objects, mode=modes, v=st.floats(0.0, 12.0), s=st.floats(0.0, 190.0),
       lane=st.integers(0, 2), done=st.booleans())
def test_decide_is_total_and_consistent(road, objs, mode, v, s, lane, done):
    mlr = road(3, n_opp=2, route_lane=1)
    seen = tuple(SeenObject(f"o{i}", ln, sb, sb + 4.5, sp if mv else 0.0, mv)
                 for i, (ln, sb, sp, mv) in enumerate(objs))
    state = CimState(mode, home_lane=1, target_lane=0 if lane != 0 else 2, obstacle_id="o0",
                     blocked_lane=1, blocked_s_m=100.0, turn=BehaviorKind.K_TURN)
    d = decide(mlr, CimEgo(lane, s, v), CimWorld(seen, 10.0, done), state)
    assert d.reason
    if d.kind in (BehaviorKind.CHANGE_LANE,) or (d.kind is BehaviorKind.PASS
                                                  and d.lane_change is not None):
        assert d.lane_change is not None and d.signal is not TurnSignal.OFF
        assert d.target_lane in mlr.same_direction(lane)
        assert d.lane_change.end_s_m > d.lane_change.start_s_m - 1e-9 or d.lane_change.count
    if d.kind is BehaviorKind.BACK_UP and mode is not CimMode.BACK_UP:  # the order itself
        assert d.backup is not None and d.backup.distance_m > 0
    if d.kind in (BehaviorKind.U_TURN, BehaviorKind.K_TURN) and d.state.mode is not mode:
        assert d.turnaround is not None
    if d.speed_cap_mps is not None:
        assert d.speed_cap_mps >= 0.0


def test_an_ego_before_its_lane_sees_what_stands_at_the_lane_start_ahead(road):
    # campaign seed 3195: the car stood 9 m before lane 5.1 (in the intersection) behind a
    # closure at the lane's start; its station was clamped to the lane's start, the closure
    # seen "abreast" it and the lane ahead clear for ever
    mlr = road(2, n_opp=1)
    barrier = ObstacleBox("b", 1.0, 0.0, 0.0, 1.0, 3.0)
    w = observe(mlr, CimEgo(0, -9.0, 0.0), [barrier], P, 10.0)
    by_lane = {o.lane: o for o in w.objects}
    assert by_lane[0].s_back_m == pytest.approx(9.5) and by_lane[0].s_front_m == \
        pytest.approx(10.5)
    # and on the ego's own lane from its start the same box is where it was
    w0 = observe(mlr, CimEgo(0, 0.0, 0.0), [barrier], P, 10.0)
    assert {o.lane: o for o in w0.objects}[0].s_back_m == pytest.approx(0.5)
