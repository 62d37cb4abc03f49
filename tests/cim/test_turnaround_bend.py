"""Turnarounds where the road bends (issue 15.2/15.3): when no turn fits where the car stands,
``TurnaroundBehavior.plan(..., region=..., lane=...)`` looks elsewhere along the lane (backing
up further, driving on towards the blockage: the rectangle aligned with the lane there) and
drives there first; the turn keeps ``region_margin_m`` to the region's edge where the road
allows it, less where it does not; when nothing fits anywhere it fails at once, saying what it
tried, and the run ends ``unreachable`` naming the turnaround.

The checks are independent of the planner: the footprints are rebuilt from the drive runs the
car is given (``run_footprints``) and tested with shapely against the region and the barriers;
the real-map poses are built as the closed loop makes them (the car stops a seeded distance
before a seeded closure on NQE Carolina Ave, in its bend, and backs up 13 m straight), not
copied from a run."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

from maneuvers import VehicleParams
from ssti_plan.behaviors.result import BehaviorStatus
from ssti_plan.behaviors.turnaround import TurnaroundBehavior
from ssti_plan.behaviors.turnaround_region import lane_paths_region
from ssti_plan.behaviors.turnaround_stations import approach_path
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.messages import BehaviorKind, EgoState, Gear
from ssti_plan.path import ReferencePath
from ssti_plan.perception import ObstacleBox
from tests.cim.test_turnaround_region import run_footprints
from tests.conftest import requires_shared

V = VehicleParams()


def _kappa_ok(plan) -> bool:
    return all(float(np.max(np.abs(r.path.kappa_1pm))) <= 1.02 / V.min_turn_radius_m
               for r in plan.runs)


def _clear(plan, obstacles: list[ObstacleBox]) -> bool:
    walls = shapely.union_all([shapely.Polygon(o.corners_xy()) for o in obstacles])
    return not any(p.intersects(walls) for p in run_footprints(plan))


# ---- the real map: NQE Carolina Ave (11.1 / 11.2, 4.88 m lanes), closed past its bend -------


@pytest.fixture(scope="module")
def carolina():
    """(lane 11.1's path, lane 11.2's path, the region the Navigator builds, the station of
    11.1.8 on 11.1's path) on the NQE map."""
    from benchmarks import blockages as B

    case = next(c for c in B.CASES if c.name == "nqe_closure_11")
    if B.map_source(case) is None:
        pytest.skip("the shared NQE map is absent")
    sim = B._unblocked(case)
    from rndf import LaneId, WaypointId

    ego_lane, opp_lane = LaneId(11, 1), LaneId(11, 2)
    paths = [sim.paths.lane_path(i)[0] for i in (ego_lane, opp_lane)]
    widths = [sim.net.lane(i).width_m or 3.66 for i in (ego_lane, opp_lane)]
    region = lane_paths_region([(p.xy, w) for p, w in zip(paths, widths, strict=True)])
    wp = sim.net.waypoint(WaypointId(11, 1, 8))
    s8 = paths[0].project(wp.x_m, wp.y_m).s_m
    return paths[0], paths[1], region, s8, widths[0]


def _closure(lane: ReferencePath, opp: ReferencePath, s_m: float, width_m: float
             ) -> list[ObstacleBox]:
    """A barrier across both lanes at station ``s_m`` of ``lane`` (1 m deep, one lane wide
    each, as the campaign's closures)."""
    out = []
    x, y, yaw, _ = lane.sample(s_m)
    so = opp.project(x, y).s_m
    for k, (bx, by, byaw) in enumerate(((x, y, yaw), opp.sample(so)[:3])):
        out.append(ObstacleBox(f"wall{k}", bx, by, byaw, 1.0, width_m + 0.1))
    return out


def _stood(lane: ReferencePath, opp: ReferencePath, s_block: float, rng: np.random.Generator,
           width_m: float) -> tuple[EgoState, TurnaroundRequest]:
    """Where the closed loop leaves the car before its turn: stopped with its front 4..8 m
    before the barrier, then backed up 13 m straight (its heading is the lane's where it
    stopped, not where it stands), and the CIM's request there."""
    front = V.length_m - V.rear_overhang_m
    s_stop = s_block - 0.5 - front - float(rng.uniform(4.0, 8.0))
    x, y, yaw, _ = lane.sample(s_stop)
    x, y = x - 13.0 * math.cos(yaw), y - 13.0 * math.sin(yaw)
    ego = EgoState(40.0, x, y, yaw, 0.0)
    s_car = lane.project(x, y).s_m
    cx, cy, _, _ = lane.sample(s_car)
    ox, oy, _, _ = opp.sample(opp.project(cx, cy).s_m)
    lateral = math.hypot(ox - cx, oy - cy)
    ahead = s_block - 0.5 - s_car - 1.0
    return ego, TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, lateral, 1, lateral + width_m,
                                  ahead, 14.0)


@requires_shared
@pytest.mark.parametrize("seed", range(4))
def test_a_turn_by_the_bend_of_carolina_ave_is_found(carolina, seed: int) -> None:
    lane, opp, region, s8, width = carolina
    rng = np.random.default_rng(1500 + seed)
    s_block = s8 + 10.0 + float(rng.uniform(-5.0, 5.0))  # the campaign's jitter
    walls = _closure(lane, opp, s_block, width)
    ego, req = _stood(lane, opp, s_block, rng, width)
    t0 = time.perf_counter()
    plan = TurnaroundBehavior(V).plan(req, ego, walls, region=region, lane=lane)
    assert time.perf_counter() - t0 < 20.0
    assert plan.success, plan.message
    grown = region.buffer(1e-3)
    assert all(grown.covers(p) for p in run_footprints(plan)), plan.message
    assert _clear(plan, walls), plan.message
    assert _kappa_ok(plan)
    # it ends facing back along the road, in the opposing lane
    end = plan.runs[-1]
    back = math.pi if end.gear is Gear.REVERSE else 0.0
    ex, ey, eyaw = float(end.path.x_m[-1]), float(end.path.y_m[-1]), \
        float(end.path.yaw_rad[-1]) - back
    pr = opp.project(ex, ey)
    assert abs(pr.lateral_m) < 0.5 * width
    assert math.cos(eyaw - opp.sample(pr.s_m)[2]) > 0.9
    # the moves are numbered as one turnaround
    labels = [m.label for r in plan.runs for m in r.marks if m.kind == "turnaround"]
    assert labels == [f"{plan.detail} move {k + 1}/{len(plan.runs)}"
                      for k in range(len(plan.runs))]


@requires_shared
def test_carolina_ave_end_to_end_completes_on_unseen_seeds() -> None:
    """The campaign's case nqe_closure_11 on seeds the campaign does not run: the closure's
    position and the LIDAR noise vary; the car turns near the bend and completes (0
    collisions, 0 road violations)."""
    from benchmarks import blockages as B

    case = next(c for c in B.CASES if c.name == "nqe_closure_11")
    for seed in (7, 11):
        out = B.run_one(case, seed)
        assert out is not None
        assert out.ok, (seed, out.why, out.events)
        assert out.moves >= 2


# ---- synthetic roads ------------------------------------------------------------------------

WIDTH_M = 7.32
REQ = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, WIDTH_M / 2, 1, WIDTH_M, 20.0, 10.0)


def _straight_lane(length_m: float = 120.0) -> ReferencePath:
    """The ego lane's centre along +x from x = -length/2 at y = -W/4."""
    xs = np.linspace(-0.5 * length_m, 0.5 * length_m, 241)
    return ReferencePath.from_points(np.column_stack([xs, np.full_like(xs, -WIDTH_M / 4)]))


def test_a_margin_is_kept_where_the_road_allows_it() -> None:
    # a straight road 0.5 m wider than its lanes each side: the turn stays 0.25 m inside
    region = shapely.box(-60.0, -WIDTH_M / 2 - 0.5, 60.0, WIDTH_M / 2 + 0.5)
    ego = EgoState(0.0, 0.0, -WIDTH_M / 4, 0.0, 0.0)
    plan = TurnaroundBehavior(V).plan(REQ, ego, region=region, lane=_straight_lane())
    assert plan.success, plan.message
    inner = region.buffer(-0.25 + 1e-3)
    assert all(inner.covers(p) for p in run_footprints(plan))


def test_less_margin_when_the_road_does_not_allow_it() -> None:
    # a margin no turn can keep (3 m on a 8.3 m road): the turn with less, not none
    region = shapely.box(-60.0, -WIDTH_M / 2 - 0.5, 60.0, WIDTH_M / 2 + 0.5)
    ego = EgoState(0.0, 0.0, -WIDTH_M / 4, 0.0, 0.0)
    tb = TurnaroundBehavior(V, region_margin_m=3.0)
    plan = tb.plan(REQ, ego, region=region, lane=_straight_lane())
    assert plan.success, plan.message
    assert "inside the drivable region" not in plan.message
    # the first pass (3 m inside) found nothing; the turn is the one on the region itself
    assert not tb.tried[0].endswith(": ok")
    assert "here, on the region itself: as requested: ok" in tb.tried
    grown = region.buffer(1e-3)
    assert all(grown.covers(p) for p in run_footprints(plan))


def test_a_box_in_the_turn_area_is_turned_clear_of_by_backing_up_along_the_lane() -> None:
    # a parked car across the opposing lane abreast the ego, the road straight: the turn
    # starts elsewhere along the lane (or around it), never through it
    region = shapely.box(-60.0, -WIDTH_M / 2 - 0.5, 60.0, WIDTH_M / 2 + 0.5)
    ego = EgoState(0.0, 0.0, -WIDTH_M / 4, 0.0, 0.0)
    parked = [ObstacleBox("parked", 2.0, WIDTH_M / 4, 0.0, 4.8, 1.9)]
    plan = TurnaroundBehavior(V).plan(REQ, ego, parked, region=region, lane=_straight_lane())
    assert plan.success, plan.message
    assert _clear(plan, parked)
    assert _kappa_ok(plan)


def test_the_approach_leaves_the_cars_line_for_the_lane() -> None:
    # the car 0.4 m off the centre, 8 deg off its heading: the drive back along a straight
    # lane starts on the car's line and ends on the centre with the lane's heading
    lane = _straight_lane()
    ego = EgoState(0.0, 0.0, -WIDTH_M / 4 + 0.4, math.radians(8.0), 0.0)
    path = approach_path(lane, ego, 12.0)
    assert path is not None
    assert math.hypot(path.x_m[0] - ego.x_m, path.y_m[0] - ego.y_m) < 1e-6
    assert math.cos(path.yaw_rad[0] - (ego.yaw_rad + math.pi)) > 0.999
    assert abs(path.y_m[-1] + WIDTH_M / 4) < 1e-6 and abs(path.x_m[-1] + 12.0) < 0.2
    assert math.cos(path.yaw_rad[-1] - math.pi) > 0.999
    assert approach_path(lane, ego, 100.0) is None  # beyond the lane's start


def test_no_room_anywhere_fails_promptly_saying_what_was_tried() -> None:
    # a 5.4 m road (the car is 4.9 m long): no turn here nor anywhere along the lane
    region = shapely.box(-60.0, -2.7, 60.0, 2.7)
    req = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, 2.7, 1, 5.4, 20.0, 10.0)
    ego = EgoState(0.0, 0.0, -1.35, 0.0, 0.0)
    lane = ReferencePath.from_points(np.array([[-60.0, -1.35], [60.0, -1.35]]))
    tb = TurnaroundBehavior(V)
    t0 = time.perf_counter()
    plan = tb.plan(req, ego, region=region, lane=lane)
    assert time.perf_counter() - t0 < 10.0
    assert plan.status in (BehaviorStatus.INFEASIBLE, BehaviorStatus.SOLVER_FAILED)
    assert not plan.runs
    assert "no turn fits where the car stands nor at" in plan.message
    assert "along the lane" in plan.message and "tried:" in plan.message


def test_invalid_settings_are_refused() -> None:
    for kw in ({"region_margin_m": -0.1}, {"max_backup_m": math.nan}, {"max_stations": -1}):
        with pytest.raises(ValueError):
            TurnaroundBehavior(V, **kw)


def test_no_turn_anywhere_ends_the_run_unreachable_naming_the_turnaround(monkeypatch) -> None:
    """The DARPA closure of New York Rd with a planner allowed no K-turn at all (no phase
    count to try): no turn where the car stands nor along the lane, the reroute from where
    it stands finds no way past the closure, and the run ends ``unreachable`` at once (well
    before half its time limit), the reason naming the turnaround."""
    from dataclasses import replace as dc_replace

    import yaml

    from benchmarks import blockages as B
    from ssti_plan.behaviors import navigator_turnaround
    from ssti_plan.behaviors.turnaround import DEFAULT_TURNAROUND_CONFIG
    from ssti_plan.config import default_config
    from ssti_plan.sim.scenario import parse_scenario
    from ssti_plan.sim.simulator import Simulation

    def no_k_turn(vehicle, config=None):
        return TurnaroundBehavior(vehicle, dc_replace(config or DEFAULT_TURNAROUND_CONFIG,
                                                      max_phases=1, phase_limit=1))

    monkeypatch.setattr(navigator_turnaround, "TurnaroundBehavior", no_k_turn)
    case = next(c for c in B.CASES if c.name == "darpa_closure_4_kturn")
    prep = B.prepare(case, 3)
    assert prep is not None
    t0 = time.perf_counter()
    res = Simulation(parse_scenario(yaml.safe_dump(prep[0]), case.name), default_config()).run()
    assert time.perf_counter() - t0 < 120.0
    assert res.outcome == "unreachable", [(e.t_s, e.kind, e.detail[:80]) for e in res.events]
    assert res.sim_time_s < 0.5 * case.time_limit_s
    assert res.unreachable is not None and res.unreachable["excluded"]
    assert "no turnaround: no turn fits where the car stands" in res.unreachable["reason"]
    assert res.collisions == 0
