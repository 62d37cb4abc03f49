"""Issue 15.2: a route U-turn (an RNDF exit into the opposing lane of a dead end) on a road
narrower than 2 R_min is a multi-point turn, not a curve the car cannot steer; so is a turn
back through a zone too cramped for one move.

The drive plan's curve for such an exit needs 3.3 to 5.7 times the car's curvature limit on
the Stanford (5.1.3 -> 5.2.2, 6.1.3 -> 6.2.2) and UT Austin (4.2.9 -> 4.1.1, 6.1.19 -> 6.2.1)
maps; the car left the road on it in every campaign run that drove it. Unit tests of the cut
(``behaviors/route_turn.py``) on a synthetic plan, then closed loops on the real maps (skipped
without the shared corpus) with and without traffic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssti_plan.behaviors.route_turn import (
    STOP_SHORT_M,
    cut_before_u_turn,
    tight_u_turn,
    truncate_run,
)
from ssti_plan.drive_plan import DrivePlan, DriveRun, Mark
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath
from tests.cim.scenario_runs import jitter_m, run_scenario
from tests.routing.shared_maps import SHARED_RNDF, shared_map

R_MIN = 6.0
FRONT = 3.8


def _u_run(radius_m: float, gear: Gear = Gear.DRIVE) -> DriveRun:
    """20 m straight, a half circle of ``radius_m`` (the U-turn mark), 20 m back, then a
    checkpoint mark 10 m on."""
    straight = [(x, 0.0) for x in np.arange(0.0, 20.0, 0.5)]
    arc = [(20.0 + radius_m * math.sin(t), radius_m - radius_m * math.cos(t))
           for t in np.linspace(0.0, math.pi, 60)[1:]]
    back = [(20.0 - x, 2.0 * radius_m) for x in np.arange(0.5, 20.0, 0.5)]
    path = ReferencePath.from_points(np.array(straight + arc + back), ds_m=0.25)
    s_end = 20.0 + math.pi * radius_m
    marks = (Mark(19.5, "stop_sign", "1.1.3"),
             Mark(20.0, "u_turn", "1.1.3->1.2.1", s_end, "left", math.pi),
             Mark(s_end + 10.0, "checkpoint", "2"))
    return DriveRun(path, gear, np.full(len(path.s_m), 5.0), marks)


def _plan(*runs: DriveRun) -> DrivePlan:
    return DrivePlan(tuple(runs), route=None)  # type: ignore[arg-type]


def test_a_u_turn_tighter_than_the_car_can_steer_is_found():
    hit = tight_u_turn(_plan(_u_run(2.5)), R_MIN)
    assert hit is not None
    i, mark, why = hit
    assert i == 0 and mark.kind == "u_turn" and mark.label == "1.1.3->1.2.1"
    ratio = float(why.split(" x ")[0].split()[-1])
    assert ratio == pytest.approx(R_MIN / 2.5, rel=0.25)  # the arc's curvature x R_min


def test_a_u_turn_the_car_can_drive_is_left_alone():
    assert tight_u_turn(_plan(_u_run(8.0)), R_MIN) is None
    assert cut_before_u_turn(_plan(_u_run(8.0)), R_MIN, FRONT) is None


def test_a_reverse_run_is_not_a_route_u_turn():
    assert tight_u_turn(_plan(_u_run(2.5, Gear.REVERSE)), R_MIN) is None


def test_the_cut_plan_ends_with_the_front_bumper_short_of_the_exit():
    before = _u_run(9.0)  # a first run that is fine, then the tight one
    out = cut_before_u_turn(_plan(before, _u_run(2.5)), R_MIN, FRONT)
    assert out is not None
    plan, turn = out
    assert len(plan.runs) == 2 and plan.runs[0] is before
    cut = plan.runs[1]
    assert cut.path.length_m == pytest.approx(20.0 - FRONT - STOP_SHORT_M, abs=0.05)
    assert cut.room_after_m == 0.0
    # the U-turn and what follows it are not in the cut plan; the stop sign before it is
    assert [m.kind for m in cut.marks] == ["stop_sign"]
    assert turn.label == "1.1.3->1.2.1" and turn.from_lane == "1.1" and turn.to_lane == "1.2"
    assert "curvature limit" in turn.why
    # the cut run follows the original path exactly
    x, y, _, _ = _u_run(2.5).path.sample(cut.path.length_m)
    assert (float(cut.path.x_m[-1]), float(cut.path.y_m[-1])) == pytest.approx((x, y), abs=1e-6)


def test_truncate_keeps_a_minimal_run_and_clips_spanning_marks():
    run = _u_run(2.5)
    short = truncate_run(run, -3.0)
    assert short.path.length_m == pytest.approx(0.2, abs=1e-6)
    mid = truncate_run(run, 25.0)
    u = next(m for m in mid.marks if m.kind == "u_turn")
    assert u.end_s_m == pytest.approx(25.0)
    assert len(mid.v_cap_mps) == len(mid.path.s_m)


SCENARIO = """\
name: route-uturn-{name}
map: {rndf}
mission: [{cp}]
start: {{waypoint: {start}}}
end: {{time_limit_s: {limit}}}
{traffic}
"""

ONCOMING = """\
traffic:
  - kind: mover
    id: oncoming
    start: {start}
    via: [{via}]
    start_offset_m: 0
    speed: [{{t_s: 0.0, v_mps: {v}}}]
    at_end: leave
"""

CASES = {
    # map, start, checkpoint, U-turn, time limit [s], oncoming (start, via, speed) or None
    "stanford_6.1.3": ("stanford_shoreline.rndf", "6.1.2", 8, "6.1.3->6.2.2", 120, None),
    "stanford_5.1.3": ("stanford_shoreline.rndf", "4.2.1", 5, "5.1.3->5.2.2", 260, None),
    "utaustin_6.1.19": ("utaustin_prc_large.rndf", "6.1.14", 6, "6.1.19->6.2.1", 260,
                        ("6.2.1", "6.2.14", 8.8)),
    "utaustin_4.2.9": ("utaustin_prc_large.rndf", "4.2.6", 8, "4.2.9->4.1.1", 190, None),
    # turns back through UT Austin's zone 7 (in and out by one perimeter point, too cramped
    # for a one-move turn): a turnaround on the road before the zone instead
    "utaustin_zone_1.1.12": ("utaustin_prc_large.rndf", "1.1.12", 4, "1.1.12->1.2.4", 274,
                             ("1.2.1", "1.2.17", 6.7)),
    "utaustin_zone_1.1.14": ("utaustin_prc_large.rndf", "1.1.13", 1, "1.1.14->1.2.2", 300,
                             ("1.1.1", "1.1.15", 6.4)),
}


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_dead_end_u_turn_is_a_multi_point_turn_on_the_road(case, seed, tmp_path):
    rndf_name, start, cp, label, limit, oncoming = CASES[case]
    shared_map(rndf_name)  # skips cleanly without the shared corpus
    traffic = "" if oncoming is None else ONCOMING.format(
        start=oncoming[0], via=oncoming[1], v=oncoming[2])
    path = tmp_path / "uturn.yaml"
    path.write_text(SCENARIO.format(name=case, rndf=SHARED_RNDF / rndf_name, cp=cp,
                                    start=start, limit=limit, traffic=traffic), "utf-8")
    _, res = run_scenario(path, shift_m=jitter_m(seed, 5.0), seed=seed)
    kinds = [(e.kind, e.where) for e in res.events]
    assert res.outcome == "completed", (res.outcome, kinds)
    assert res.collisions == 0 and res.road_violations == 0, kinds
    turn = [e for e in res.events if e.kind in ("k_turn", "u_turn")]
    # the turnaround, not the curve (Basic Mobility's u_turn event for the exit's label)
    assert turn and turn[0].kind == "k_turn" and label in turn[0].detail, kinds
    assert not any(e.kind == "u_turn" and e.where == label for e in res.events), kinds
    replan = [e for e in res.events if e.kind == "replan" and label in e.detail]
    assert replan and replan[0].t_s > turn[0].t_s
    m = res.metrics
    assert m is not None
    # the footprint on the strict road: the 10-move turn on UT Austin's 6.9 m road ends with
    # a full-lock move the car tracks 0.24 m outside (5 cm2 over the kerb for 0.2 s; listed
    # in the closing note), so the strict road here allows less than 1 dm2
    assert m.road.max_outside_area_m2 < 0.01, m.road
    assert m.road.opposing_unauthorised_s == 0.0, m.road
    assert m.physics.gear_changes_moving == 0
    # the driven path's curvature stays within the car's (1 % for the numerics), and so
    # does every plan handed to the controller (the uncut first plan, replaced before the
    # car moved, is not one of them)
    assert m.curvature.max_ratio <= 1.01, m.curvature
    assert res.planned_curvature_ratio <= 1.01, res.planned_curvature_ratio


def test_a_checkpoint_just_after_the_zone_keeps_the_drive_through_it():
    """UT Austin 1.1.9 -> checkpoint 16 (1.2.2, the first waypoint after zone 7's exit): a
    turnaround on the road lands abreast the car, past the checkpoint, and the mission came
    back through the zone for ever (campaign seed 2115). Such a reversal is not marked; the
    same reversal on the way to a checkpoint further on is."""
    import rndf
    from rndf import WaypointId
    from ssti_plan.config import adapters, default_config
    from ssti_plan.drive_plan import DrivePlanner
    from ssti_plan.routing import RoutePlanner

    shared_map("utaustin_prc_large.rndf")
    net = rndf.load(SHARED_RNDF / "utaustin_prc_large.rndf")
    cfg = default_config()
    routes = RoutePlanner(net, adapters.routing_params(cfg))
    paths = DrivePlanner(net, None, adapters.vehicle_params(cfg))
    near = paths.plan(routes.mission([16], start=WaypointId.parse("1.1.9")))
    assert not any(r.marks_of("zone_u_turn") for r in near.runs)
    far = paths.plan(routes.mission([4], start=WaypointId.parse("1.1.12")))
    assert any(r.marks_of("zone_u_turn") for r in far.runs)


def test_the_same_route_turn_is_made_at_most_twice():
    from maneuvers import VehicleParams
    from ssti_plan.behaviors import navigator as nav_mod
    from ssti_plan.behaviors.navigator_route_turn import MAX_SAME_ROUTE_TURNS

    nav = object.__new__(nav_mod.Navigator)
    nav.vehicle = VehicleParams()
    nav._turns_made = {}
    nav._route_turn = None
    plan = _plan(_u_run(2.5))
    assert nav._cut_route_turn(plan) is not None
    nav._turns_made["1.1.3->1.2.1"] = MAX_SAME_ROUTE_TURNS
    assert nav._cut_route_turn(plan) is None


def test_a_route_turn_waits_for_a_mover_closing_in_or_moving_where_no_lane_is():
    from types import SimpleNamespace as T

    from ssti_plan.behaviors.route_turn import UNLANED_NEAR_M, closing_mover
    from ssti_plan.messages import EgoState

    ego = EgoState(0.0, 0.0, 0.0, 0.0, 0.0)

    def track(x, y, vx, vy, moving=True, id_="m"):
        return T(id=id_, x_m=x, y_m=y, vx_mps=vx, vy_mps=vy, is_moving=moving)

    lanes = lambda x, y: True  # noqa: E731 - every point on a lane
    # heading for the car from 30 m at 5 m/s: closest 0 m in 6 s
    hit = closing_mover([track(30.0, 0.0, -5.0, 0.0)], ego, 0.5, in_lane=lanes)
    assert hit is not None and hit[1] == pytest.approx(0.0, abs=1e-9) \
        and hit[2] == pytest.approx(6.0)
    # passing 10 m to the side, driving away, standing, or classified static: not waited for
    assert closing_mover([track(30.0, 10.0, -5.0, 0.0)], ego, 0.5, in_lane=lanes) is None
    assert closing_mover([track(30.0, 0.0, 5.0, 0.0)], ego, 0.5, in_lane=lanes) is None
    assert closing_mover([track(30.0, 0.0, -0.2, 0.0)], ego, 0.5, in_lane=lanes) is None
    assert closing_mover([track(30.0, 0.0, -5.0, 0.0, moving=False)], ego, 0.5,
                          in_lane=lanes) is None
    # moving in no lane (a zone) near the car, whichever way: waited for; far away: not
    nowhere = lambda x, y: False  # noqa: E731
    away = track(20.0, 20.0, 2.0, 2.0)
    assert closing_mover([away], ego, 0.5, in_lane=nowhere) is not None
    far = track(UNLANED_NEAR_M + 5.0, 0.0, 2.0, 2.0)
    assert closing_mover([far], ego, 0.5, in_lane=nowhere) is None
