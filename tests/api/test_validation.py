"""The Python API's boundary (issue 14.7): every bad value raises PlannerError naming the
field, never another exception from deep inside (GEOS, OverflowError, a solver, numpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers import LeadState
from maneuvers import Box
from ssti_plan.api import (
    AccQuery,
    LaneChangeQuery,
    ObjectState,
    Planner,
    PlannerError,
    ProfileQuery,
    TurnaroundQuery,
    WorldState,
)
from ssti_plan.routing import Pose
from ssti_plan.validation import FieldError, number

NAN, INF, HUGE = math.nan, math.inf, 1e308


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner(map="darpa_sample", mission="darpa_sample_mdf")


def _world(**kw) -> WorldState:
    base = dict(t_s=0.0, x_m=0.0, y_m=0.0, yaw_rad=0.0, v_mps=0.0)
    base.update(kw)
    return WorldState(**base)


def _obj(**kw) -> ObjectState:
    return ObjectState(**{"id": "o", "x_m": 10.0, "y_m": 0.0, **kw})


CASES = [
    # (call, field)
    (lambda p: p.step(_world(x_m=NAN)), "x_m"),
    (lambda p: p.step(_world(yaw_rad=INF)), "yaw_rad"),
    (lambda p: p.step(_world(v_mps=HUGE)), "v_mps"),
    (lambda p: p.step(_world(v_mps=True)), "v_mps"),
    (lambda p: p.step(_world(dt_s=0.0)), "dt_s"),
    (lambda p: p.step(_world(dt_s=-0.02)), "dt_s"),
    (lambda p: p.step(_world(objects=(_obj(x_m=NAN),))), "objects[0].x_m"),
    (lambda p: p.step(_world(objects=(_obj(length_m=0.0),))), "objects[0].length_m"),
    (lambda p: p.step(_world(objects=(_obj(), _obj(vx_mps=HUGE)))), "objects[1].vx_mps"),
    (lambda p: p.step(_world(objects=(Box(0, 0, 1, 1),))), "objects[0]"),
    (lambda p: p.step(_world(objects="boxes")), "objects"),
    (lambda p: p.step("not a world"), "world"),
    (lambda p: p.speed_profile(ProfileQuery("stop", 5.0, distance_m=-3.0)), "distance_m"),
    (lambda p: p.speed_profile(ProfileQuery("stop", 5.0, distance_m=INF)), "distance_m"),
    (lambda p: p.speed_profile(ProfileQuery("stop", NAN, distance_m=3.0)), "v0_mps"),
    (lambda p: p.speed_profile(ProfileQuery("set_speed", 5.0, target_speed_mps=HUGE)),
     "target_speed_mps"),
    (lambda p: p.speed_profile(ProfileQuery("fly", 5.0)), "kind"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(HUGE, 3.6, "left")), "speed_mps"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(True, 3.6, "left")), "speed_mps"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(8.0, INF, "left")), "lane_width_m"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(8.0, 3.6, "up")), "direction"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(8.0, 3.6, "left", obstacle_s_m=-5.0)),
     "obstacle_s_m"),
    (lambda p: p.plan_lane_change(LaneChangeQuery(8.0, 3.6, "left", obstacle_s_m=0.0)),
     "obstacle_s_m"),
    (lambda p: p.plan_turnaround(TurnaroundQuery(NAN)), "road_width_m"),
    (lambda p: p.plan_turnaround(TurnaroundQuery(8.0, lanes_each_way=0)), "lanes_each_way"),
    (lambda p: p.plan_turnaround(TurnaroundQuery(8.0, lanes_each_way=1.5)), "lanes_each_way"),
    (lambda p: p.plan_turnaround(TurnaroundQuery(8.0, space_ahead_m=-1.0)), "space_ahead_m"),
    (lambda p: p.plan_turnaround(TurnaroundQuery(8.0, obstacles=("x",))), "obstacles[0]"),
    (lambda p: p.acc(AccQuery(5.0, 0.0, HUGE)), "set_speed_mps"),
    (lambda p: p.acc(AccQuery(5.0, NAN, 10.0)), "ego_accel_mps2"),
    (lambda p: p.acc(AccQuery(5.0, 0.0, 10.0, LeadState(NAN, 3.0))), "lead.gap_m"),
    (lambda p: p.acc(AccQuery(5.0, 0.0, 10.0, lead=(10.0, 3.0))), "lead"),
    (lambda p: p.route("6.1.3", start=Pose(NAN, 0.0, 0.0)), "start.x_m"),
    (lambda p: p.route("6.1.3", start=12), "start"),
    (lambda p: p.route(6.13, start="1.1.1"), "goal"),
    (lambda p: Planner(map="darpa_sample").load_mission(["a"]), "mission[0]"),
    (lambda p: Planner(map="darpa_sample").load_mission([1, True]), "mission[1]"),
    (lambda p: Planner(map=123), "map"),
    (lambda p: p.mission(exclude=["99.9.9"]), "exclude"),
    (lambda p: p.reroute(["99.9.9"]), "exclude"),
    (lambda p: p.route("6.1.3", start="1.1.1", exclude=["99.9.9"]), "exclude"),
    (lambda p: p.route("6.1.3", start="1.1.1", exclude=[5]), "exclude"),
    (lambda p: p.route("6.1.3", start="1.1.1", exclude="1.1.2"), "exclude"),
    (lambda p: p.route("6.1.3", start="1.1.1", exclude=["1.1.2-1.1.99"]), "exclude"),
]


@pytest.mark.parametrize("call,field", CASES, ids=[c[1] + f"#{i}" for i, c in enumerate(CASES)])
def test_bad_values_raise_planner_error_naming_the_field(planner, call, field) -> None:
    with pytest.raises(PlannerError) as e:
        call(planner)
    assert e.value.field == field, str(e.value)
    assert field.split("[")[0].split(".")[0] in str(e.value)


def test_good_values_still_pass(planner) -> None:
    """The checks accept what they should: numpy numbers, lists for tuples, zero speeds."""
    prof = planner.speed_profile(ProfileQuery("stop", np.float64(5.0), distance_m=np.int64(30)))
    assert prof.duration_s > 0
    acc = planner.acc(AccQuery(0.0, 0.0, 0.0))
    assert math.isfinite(acc.accel_cmd_mps2)
    p = Planner(map="darpa_sample")
    assert p.load_mission(np.array([1, 2, 3])) == (1, 2, 3)


def test_number_rejects_what_float_would_silently_accept() -> None:
    assert number(3, "x") == 3.0
    for bad in (True, "3", None, 10**400, NAN, -INF):
        with pytest.raises(FieldError):
            number(bad, "x")
    with pytest.raises(FieldError, match=r"x must be in \(0, 1\]"):
        number(0.0, "x", lo=0.0, lo_open=True, hi=1.0)


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.integers(-10**20, 10**20), st.booleans())


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(x=finite_or_not, y=finite_or_not, v=finite_or_not, ox=finite_or_not, ol=finite_or_not)
def test_step_raises_only_planner_error(planner, x, y, v, ox, ol) -> None:
    """Any numbers in a step: the tick runs or PlannerError names a field; nothing else."""
    p = planner
    try:
        sx, sy, syaw = p.start_pose()
        p.step(WorldState(0.0, sx + x if isinstance(x, float) else x,
                          sy + y if isinstance(y, float) else y, syaw, v,
                          objects=(ObjectState("o", ox, sy, length_m=ol),)))
    except PlannerError as e:
        assert e.field
