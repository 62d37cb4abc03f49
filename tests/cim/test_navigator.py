"""The Navigator's glue with hand-made inputs: run joining and splicing (known lengths and
shifted marks), and the failure path: a lane change that cannot be planned is a safe stop,
retried after ``retry_s``, not every tick."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from maneuvers import VehicleParams
from rndf import LaneId, WaypointId
from ssti_plan.behaviors import BehaviorStatus, failed, join_runs, make_run, splice
from ssti_plan.behaviors.navigator import Navigator
from ssti_plan.drive_plan import DrivePlan, DrivePlanner, Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.path import ReferencePath
from ssti_plan.perception import ObstacleBox
from ssti_plan.routing import RoutePlanner

V = VehicleParams()


def _straight(x0: float, x1: float, mark: Mark | None = None):
    path = ReferencePath.from_points(np.array([[x0, 0.0], [x1, 0.0]]), ds_m=0.5)
    return make_run(path, Gear.DRIVE, 5.0, 2.0, (mark,) if mark else ())


def test_join_runs_adds_lengths_and_shifts_marks():
    a = _straight(0.0, 10.0, Mark(2.0, "lane_change", "a", 8.0, "left"))
    b = _straight(10.0, 25.0, Mark(5.0, "checkpoint", "7"))
    j = join_runs(a, b)
    assert j.path.length_m == pytest.approx(25.0)
    assert len(j.v_cap_mps) == len(j.path.s_m)
    cp = j.marks_of("checkpoint")[0]
    assert cp.s_m == pytest.approx(15.0)
    assert j.marks_of("lane_change")[0].end_s_m == pytest.approx(8.0)


def test_join_runs_refuses_a_gear_change():
    a = _straight(0.0, 10.0)
    path = ReferencePath.from_points(np.array([[10.0, 0.0], [0.0, 0.0]]), ds_m=0.5)
    with pytest.raises(ValueError, match="gears differ"):
        join_runs(a, make_run(path, Gear.REVERSE, 1.0, 2.0))


def test_splice_bridges_a_gap_into_the_plan():
    plan = DrivePlan((_straight(12.0, 30.0, Mark(10.0, "checkpoint", "1")),), None)  # type: ignore[arg-type]
    out = splice([_straight(0.0, 10.0)], plan, None, 5.0, 2.0)  # type: ignore[arg-type]
    (run,) = out.runs
    assert run.path.length_m == pytest.approx(30.0)
    assert run.marks_of("checkpoint")[0].s_m == pytest.approx(22.0)


class _FailingLaneChange:
    def __init__(self) -> None:
        self.calls = 0

    def plan(self, target, ego, obstacles):
        self.calls += 1
        return failed(BehaviorStatus.SOLVER_FAILED, "injected failure")


def _darpa(checkpoint: int, start: WaypointId):
    """Route planner, drive planner, drive plan and MLR of a one-checkpoint DARPA mission."""
    net = rndf.load_builtin("darpa_sample")
    routes = RoutePlanner(net)
    paths = DrivePlanner(net, None, V)
    route = routes.mission([checkpoint], start=start)
    return routes, paths, paths.plan(route), MultiLaneRoute.build(routes.graph, route)


def test_unplannable_lane_change_is_a_safe_stop_retried_after_a_second():
    routes, paths, plan, mlr = _darpa(6, WaypointId(6, 2, 5))
    fake = _FailingLaneChange()
    nav = Navigator(mlr, routes, paths, plan, [6], V, lane_change=fake,  # type: ignore[arg-type]
                    min_track_age_s=0.0)
    p62, _ = paths.lane_path(LaneId(6, 2))
    s0 = p62.project(*paths.node_xy(WaypointId(6, 2, 5))).s_m
    x, y, yaw, _ = p62.sample(s0)
    bx, by, byaw, _ = p62.sample(s0 + 40.0)
    parked = [ObstacleBox("parked", bx, by, byaw, 4.5, 1.8)]
    outs = []
    for k in range(16):  # 1.5 s at 10 Hz, standing still
        outs.append(nav.tick(EgoState(0.1 * k, x, y, yaw, 0.0), parked, 0, False, 0))
    assert outs[0].failed and outs[0].stop_ahead_m == 0.0 and outs[0].plan is None
    assert [e.kind for e in outs[0].events] == ["safe_stop"]
    assert "injected failure" in outs[0].events[0].detail
    assert all(o.failed for o in outs)
    assert fake.calls == 2  # at t = 0 and once more after retry_s = 1 s
    assert math.isclose(nav.active.failed_at_s or 0.0, 1.0, abs_tol=0.051)


def test_reroute_after_a_turnaround_starts_on_the_lane_turned_into():
    # issue 15: the car ends a K-turn on 4.2 with its heading 80 deg off the lane (more than
    # the locator's 60 deg tolerance for both 4.1 and 4.2): the locator places the raw pose
    # on 13.1, 37 m away; the reroute must start on the lane the car turned into
    from ssti_plan.cim import CimMode, CimState
    from ssti_plan.messages import BehaviorKind

    routes, paths, plan, mlr = _darpa(13, WaypointId(4, 1, 5))
    nav = Navigator(mlr, routes, paths, plan, [13], V, min_track_age_s=0.0)
    ego_lane = next(i for i, m in enumerate(mlr.lanes) if m.lane == LaneId(4, 1))
    opp = next(i for i, m in enumerate(mlr.lanes) if m.lane == LaneId(4, 2)
               and m.group == mlr[ego_lane].group)
    p41, _ = paths.lane_path(LaneId(4, 1))
    s5 = p41.project(*paths.node_xy(WaypointId(4, 1, 5))).s_m
    bx, by, byaw, _ = p41.sample(s5 + 40.0)
    barrier = [ObstacleBox("barrier", bx, by, byaw, 2.0, 3.0)]
    p42, _ = paths.lane_path(LaneId(4, 2))
    s = p42.project(*p41.sample(s5 + 25.0)[:2]).s_m
    x, y, yaw42, _ = p42.sample(s)
    nav.state = CimState(CimMode.TURNAROUND, blocked_lane=ego_lane,
                         blocked_s_m=mlr[ego_lane].polyline.project(bx, by).s_m - 1.0,
                         turn=BehaviorKind.K_TURN, since_s=0.0,
                         blocked_since_s=0.0)
    nav.active.key = (BehaviorKind.K_TURN, None, CimMode.TURNAROUND)
    nav._turn_lane = opp
    out = nav.tick(EgoState(30.0, x, y, yaw42 + math.radians(80.0), 0.0), barrier, 5, True, 0)
    kinds = [e.kind for e in out.events]
    assert "reroute" in kinds and out.plan is not None and out.unreachable is None, out.events
    assert nav.mlr is not mlr and nav.exclusion.node_ids()
    # from where the car is, on 4.2 (the raw pose would be placed on 13.1, 37 m away)
    assert nav.mlr[nav.mlr.route_order[0]].lane == LaneId(4, 2)


def test_a_back_up_that_cannot_be_planned_is_skipped_not_retried_for_ever():
    from ssti_plan.cim import CimMode, CimState
    from ssti_plan.messages import BehaviorKind

    routes, paths, plan, mlr = _darpa(13, WaypointId(4, 1, 5))
    nav = Navigator(mlr, routes, paths, plan, [13], V, min_track_age_s=0.0)
    p41, _ = paths.lane_path(LaneId(4, 1))
    s5 = p41.project(*paths.node_xy(WaypointId(4, 1, 5))).s_m
    bx, by, byaw, _ = p41.sample(s5 + 20.0)
    barrier = [ObstacleBox("barrier", bx, by, byaw, 2.0, 3.0)]
    x, y, yaw, _ = p41.sample(s5 + 5.0)
    nav.state = CimState(CimMode.BACK_UP, since_s=0.0, blocked_since_s=0.0)
    nav.active.key = (BehaviorKind.BACK_UP, None, CimMode.BACK_UP)
    nav.active.failed_at_s = 0.0  # the back-up's planning failed at t = 0
    out = nav.tick(EgoState(2.0, x, y, yaw, 0.0), barrier, 0, False, 0)
    assert out.decision is not None and out.decision.kind is not BehaviorKind.BACK_UP
    assert out.decision.state.backed_up


def test_a_reroute_that_keeps_failing_ends_as_unreachable_not_a_wait(monkeypatch):
    # campaign seed 2007 (NQE): a reroute whose plan could not be built ("a route needs at
    # least two nodes") left the CIM in REROUTE, whose decision carried no request: the car
    # stood 316 s to the time limit. Now the request is re-issued, retried after retry_s,
    # and the mission ends as unreachable after max_reroute_failures.
    from ssti_plan.behaviors import navigator as nav_mod
    from ssti_plan.behaviors import navigator_replan, navigator_route_turn
    from ssti_plan.behaviors.reroute import Reroute
    from ssti_plan.cim import CimMode, CimState
    from ssti_plan.routing import NO_EXCLUSION

    calls = []

    def failing(*args, **kwargs):
        calls.append(1)
        return Reroute(False, None, None, None, NO_EXCLUSION, "injected: plan failed")

    for mod in (nav_mod, navigator_replan, navigator_route_turn):  # every reroute fails
        monkeypatch.setattr(mod, "reroute", failing)
    routes, paths, plan, mlr = _darpa(13, WaypointId(4, 1, 5))
    nav = Navigator(mlr, routes, paths, plan, [13], V, min_track_age_s=0.0)
    ego_lane = next(i for i, m in enumerate(mlr.lanes) if m.lane == LaneId(4, 1))
    p41, _ = paths.lane_path(LaneId(4, 1))
    s5 = p41.project(*paths.node_xy(WaypointId(4, 1, 5))).s_m
    x, y, yaw, _ = p41.sample(s5 + 5.0)
    nav.state = CimState(CimMode.REROUTE, since_s=0.0, blocked_lane=ego_lane,
                         blocked_s_m=mlr[ego_lane].polyline.project(x, y).s_m + 20.0,
                         blocked_since_s=0.0)
    outs = [nav.tick(EgoState(0.1 * k, x, y, yaw, 0.0), [], 0, False, 0) for k in range(60)]
    ends = [k for k, o in enumerate(outs) if o.unreachable is not None]
    assert ends, [e.kind for o in outs for e in o.events]
    assert 0.1 * ends[0] <= 3.0 * nav.retry_s + 0.5  # three tries, one per retry_s
    assert len(calls) <= 2 * nav.max_reroute_failures  # two start poses per try
    assert "injected" in outs[ends[0]].unreachable.reason
    kinds = [e.kind for o in outs for e in o.events]
    assert kinds.count("safe_stop") == nav.max_reroute_failures - 1 and "unreachable" in kinds
