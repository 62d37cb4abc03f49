"""Issue 15 (decisions 6-7 with an end): every waiting state of a blockage has a timeout and a
next step, the part of a closure in the opposing lane is the blockage itself, and a stopped
"lead" the ego has stood behind too long is a blockage. Pure ``decide`` on the synthetic
road (stations = x)."""

from __future__ import annotations

import pytest

from ssti_plan.cim import CimEgo, CimMode, CimParams, CimState, CimWorld, SeenObject, decide
from ssti_plan.cim.decide import GAP_WAIT_SLACK_M
from ssti_plan.messages import BehaviorKind

P = CimParams()
V = 10.0


def box(id_: str, lane: int, s_back: float, speed: float = 0.0, moving: bool | None = None,
        length: float = 1.0) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + length, speed,
                      speed != 0.0 if moving is None else moving)


def test_one_lane_no_opposing_lane_asks_for_a_route_once_the_blockage_has_stood(road):
    # nowhere to change, nowhere to turn: no back-up, no endless STOP; once the blockage has
    # stood stopped_lead_timeout_s (a car stopped in traffic goes on: campaign seed 3189) the
    # reroute request names the blocked point (the first waypoint past it at 50 + 15 m)
    objs = CimWorld((box("b", 0, 15.0),), V)
    first = decide(road(1), CimEgo(0, 50.0, 0.0), objs, CimState())
    assert first.kind is BehaviorKind.STOP and first.reroute is None, first.reason
    assert first.state.mode is CimMode.ROUTE and first.state.blocked_since_s == 0.0
    early = decide(road(1), CimEgo(0, 50.0, 0.0, t_s=P.stopped_lead_timeout_s - 0.1), objs,
                   first.state)
    assert early.reroute is None
    d = decide(road(1), CimEgo(0, 50.0, 0.0, t_s=P.stopped_lead_timeout_s), objs, early.state)
    assert d.kind is BehaviorKind.STOP and d.state.mode is CimMode.REROUTE
    assert d.reroute is not None and [str(w) for w in d.reroute.waypoints] == ["1.1.3"]
    assert "no opposing lane" in d.reason


def test_several_lanes_blocked_no_opposing_lane_reroutes_after_backing_up(road):
    objs = CimWorld((box("b0", 0, 15.0), box("b1", 1, 15.0)), V)
    d = decide(road(2), CimEgo(0, 30.0, 0.0), objs, CimState(backed_up=True))
    assert d.state.mode is CimMode.REROUTE and d.reroute is not None
    assert {str(w.lane_id) for w in d.reroute.waypoints} == {"1.1", "1.2"}


def test_closure_part_in_the_opposing_lane_is_not_waited_for(road):
    # a barrier across both directions: its half in the opposing lane stands abreast the
    # blockage, it is the blockage itself: turn (the turn area ends before it)
    objs = CimWorld((box("b0", 0, 15.0), box("b1", 1, 15.0), box("b2", 2, 15.0)), V)
    d = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0), objs, CimState(backed_up=True))
    assert d.kind in (BehaviorKind.K_TURN, BehaviorKind.U_TURN), d.reason
    assert d.turnaround is not None
    assert d.turnaround.space_ahead_m <= 15.0 - P.turn_margin_m + 1e-9


def test_wait_ends_after_the_blocked_timeout(road):
    # a car stopped in the turn area, before the blockage: wait, but not for ever
    objs = CimWorld((box("b0", 0, 15.0), box("b1", 1, 15.0),
                     SeenObject("x", 2, 3.0, 7.5, 0.0, True)), V)
    st = CimState(backed_up=True)
    first = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0, t_s=100.0), objs, st)
    assert first.kind is BehaviorKind.WAIT
    later = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0, t_s=100.0 + P.blocked_timeout_s
                                            - 1.0), objs, first.state)
    assert later.kind is BehaviorKind.WAIT
    end = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0, t_s=100.0 + P.blocked_timeout_s
                                          + 0.5), objs, later.state)
    assert end.state.mode is CimMode.REROUTE and end.reroute is not None
    assert "blocked_timeout_s" in end.reason and end.state.blocked_since_s is not None


def test_back_up_and_turnaround_that_never_finish_are_taken_as_done(road):
    objs = CimWorld((box("b0", 0, 15.0), box("b1", 1, 15.0)), V)
    backing = CimState(CimMode.BACK_UP, since_s=0.0, blocked_lane=0, blocked_s_m=45.0,
                       blocked_since_s=0.0)
    still = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0, t_s=10.0), objs, backing)
    assert still.kind is BehaviorKind.BACK_UP
    over = decide(road(2, n_opp=1), CimEgo(0, 30.0, 0.0, t_s=P.maneuver_timeout_s + 1.0),
                  objs, backing)
    assert over.kind is not BehaviorKind.BACK_UP
    turning = CimState(CimMode.TURNAROUND, since_s=0.0, blocked_lane=0, blocked_s_m=45.0,
                       turn=BehaviorKind.K_TURN)
    over = decide(road(2, n_opp=1), CimEgo(2, 30.0, 0.0, t_s=P.maneuver_timeout_s + 1.0),
                  CimWorld((), V), turning)
    assert over.state.mode is CimMode.REROUTE and over.reroute is not None


def test_a_stalled_lead_is_a_blockage(road):
    # a "mover" standing still just under the static threshold would be followed; once the
    # Navigator reports the ego stalled behind it, it is gone around or declared blocked
    lead = box("lead", 0, 6.0, speed=0.6, moving=True)
    follow = decide(road(1, n_opp=1), CimEgo(0, 30.0, 0.0), CimWorld((lead,), V), CimState())
    assert follow.kind is BehaviorKind.FOLLOW
    stalled = CimWorld((lead,), V, stalled_id="lead")
    d = decide(road(1, n_opp=1), CimEgo(0, 30.0, 0.0), stalled, CimState())
    assert d.kind in (BehaviorKind.BACK_UP, BehaviorKind.K_TURN, BehaviorKind.U_TURN), d.reason
    assert d.state.blocked_since_s == 0.0


def _alongside(id_: str, lane: int, speed: float, s_back: float = 9.0) -> SeenObject:
    """A car in the next lane just ahead of the ego's front bumper (its rear ``s_back`` from
    the ego's rear axle): pulling away, its gap is accepted, but it stands in the stretch the
    change would use."""
    return SeenObject(id_, lane, s_back, s_back + 4.5, speed, speed != 0.0)


def test_a_car_driving_beside_the_obstacle_is_waited_for_not_a_blockage(road):
    """External CommonRoad seeds: a parked car ahead, a car driving by in the next lane. The
    lane was read "blocked by" that car, every lane blocked, and the car backed up 6-13 m for
    a car going past; now its lane waits for the gap (the lane crossed to a further one too)."""
    for n, ahead in ((2, 15.0), (3, 15.0), (2, 30.0)):
        objs = (box("parked", 0, ahead), _alongside("by", 1, 7.0))
        d = decide(road(n), CimEgo(0, 50.0, 0.0), CimWorld(objs, V), CimState())
        assert d.kind is BehaviorKind.FOLLOW and "waiting for a gap" in d.reason, d.reason
        assert d.backup is None and d.reroute is None
        assert "blocked by by" not in d.reason and "has by" not in d.reason.replace(
            "has the mover by", ""), d.reason
        # it waits where the change still fits in front of the parked car (driving up to
        # it, the car stood too close to change and backed up, external seed 2)
        room = P.min_lane_change_m + P.obstacle_margin_m + GAP_WAIT_SLACK_M
        assert d.stop_ahead_m == pytest.approx(max(ahead - P.front_m - room, 0.0))


def test_a_stopped_car_beside_the_obstacle_still_blocks_its_lane(road):
    objs = CimWorld((box("parked", 0, 15.0), _alongside("stopped", 1, 0.0)), V)
    d = decide(road(2), CimEgo(0, 50.0, 0.0), objs, CimState())
    assert d.kind in (BehaviorKind.STOP, BehaviorKind.BACK_UP), d.reason
    assert "all lanes blocked" in d.reason and "blocked by stopped" in d.reason, d.reason
