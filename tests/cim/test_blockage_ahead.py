"""Blockages the CIM must see before it is too late (issue 15.1): a road blocked just after
the exit the route turns at is seen before turning in; an object past the point where the
route leaves a road is not on the way."""

from __future__ import annotations

import math
from dataclasses import replace

from rndf import LaneId, WaypointId
from ssti_plan.cim import CimEgo, CimParams, CimState, decide, observe
from ssti_plan.cim.entry import ENTRY_CLEAR_S
from ssti_plan.messages import BehaviorKind
from ssti_plan.perception import ObstacleBox

P = CimParams()


def _box(planner, lane: str, s_m: float, bid: str = "barrier", v_mps: float = 0.0):
    poly = planner.graph.lanes.polyline(LaneId(*map(int, lane.split("."))))
    x, y = poly.point_at(s_m)
    x1, y1 = poly.point_at(s_m + 1.0)
    yaw = math.atan2(y1 - y, x1 - x)
    return ObstacleBox(bid, x, y, yaw, 1.0, 3.0, v_mps * math.cos(yaw), v_mps * math.sin(yaw))


def _ego(mlr, to_exit_m: float, v_mps: float) -> CimEgo:
    j = mlr.route_lane(0)
    ml = mlr[j]
    return CimEgo(j, ml.exit_s_m - ml.heading_sign * to_exit_m, v_mps, 10.0)


def test_a_barrier_just_after_the_exit_is_seen_before_turning_in(darpa_mlr, darpa_planner):
    """DARPA sample: 10.2.3 -> 4.2.3 turns left 10.2.4 -> 4.2.1. A barrier 8 m into 4.2: on
    the approach the car stops before the exit; at rest it asks for a route avoiding 4.2."""
    mlr = darpa_mlr("10.2.3", "4.2.3")
    tracks = [_box(darpa_planner, "4.2", 8.0)]
    moving = _ego(mlr, 30.0, 6.0)
    world = observe(mlr, moving, tracks, P, 10.0)
    assert [o.id for o in world.next_entry] == ["barrier"]
    assert 5.0 < world.next_entry[0].s_back_m < 9.0  # from the entry of 4.2
    assert world.in_lane(moving.lane) == ()  # not on the lane the car is on
    d = decide(mlr, moving, world, CimState(), P)
    assert d.kind is BehaviorKind.STOP and "after the exit" in d.reason
    assert d.stop_ahead_m is not None and 0.0 <= d.stop_ahead_m < 30.0 - P.front_m
    at_rest = _ego(mlr, 8.0, 0.0)
    d = decide(mlr, at_rest, observe(mlr, at_rest, tracks, P, 10.0), d.state, P)
    # at rest it first waits for the blockage to clear (a stopped car may go again) ...
    assert d.kind is BehaviorKind.STOP and "wait for it to clear" in d.reason
    assert d.reroute is None
    later = replace(at_rest, t_s=at_rest.t_s + P.entry_wait_s - 1.0)
    d = decide(mlr, later, observe(mlr, later, tracks, P, 10.0), d.state, P)
    assert d.reroute is None
    # ... then asks for a route avoiding 4.2
    late = replace(at_rest, t_s=at_rest.t_s + P.entry_wait_s + 0.1)
    d = decide(mlr, late, observe(mlr, late, tracks, P, 10.0), d.state, P)
    assert d.reroute is not None and WaypointId(4, 2, 2) in d.reroute.waypoints
    assert "strand" in d.reason


def test_a_blocked_entry_that_clears_while_waiting_is_driven_into(darpa_mlr, darpa_planner):
    """A stopped car 8 m into 4.2 that drives off while the ego waits before the exit: no
    reroute, and the wait starts afresh at the next blocked entry."""
    mlr = darpa_mlr("10.2.3", "4.2.3")
    tracks = [_box(darpa_planner, "4.2", 8.0)]
    at_rest = _ego(mlr, 8.0, 0.0)
    d = decide(mlr, at_rest, observe(mlr, at_rest, tracks, P, 10.0), CimState(), P)
    assert d.kind is BehaviorKind.STOP and d.state.entry_wait_since_s == at_rest.t_s
    gone = replace(at_rest, t_s=at_rest.t_s + 10.0)
    d = decide(mlr, gone, observe(mlr, gone, [], P, 10.0), d.state, P)
    assert d.kind is BehaviorKind.DRIVE_LANE and d.reroute is None
    # the wait is forgotten once the road has looked clear for ENTRY_CLEAR_S (a track that
    # flickers for a tick does not restart it: the blocked tick after keeps the old start)
    assert d.state.entry_wait_since_s == at_rest.t_s
    flicker = replace(gone, t_s=gone.t_s + 0.5)
    d2 = decide(mlr, flicker, observe(mlr, flicker, tracks, P, 10.0), d.state, P)
    assert d2.kind is BehaviorKind.STOP and d2.state.entry_wait_since_s == at_rest.t_s
    later = replace(gone, t_s=gone.t_s + ENTRY_CLEAR_S + 0.1)
    d = decide(mlr, replace(gone, t_s=gone.t_s + 0.1), observe(mlr, gone, [], P, 10.0),
               d.state, P)
    d = decide(mlr, later, observe(mlr, later, [], P, 10.0), d.state, P)
    assert d.kind is BehaviorKind.DRIVE_LANE and d.state.entry_wait_since_s is None


def test_the_entry_is_open_when_the_object_is_further_in_or_moving(darpa_mlr, darpa_planner):
    mlr = darpa_mlr("10.2.3", "4.2.3")
    ego = _ego(mlr, 20.0, 5.0)
    for tracks in ([_box(darpa_planner, "4.2", 28.0)],  # room to stop behind it in 4.2
                   [_box(darpa_planner, "4.2", 8.0, "car", v_mps=4.0)]):  # a car driving on
        d = decide(mlr, ego, observe(mlr, ego, tracks, P, 10.0), CimState(), P)
        assert not (d.kind is BehaviorKind.STOP and "after the exit" in d.reason), d.reason


def test_an_object_past_the_exit_of_the_road_is_not_on_the_way(darpa_mlr, darpa_planner):
    """The route leaves 10.2 at 10.2.4; a barrier on 10.2 past it does not block the car."""
    mlr = darpa_mlr("10.2.3", "4.2.3")
    j = mlr.route_lane(0)
    ml = mlr[j]
    ego = _ego(mlr, 40.0, 5.0)
    past = _box(darpa_planner, str(ml.lane), ml.exit_s_m + 10.0)
    before = _box(darpa_planner, str(ml.lane), ml.exit_s_m - 15.0, "before")
    world = observe(mlr, ego, [past, before], P, 10.0)
    assert [o.id for o in world.in_lane(j)] == ["before"]


def test_the_reroute_excludes_only_the_lanes_that_are_really_blocked(road):
    """A barrier in the right lane too close to change out of it, the left lane free: the
    route around it may use the left lane (only the right lane's waypoint is excluded); a
    closure across both excludes both."""
    from ssti_plan.cim import SeenObject

    def reroute_after(objs):
        d = decide(road(2), CimEgo(0, 30.0, 0.0, 5.0), _world(objs), CimState(backed_up=True), P)
        assert d.reroute is not None, d.reason
        return {(w.a, w.b) for w in d.reroute.waypoints}

    def _world(objs):
        from ssti_plan.cim import CimWorld

        return CimWorld(tuple(objs), 10.0)

    one = SeenObject("b", 0, 6.0, 7.0, 0.0, False)
    assert reroute_after([one]) == {(1, 1)}
    both = [one, SeenObject("c", 1, 6.0, 7.0, 0.0, False)]
    assert reroute_after(both) == {(1, 1), (1, 2)}
