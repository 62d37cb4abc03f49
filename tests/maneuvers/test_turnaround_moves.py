"""K-turns take as many moves as the road needs (issue 15.2): a 6 m road, R_min 7 m, a 4.9 m
car has a turnaround with more than the regular 9 phases; a road the car cannot turn in at
all fails before any solve; the phase-count limit and a stalled construction are typed
failures with their reason. The checks are independent of the optimiser: the footprint is
rebuilt here from the car's dimensions and tested with shapely, the curvature is recomputed
from the poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import maneuvers as mv
from maneuvers.geometric import arc_pose, boxes_overlap, turn_room_shortfall
from maneuvers.turnaround import phase_sequence

CAR = mv.VehicleParams(length_m=4.9, width_m=1.9, wheelbase_m=2.85, rear_overhang_m=1.0,
                    min_turn_radius_m=7.0)
NARROW = mv.Road(6.0, 1)


def _footprint(x: float, y: float, yaw: float, veh: mv.VehicleParams) -> shapely.Polygon:
    """The car's rectangle for a rear-axle pose, built from its dimensions."""
    ahead, behind, half = veh.length_m - veh.rear_overhang_m, veh.rear_overhang_m, veh.width_m / 2
    c, s = math.cos(yaw), math.sin(yaw)
    pts = [(x + c * bx - s * by, y + s * bx + c * by)
           for bx, by in ((ahead, half), (-behind, half), (-behind, -half), (ahead, -half))]
    return shapely.Polygon(pts)


def _dense(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, per: int = 6):
    """Poses at ``per`` points per sample interval (linear in x, y, yaw)."""
    f = np.arange(per) / per
    xs = np.concatenate([(x[:-1, None] + f * np.diff(x)[:, None]).ravel(), x[-1:]])
    ys = np.concatenate([(y[:-1, None] + f * np.diff(y)[:, None]).ravel(), y[-1:]])
    yaws = np.concatenate([(yaw[:-1, None] + f * np.diff(yaw)[:, None]).ravel(), yaw[-1:]])
    return xs, ys, yaws


def _outside(road: mv.Road, veh: mv.VehicleParams, x, y, yaw, slack_m: float = 1e-3) -> list[int]:
    rect = shapely.box(*road.bounds).buffer(slack_m, join_style="mitre")
    return [i for i, p in enumerate(zip(x, y, yaw, strict=True))
            if not rect.covers(_footprint(*p, veh))]


def test_narrow_road_k_turn_takes_more_than_nine_moves() -> None:
    res = mv.plan_turnaround(NARROW, CAR)
    assert res.feasible, res.reason
    assert res.kind is mv.TurnaroundKind.K_TURN and res.n_phases > 9
    # the construction needs more than 9 moves: its count first, no probe of 3..9 phases
    assert res.geometric_moves is not None and res.geometric_moves > 9
    assert [a.n_phases for a in res.attempts][:1] == [res.geometric_moves]
    # the skipped probes would have failed: 3..9 phases, asked for explicitly
    probed = mv.plan_turnaround(NARROW, CAR, phase_counts=(3, 5, 7, 9))
    assert not probed.feasible and [a.n_phases for a in probed.attempts] == [3, 5, 7, 9]
    tr = res.trajectory
    assert mv.check_feasibility(tr, CAR, NARROW.region()) == []
    # independent: every footprint (6 poses per interval) inside the 6 m x 40 m rectangle
    assert _outside(NARROW, CAR, *_dense(tr.x_m, tr.y_m, np.unwrap(tr.yaw_rad))) == []
    # independent: path curvature from consecutive poses and the steering angle <= 1 / R_min
    ds = np.hypot(np.diff(tr.x_m), np.diff(tr.y_m))
    moving = ds > 1e-3
    kappa = np.abs(np.diff(np.unwrap(tr.yaw_rad)))[moving] / ds[moving]
    assert kappa.max() <= 1.0 / 7.0 * 1.02
    assert np.abs(np.tan(tr.steer_rad) / CAR.wheelbase_m).max() <= 1.0 / 7.0 + 1e-6
    # start in the ego lane heading +x, end in the opposing lane heading -x, at rest
    assert (tr.x_m[0], tr.y_m[0], tr.yaw_rad[0]) == pytest.approx((0.0, 1.5, 0.0), abs=1e-6)
    assert (tr.y_m[-1], tr.yaw_rad[-1], tr.v_mps[-1]) == pytest.approx((4.5, math.pi, 0.0),
                                                                     abs=1e-4)
    # n moves alternate forward / reverse: n - 1 cusps, each at rest
    assert tr.n_cusps == res.n_phases - 1
    assert np.all(np.abs(tr.v_mps[tr.cusps]) < 1e-6)


def test_the_geometric_move_count_is_itself_a_valid_path() -> None:
    """The estimate behind the longer sequence is a real kinematic turnaround: R_min arcs,
    alternating gear, every footprint inside the road, heading pi at the end."""
    g = mv.construct(NARROW, CAR, margin_m=0.05, max_moves=50)
    assert g.reached_heading and g.n_moves > 9
    assert [m.gear for m in g.moves] == [1 if k % 2 == 0 else -1 for k in range(g.n_moves)]
    for m in g.moves:
        x, y, yaw = arc_pose(m.start, m.kappa_1pm, np.linspace(0.0, m.ds_m, 40))
        assert _outside(NARROW, CAR, x, y, yaw) == []
        assert abs(m.kappa_1pm) <= 1.0 / 7.0 + 1e-12
    assert g.moves[-1].end()[2] == pytest.approx(math.pi, abs=1e-6)
    assert mv.plan_turnaround(NARROW, CAR).geometric_moves == g.n_moves


def _diagonal(veh: mv.VehicleParams, margin_m: float) -> float:
    return math.hypot(veh.length_m + 2 * margin_m, veh.width_m + 2 * margin_m)


@pytest.mark.parametrize(("road", "what"), [
    (mv.Road(5.0, 1), "width"),                                          # across the road
    (mv.Road(8.0, 1, space_ahead_m=4.2, space_behind_m=1.05), "free length"),  # along it
])
def test_car_that_cannot_stand_across_fails_before_any_solve(road: mv.Road, what: str) -> None:
    # the known answer: the footprint's diagonal (with the 0.05 m margins) exceeds the room
    room = road.width_m if what == "width" else road.space_ahead_m + road.space_behind_m
    assert _diagonal(CAR, 0.05) > room
    res = mv.plan_turnaround(road, CAR)
    assert not res.feasible and res.kind is mv.TurnaroundKind.NONE and res.trajectory is None
    assert res.result.status is mv.ManeuverStatus.INFEASIBLE
    assert res.attempts == ()  # prompt: no OCP was solved
    assert "diagonal" in res.reason and what in res.reason


def test_room_shortfall_is_exact_at_the_diagonal() -> None:
    d = _diagonal(CAR, 0.05)
    assert turn_room_shortfall(mv.Road(d + 1e-6, 1), CAR, 0.05) == ""
    assert "diagonal" in turn_room_shortfall(mv.Road(d - 1e-6, 1), CAR, 0.05)


def test_construction_beyond_the_phase_limit_is_a_typed_failure() -> None:
    cfg = mv.TurnaroundConfig(phase_limit=11)
    res = mv.plan_turnaround(NARROW, CAR, cfg)
    assert not res.feasible and res.result.status is mv.ManeuverStatus.INFEASIBLE
    assert res.attempts == ()  # the construction rules out every count: nothing solved
    assert f"needs {res.geometric_moves} moves, more than phase_limit 11" in res.reason


def test_stalled_construction_is_reported_and_bounded() -> None:
    # a 0.25 m margin leaves 9 cm of the 6 m road beside the car's grown diagonal: the
    # construction gains under a degree per move and never reaches pi within its budget
    cfg = mv.TurnaroundConfig(edge_margin_m=0.25)
    assert 6.0 - _diagonal(CAR, 0.25) == pytest.approx(0.09, abs=0.01)
    res = mv.plan_turnaround(NARROW, CAR, cfg)
    assert not res.feasible and res.geometric_moves is None
    assert [a.n_phases for a in res.attempts] == [3, 5, 7, 9]
    assert "stalls at heading" in res.reason


def test_phase_sequence() -> None:
    cfg = mv.TurnaroundConfig()
    assert phase_sequence(cfg, None) == (3, 5, 7, 9)
    assert phase_sequence(cfg, 5) == (3, 5, 7, 9)
    # more than max_phases: the probes of fewer phases than the construction are skipped
    assert phase_sequence(cfg, 17) == (17, 19)
    assert phase_sequence(cfg, 39) == (39, 41)
    assert phase_sequence(cfg, 41) == (41,)
    assert phase_sequence(cfg, 43) == ()
    # without probes (a caller's fallbacks): from the construction's count, nothing if it
    # stalls
    assert phase_sequence(cfg, None, probes=False) == ()
    assert phase_sequence(cfg, 1, probes=False) == (3, 5)
    assert phase_sequence(cfg, 7, probes=False) == (7, 9)
    assert phase_sequence(cfg, 9, probes=False) == (9, 11)
    assert phase_sequence(cfg, 41, probes=False) == (41,)
    with pytest.raises(ValueError, match="phase_limit"):
        mv.TurnaroundConfig(phase_limit=7)
    with pytest.raises(ValueError, match="phase_limit"):
        mv.TurnaroundConfig(phase_limit=12)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-4, 4), y=st.floats(-4, 4), yaw=st.floats(-math.pi, math.pi),
       bx=st.floats(-4, 4), by=st.floats(-4, 4), hx=st.floats(0.05, 3), hy=st.floats(0.05, 3))
def test_box_overlap_agrees_with_shapely(x, y, yaw, bx, by, hx, hy) -> None:
    box = mv.Box(bx - hx, by - hy, bx + hx, by + hy)
    c = mv.footprint_corners(np.array([x]), np.array([y]), np.array([yaw]), CAR)
    poly = _footprint(x, y, yaw, CAR)
    rect = shapely.box(box.x_min_m, box.y_min_m, box.x_max_m, box.y_max_m)
    area = poly.intersection(rect).area
    got = bool(boxes_overlap(c, box)[0])
    if area > 1e-6:
        assert got
    elif not poly.buffer(1e-6).intersects(rect):
        assert not got


def test_closed_loop_behaviour_turns_on_a_narrow_road_with_its_margin() -> None:
    """The CIM's turnaround (0.25 m edge margin, the default 4.8 m car, R_min 6 m) on a 6.5 m
    road: more than 9 moves, one drive run per move, gears alternating from drive."""
    from ssti_plan.behaviors import TurnaroundBehavior
    from ssti_plan.cim import TurnaroundRequest
    from ssti_plan.messages import BehaviorKind, EgoState, Gear

    veh = mv.VehicleParams()
    req = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, 3.25, 1, 6.5, 20.0, 10.0)
    plan = TurnaroundBehavior(veh).plan(req, EgoState(0.0, 0.0, 0.0, 0.0, 0.0))
    assert plan.success, plan.message
    road = mv.Road(6.5, 1, 20.0, 10.0)
    tr = plan.trajectory  # the road frame: the ego's rear axle at (0, 1.625) heading +x
    assert tr.n_cusps + 1 > 9 and len(plan.runs) == tr.n_cusps + 1
    assert [r.gear for r in plan.runs] == [Gear.DRIVE if k % 2 == 0 else Gear.REVERSE
                                           for k in range(len(plan.runs))]
    assert _outside(road, veh, *_dense(tr.x_m, tr.y_m, np.unwrap(tr.yaw_rad))) == []


def test_closed_loop_behaviour_fails_promptly_where_the_car_cannot_stand_across() -> None:
    from ssti_plan.behaviors import TurnaroundBehavior
    from ssti_plan.behaviors.result import BehaviorStatus
    from ssti_plan.cim import TurnaroundRequest
    from ssti_plan.messages import BehaviorKind, EgoState

    # 5.6 m kerb to kerb: the default car's diagonal with the 0.25 m margins is 5.82 m
    assert _diagonal(mv.VehicleParams(), 0.25) > 5.6
    beh = TurnaroundBehavior(mv.VehicleParams())
    plan = beh.plan(TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, 2.8, 1, 5.6, 20.0, 10.0),
                    EgoState(0.0, 0.0, 0.0, 0.0, 0.0))
    assert plan.status is BehaviorStatus.SOLVER_FAILED and plan.runs == ()
    assert "diagonal" in plan.message and "width" in plan.message
    assert beh.last is not None and beh.last.attempts == ()  # no OCP was solved
