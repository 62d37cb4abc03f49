"""A route lane change and a fast car coming up behind in the lane it goes into (issue 15.4
"before every lane change", issue 16's speeders).

DARPA sample segment 1: from 1.1.3 the route changes into 1.2 before 1.2.4. A car comes up 1.2
from 1.2.2 at 11-15 m/s. Scripted traffic never brakes, so a change ending in front of it is
rear-ended (campaign seed 3059). The change used to start at once, where the car stood, and
was under way when the fast car came into view; it is given up then (``lane_change_abort``)
and the plan from the car's pose holds its change (``gap_wait``). Since the change is laid at
its comfortable length at the limit, just before 1.2.4, the car drives along 1.1 first and the
fast car is seen before the change begins: the hold alone keeps it out. Either way the car
changes in behind the fast car and completes the mission. The parameters vary the fast car's
speed and start (seeds and offsets); a control run without it shows neither is taken when
nothing comes.

The abort itself, the replan of a change too near to hold and the hold are checked on
:class:`RouteChangeGate` directly below, on a straight road whose stations are plain
arithmetic."""

from __future__ import annotations

import numpy as np
import pytest

from ssti_plan.behaviors.route_change import (
    GAP_HOLD_BRAKE_MPS2,
    GateHold,
    GateReplan,
    RouteChangeGate,
    change_after_m,
)
from ssti_plan.cim import CimEgo, CimParams, CimWorld, SeenObject
from ssti_plan.config import load_config
from ssti_plan.drive_plan import DriveRun, Mark
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath
from ssti_plan.routing import NO_EXCLUSION, Exclusion
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation
from tests.cim.conftest import LANE_W, straight_road

SCENARIO = """\
name: route-change-abort
map: darpa_sample
mission: [1]
start: {{waypoint: 1.1.3}}
seed: {seed}
traffic:
  - {{kind: mover, id: fast, start: 1.2.2, start_offset_m: {offset}, via: [1.2.6],
     speed: [{{t_s: 0.0, v_mps: {speed}}}], at_end: leave}}
end: {{time_limit_s: 150, stop_after_checkpoints: 1}}
"""

QUIET = """\
name: route-change-no-abort
map: darpa_sample
mission: [1]
start: {waypoint: 1.1.3}
seed: 5
traffic:
  - {kind: static, id: far, x_m: 400.0, y_m: 400.0, yaw_rad: 0.0, length_m: 1.0,
     width_m: 1.0}
end: {time_limit_s: 150, stop_after_checkpoints: 1}
"""


@pytest.mark.parametrize("seed,offset,speed", [(0, 0.0, 12.4), (1, 8.0, 14.5)])
def test_a_change_under_way_gives_up_for_a_fast_car_first_seen_behind(
        seed: int, offset: float, speed: float) -> None:
    sc = parse_scenario(SCENARIO.format(seed=seed, offset=offset, speed=speed))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.collisions == 0, res.events
    assert res.completed, res.events
    # the change is held until the fast car has gone by: before it starts, or (given up
    # under way) in the plan from the pose
    first = kinds.index("lane_change_abort") if "lane_change_abort" in kinds \
        else kinds.index("lane_change")
    assert "gap_wait" in kinds[:first] or "gap_wait" in kinds[first:], kinds
    assert kinds.index("gap_wait") < len(kinds) - 1 - kinds[::-1].index("lane_change"), kinds
    m = res.metrics
    assert m is not None
    assert m.clearance.min_clearance_m >= m.clearance.safety_margin_m, m.clearance
    assert res.planned_curvature_ratio <= 1.0 + 1e-6
    assert m.road.time_outside_s == 0.0, m.road


def test_no_abort_when_nothing_comes() -> None:
    res = Simulation(parse_scenario(QUIET), load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.completed and "lane_change_abort" not in kinds and "gap_wait" not in kinds, kinds


# ---- the gate, tick by tick, on a straight road (stations = x) -----------------------------------
P = CimParams()
CAR_M = 4.5
CHANGE = Mark(20.0, "lane_change", "1.1.2->1.2.3", 60.0, "left", 40.0)


def _run() -> DriveRun:
    """1.1 at y = 0 to x = 20, a smoothstep blend into 1.2 (y = 3.66) to x = 60, on to 200."""
    x = np.arange(0.0, 200.01, 0.5)
    u = np.clip((x - CHANGE.s_m) / (CHANGE.end_s_m - CHANGE.s_m), 0.0, 1.0)
    y = LANE_W * (10 * u**3 - 15 * u**4 + 6 * u**5)
    path = ReferencePath.from_points(np.column_stack([x, y]), ds_m=0.5)
    return DriveRun(path, Gear.DRIVE, np.full(len(path.s_m), 10.0), (CHANGE,))


def _fast_behind(gap_m: float, speed: float = 15.0, lane: int = 1) -> SeenObject:
    s_front = -P.rear_m - gap_m  # behind the ego's rear bumper (stations from its rear axle)
    return SeenObject("fast", lane, s_front - CAR_M, s_front, speed, True)


def _step(gate: RouteChangeGate, s_m: float, v: float, objs: tuple[SeenObject, ...],
          t_s: float = 5.0, y_m: float = 0.0, exclusion: Exclusion = NO_EXCLUSION):
    mlr = straight_road(2, length_m=400.0, exit_x_m=400.0)
    return gate.step(_run(), s_m, mlr, CimEgo(0, s_m, v), CimWorld(objs, 10.0), P, t_s, s_m,
                     y_m, exclusion)


def test_a_change_under_way_is_given_up_for_a_fast_car_behind_while_still_in_its_lane() -> None:
    gate = RouteChangeGate(0.0)
    v = _step(gate, 30.0, 10.0, (_fast_behind(15.0),), y_m=0.3)
    assert isinstance(v, GateReplan) and v.abort is not None and "fast" in v.why
    # the plan from the pose starts its change where the car can still be held
    assert v.change_after_m == pytest.approx(change_after_m(10.0, GAP_HOLD_BRAKE_MPS2))
    # further over than ABORT_LATERAL_M: the change goes on (giving up would cut back)
    assert _step(gate, 30.0, 10.0, (_fast_behind(15.0),), y_m=0.7) is None
    # nothing coming: nothing to give up
    assert _step(gate, 30.0, 10.0, (), y_m=0.3) is None
    # a slow car behind is no reason either
    assert _step(gate, 30.0, 10.0, (_fast_behind(15.0, speed=5.0),), y_m=0.3) is None


def test_a_held_change_nearer_than_the_car_can_stop_is_planned_again_once_a_second() -> None:
    gate = RouteChangeGate(1.0)
    # the first tick: the tracks are not settled, the change starts 5 m ahead at 10 m/s
    v = _step(gate, 15.0, 10.0, (), t_s=0.0)
    assert isinstance(v, GateReplan) and v.abort is None and "cannot be held" in v.why
    # the next tick (the replan failed, say): not again at once, a hold
    v2 = _step(gate, 15.5, 10.0, (), t_s=0.1)
    assert isinstance(v2, GateHold) and v2.new and v2.hold.check is None
    assert _step(gate, 16.0, 10.0, (), t_s=1.2) == GateReplan(v.why.replace(
        "5.0 m ahead", "4.0 m ahead"), v.change_after_m)
    # not along a lane with excluded points: a blockage may stand there
    blocked = RouteChangeGate(1.0)
    v3 = _step(blocked, 15.0, 10.0, (), t_s=0.0, exclusion=Exclusion.of("1.1.4"))
    assert isinstance(v3, GateHold)


def test_a_change_the_car_can_stop_for_is_held_while_its_gap_is_refused() -> None:
    gate = RouteChangeGate(0.0)
    # the first tick, at rest 20 m before the change (beyond the look-ahead at rest)
    assert _step(gate, 0.0, 0.0, (), t_s=0.0) is None
    alongside = SeenObject("beside", 1, -2.0, CAR_M - 2.0, 6.0, True)
    v = _step(gate, 0.0, 6.0, (alongside,), t_s=5.0)
    assert isinstance(v, GateHold) and v.new and v.hold.stop_ahead_m == pytest.approx(20.0)
    assert v.hold.check is not None and v.hold.check.object_id == "beside"
    v2 = _step(gate, 1.0, 6.0, (alongside,), t_s=5.1)
    assert isinstance(v2, GateHold) and not v2.new   # one gap_wait event per hold
    assert _step(gate, 1.0, 6.0, (), t_s=5.2) is None   # the gap opens: drive on
    assert gate.held is None
