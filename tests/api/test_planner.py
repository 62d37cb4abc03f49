"""The Planner facade: loading, routing invariants (hypothesis), config flowing into the
nodes, typed failures, step isolation between Planners."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rndf
from controllers import LeadState
from ssti_plan import Planner
from ssti_plan.api import (
    AccQuery,
    LaneChangeQuery,
    ObjectState,
    PlannerError,
    ProfileQuery,
    TurnaroundQuery,
    WorldState,
)
from ssti_plan.config import default_config

NET = rndf.load_builtin("darpa_sample")
LANE_WPS = [str(w.id) for lane in NET.lanes() for w in lane.waypoints]


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner(map="darpa_sample", mission="darpa_sample_mdf")


def test_load_sources(tmp_path: Path) -> None:
    text = resources.files("rndf").joinpath("data/darpa_sample_rndf_rev1.5.rndf").read_text(
        "utf-8")
    f = tmp_path / "s.rndf"
    f.write_text(text)
    by_name = Planner(map="darpa_sample").map_info()
    by_text = Planner(map=text).map_info()
    by_path = Planner(map=f).map_info()
    assert by_name == by_text == by_path
    assert by_name.lanes == len(list(NET.lanes()))


def test_load_errors(tmp_path: Path) -> None:
    p = Planner()
    with pytest.raises(PlannerError, match="no map loaded") as e:
        p.route("1.1.2", start="1.1.1")
    assert e.value.field == "map"
    with pytest.raises(PlannerError, match="neither a built-in"):
        p.load_map(str(tmp_path / "missing.rndf"))
    text = resources.files("rndf").joinpath("data/darpa_sample_rndf_rev1.5.rndf").read_text(
        "utf-8").splitlines()
    text[23] = "1.1.2 38.875471 oops"
    with pytest.raises(rndf.ParseError) as pe:
        p.load_map("\n".join(text) + "\n", name="bad.rndf")
    assert pe.value.line == 24 and pe.value.file == "bad.rndf"
    p.load_map("darpa_sample")
    with pytest.raises(PlannerError, match="checkpoint 999") as e:
        p.load_mission([1, 999])
    assert e.value.field == "mission"
    with pytest.raises(PlannerError, match="RNDF, not an MDF"):
        p.load_mission("darpa_sample")


def test_route_errors_are_typed(planner: Planner) -> None:
    with pytest.raises(PlannerError) as e:
        planner.route("99.1.1", start="1.1.1")
    assert e.value.field == "goal"
    with pytest.raises(PlannerError) as e:
        planner.route("6.1.3", start="1.1")
    assert e.value.field == "start"
    with pytest.raises(PlannerError) as e:
        planner.route("6.1.3", start="1.1.1", exclude=["1.1.x"])
    assert e.value.field == "exclude"
    none = planner.route("6.1.3", start="1.1.1", exclude=["6.1.3"])
    assert not none.ok and none.route is None and none.reason and none.status == "no_route"


def test_mission_default_start_and_mlr(planner: Planner) -> None:
    m = planner.mission()
    mdf = rndf.load_builtin("darpa_sample_mdf")
    assert m.ok and len(m.route.legs) == len(mdf.checkpoints) - 1
    assert m.route.nodes[0] == NET.checkpoint(mdf.checkpoints[0])
    mlr = planner.mlr()
    assert any(lane.role == "route" for lane in mlr.lanes)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(a=st.sampled_from(LANE_WPS), b=st.sampled_from(LANE_WPS), k=st.floats(0.2, 0.8))
def test_route_and_reroute_invariants(planner: Planner, a: str, b: str, k: float) -> None:
    out = planner.route(b, start=a)
    if not out.ok:
        assert out.reason
        return
    r = out.route
    assert str(r.nodes[0]) == a and str(r.nodes[-1]) == b
    g = planner.routes.graph
    lookup = g.edge_lookup()
    for u, v in zip(r.nodes, r.nodes[1:], strict=False):
        assert (g.index[u], g.index[v]) in lookup  # every step is an edge of the graph
    assert r.cost >= r.length_m - 1e-6  # penalties only add
    if len(r.nodes) < 3:
        return
    blocked = str(r.nodes[max(1, min(len(r.nodes) - 2, int(k * len(r.nodes))))])
    rr = planner.reroute([blocked])
    if rr.ok:
        assert blocked not in {str(n) for n in rr.route.nodes}
        assert rr.route.cost >= r.cost - 1e-6  # excluding can never make it cheaper


def test_routing_config_reaches_the_graph() -> None:
    zero = {"routing.turn_penalty_m": 0.0, "routing.lane_change_penalty_m": 0.0,
            "routing.u_turn_penalty_m": 0.0}
    free = Planner(overrides=zero, map="darpa_sample").route("6.1.3", start="1.1.1").route
    assert math.isclose(free.cost, free.length_m, rel_tol=1e-9)
    dear = Planner(overrides={"routing.turn_penalty_m": 500.0}, map="darpa_sample")
    r = dear.route("6.1.3", start="1.1.1").route
    assert r.cost > free.cost


def test_config_sources(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("acc:\n  time_gap_s: 2.0\nprofile:\n  max_accel_mps2: 5.0\n"
                 "vehicle:\n  max_accel_mps2: 1.0\n")
    p = Planner(f)
    assert p.config.acc.time_gap_s == 2.0
    from ssti_plan.config.adapters import acc_params, profile_limits

    assert acc_params(p.config).time_gap_s == 2.0
    assert profile_limits(p.config).max_accel_mps2 == 1.0  # capped by the vehicle
    q = Planner(default_config(), overrides={"acc.time_gap_s": 1.0})
    assert q.config.acc.time_gap_s == 1.0 and q.config.vehicle == default_config().vehicle


def test_maneuvers_and_controllers(planner: Planner) -> None:
    lc = planner.plan_lane_change(LaneChangeQuery(8.0, 3.5, "left"))
    assert lc.feasible and abs(lc.result.trajectory.y_m[-1] - 3.5) < 0.1
    with pytest.raises(PlannerError) as e:
        planner.plan_lane_change(LaneChangeQuery(float("nan"), 3.5, "left"))
    assert e.value.field == "speed_mps"
    with pytest.raises(PlannerError) as e:
        planner.plan_lane_change(LaneChangeQuery(8.0, 3.5, "up"))
    assert e.value.field == "direction"
    fast = planner.plan_lane_change(LaneChangeQuery(60.0, 3.5, "left"))
    assert not fast.feasible and "max_speed_mps" in fast.result.message
    ta = planner.plan_turnaround(TurnaroundQuery(3.0))
    assert not ta.feasible and ta.reason
    with pytest.raises(PlannerError) as e:
        planner.plan_turnaround(TurnaroundQuery(-1.0))
    assert e.value.field == "road_width_m"
    a = planner.acc(AccQuery(10.0, 0.0, 12.0, LeadState(12.0, 5.0)))
    assert a.accel_cmd_mps2 < 0
    free = planner.acc(AccQuery(10.0, 0.0, 12.0, None))
    assert free.accel_cmd_mps2 > 0
    stop = planner.speed_profile(ProfileQuery("stop", 10.0, distance_m=35.0))
    assert stop.success and abs(stop.distance_m - 35.0) < 0.1
    assert abs(stop.final_state.v_mps) < 1e-6
    up = planner.speed_profile(ProfileQuery("set_speed", 2.0, target_speed_mps=6.0))
    assert abs(up.final_state.v_mps - 6.0) < 1e-6
    with pytest.raises(PlannerError):
        planner.speed_profile(ProfileQuery("hover", 1.0))


def _start_world(p: Planner, v: float, objects=()) -> WorldState:
    x, y, yaw = p.start_pose()
    return WorldState(0.0, x, y, yaw, v, objects=tuple(objects))


def test_step_follows_and_sessions_do_not_leak() -> None:
    a = Planner(map="darpa_sample")
    b = Planner(map="darpa_sample")
    fresh = Planner(map="darpa_sample")
    for p in (a, b, fresh):
        assert p.route("1.2.6", start="1.2.1").ok
        p.start_drive()
    w = _start_world(a, 5.0)
    lead = ObjectState("car", w.x_m + 12.0 * math.cos(w.yaw_rad),
                       w.y_m + 12.0 * math.sin(w.yaw_rad), w.yaw_rad)
    ra = a.step(WorldState(**{**w.__dict__, "objects": (lead,)}))
    # a parked car 12 m ahead: the CIM (executed by step) stops for it, the lead is the car
    assert ra.behavior == "stop" and ra.decision == "stop", (ra.behavior, ra.decision_reason)
    assert ra.lead_id == "car" and ra.command.accel_mps2 < 0
    # b's first step equals a fresh planner's first step: nothing leaked from a
    rb = b.step(w)
    rf = fresh.step(w)
    assert rb == rf
    assert rb.behavior == "drive" and rb.lead_id is None
    with pytest.raises(PlannerError) as e:
        b.step(WorldState(0.1, float("nan"), 0.0, 0.0, 1.0))
    assert e.value.field == "x_m"


def test_step_drives_to_the_finish() -> None:
    """A kinematic closed loop on the caller's side reaches the end of a short route."""
    p = Planner(map="darpa_sample")
    assert p.route("1.2.6", start="1.2.3").ok
    p.start_drive()
    w = _start_world(p, 0.0)
    x, y, yaw, v, t, dt = w.x_m, w.y_m, w.yaw_rad, 0.0, 0.0, 0.05
    wb = p.vehicle.wheelbase_m
    done = False
    for _ in range(4000):
        out = p.step(WorldState(t, x, y, yaw, v, dt_s=dt))
        if out.done:
            done = True
            break
        c = out.command
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += v / wb * math.tan(c.steer_rad) * dt
        v = max(v + c.accel_mps2 * dt, 0.0)
        t += dt
    assert done
    end = NET.waypoint(rndf.WaypointId.parse("1.2.6"))
    assert math.dist((x, y), (end.x_m, end.y_m)) < 6.0


def test_step_reports_the_cim_decision() -> None:
    p = Planner(map="darpa_sample")
    assert p.route("1.2.6", start="1.2.1").ok
    x, y, yaw = p.start_pose()
    clear = p.step(WorldState(0.0, x, y, yaw, 5.0))
    assert clear.decision == "drive_lane" and clear.cim_mode == "route"
    parked = ObjectState("parked-car", x + 20.0 * math.cos(yaw), y + 20.0 * math.sin(yaw), yaw)
    blocked = p.step(WorldState(0.1, x, y, yaw, 5.0, objects=(parked,)))
    assert blocked.decision != "drive_lane" and "parked-car" in blocked.decision_reason
    beside = ObjectState("beside", x + 20.0 * math.cos(yaw) - 30.0 * math.sin(yaw),
                         y + 20.0 * math.sin(yaw) + 30.0 * math.cos(yaw), yaw)
    q = Planner(map="darpa_sample")
    q.route("1.2.6", start="1.2.1")
    far = q.step(WorldState(0.0, x, y, yaw, 5.0, objects=(beside,)))
    assert far.decision == "drive_lane"  # an object 30 m to the side is on no MLR lane


def test_step_reports_an_unreachable_goal_and_holds() -> None:
    """When the Navigator finds no route around the blocked points, step says so (behavior
    "unreachable", done, the sentence naming the leg and the exclusions) and holds the car."""
    from ssti_plan.api import WorldState
    from ssti_plan.behaviors.navigator import Unreachable

    p = Planner(map="darpa_sample", mission="darpa_sample_mdf")
    x, y, yaw = p.start_pose()
    first = p.step(WorldState(0.0, x, y, yaw, 0.0))
    assert first.behavior != "unreachable" and not first.unreachable and not first.done
    assert p._drive is not None
    p._drive.pipeline.unreachable = Unreachable(0, "4.2.3", "4.2.7", 2, ("4.1.4", "4.2.4"),
                                                "the goal is excluded", 1.0)
    r = p.step(WorldState(0.1, x, y, yaw, 0.0))
    assert r.behavior == "unreachable" and r.done and r.command.accel_mps2 < 0
    assert "4.1.4" in r.unreachable and "leg 0" in r.unreachable
