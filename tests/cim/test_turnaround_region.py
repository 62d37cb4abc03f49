"""The real road around the turnaround rectangle (issue 15): the rectangle is straight, a road
that bends leaves it, so ``TurnaroundBehavior.plan(..., region=...)`` keeps the car's swept
footprint inside the drivable region it is given (a shorter rectangle, turning earlier or
later) and fails with the reason where no turn fits; without a region the plan is the
rectangle's alone. The checks are independent of the planner: the footprint is rebuilt here
from the car's dimensions along the drive runs the car is given (map frame) and tested with
shapely against the region; the bent roads are two shapely rectangles at a seeded angle,
placed in the map by a seeded rigid motion."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely import affinity

import rndf
from maneuvers import VehicleParams
from rndf import network_geometry
from ssti_plan.behaviors.result import BehaviorStatus
from ssti_plan.behaviors.turnaround import TurnaroundBehavior
from ssti_plan.behaviors.turnaround_region import (
    TURN_REGION_MARGIN_M,
    lanes_region,
    turn_region,
)
from ssti_plan.cim import TurnaroundRequest
from ssti_plan.messages import BehaviorKind, EgoState, Gear

V = VehicleParams()
WIDTH_M = 7.32  # two 3.66 m lanes, one each way
REQ = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, WIDTH_M / 2, 1, WIDTH_M, 20.0, 10.0)


class Placement:
    """A seeded rigid motion from the local frame (road centreline on y = 0, the ego's rear
    axle at (0, -W/4) heading +x, in the right lane) into the map."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.yaw = float(rng.uniform(-math.pi, math.pi))
        self.dx, self.dy = (float(v) for v in rng.uniform(-500.0, 500.0, 2))

    def geom(self, g: shapely.Geometry) -> shapely.Geometry:
        g = affinity.rotate(g, self.yaw, origin=(0.0, 0.0), use_radians=True)
        return affinity.translate(g, self.dx, self.dy)

    def ego(self) -> EgoState:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        x, y = 0.0, -WIDTH_M / 4
        return EgoState(0.0, self.dx + c * x - s * y, self.dy + s * x + c * y, self.yaw, 0.0)

    def to_local(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.dx, y - self.dy
        return c * dx + s * dy, -s * dx + c * dy, yaw - self.yaw


def bent_road(x_bend_m: float, angle_deg: float, width_m: float = WIDTH_M) -> shapely.Geometry:
    """A road of ``width_m`` along +x through the car, bent by ``angle_deg`` (positive:
    counter-clockwise) about the centreline at ``x_bend_m``: the straight rectangle the car
    stands in up to the bend, and beyond it (ahead for a positive x, behind for a negative
    one) a second rectangle turned by the angle."""
    h, far = 0.5 * width_m, 60.0
    if x_bend_m > 0:
        straight = shapely.box(-far, -h, x_bend_m, h)
        beyond = shapely.box(x_bend_m, -h, x_bend_m + far, h)
    else:
        straight = shapely.box(x_bend_m, -h, far, h)
        beyond = shapely.box(x_bend_m - far, -h, x_bend_m, h)
    return shapely.union(straight, affinity.rotate(beyond, angle_deg, origin=(x_bend_m, 0.0)))


def run_footprints(plan) -> list[shapely.Polygon]:
    """The car's rectangle at every sample of every drive run (0.25 m apart), from the
    run's path: the heading is the direction of travel, less pi in reverse."""
    ahead, behind, half = V.length_m - V.rear_overhang_m, V.rear_overhang_m, 0.5 * V.width_m
    out = []
    for run in plan.runs:
        back = math.pi if run.gear is Gear.REVERSE else 0.0
        for x, y, yaw in zip(run.path.x_m, run.path.y_m, run.path.yaw_rad, strict=True):
            c, s = math.cos(yaw - back), math.sin(yaw - back)
            out.append(shapely.Polygon([(x + c * bx - s * by, y + s * bx + c * by)
                                        for bx, by in ((ahead, half), (-behind, half),
                                                       (-behind, -half), (ahead, -half))]))
    return out


def outside_m2(plan, region: shapely.Geometry) -> float:
    """The area of the swept footprint outside ``region`` [m^2]."""
    return float(shapely.union_all(run_footprints(plan)).difference(region).area)


def assert_turned_inside(plan, region: shapely.Geometry, place: Placement) -> None:
    assert plan.success, plan.message
    assert plan.detail == "k_turn" and plan.runs
    grown = region.buffer(1e-3)
    assert all(grown.covers(p) for p in run_footprints(plan)), plan.message
    # it ends in the opposing lane's centre (y = +W/4), facing back, at rest
    end = plan.runs[-1].path
    back = math.pi if plan.runs[-1].gear is Gear.REVERSE else 0.0
    x, y, yaw = place.to_local(float(end.x_m[-1]), float(end.y_m[-1]),
                               float(end.yaw_rad[-1]) - back)
    assert abs(y - WIDTH_M / 4) < 0.2 and math.cos(yaw) < -0.99


def _bend(seed: int, ahead: bool) -> tuple[float, float]:
    """A seeded bend: ahead of the car (4.5..6 m ahead of the rear axle, the front is at
    3.8 m; 20..35 deg either way) or behind it (1.5..4.5 m behind, the road behind turning
    to the car's right, 15..35 deg)."""
    rng = np.random.default_rng(100 + seed)
    if ahead:
        return float(rng.uniform(4.5, 6.0)), float(rng.choice([-1.0, 1.0]) * rng.uniform(20, 35))
    return float(-rng.uniform(1.5, 4.5)), float(rng.uniform(15, 35))


@pytest.mark.parametrize("ahead", [True, False], ids=["bend_ahead", "bend_behind"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_bent_road_is_turned_on_inside_it(seed: int, ahead: bool) -> None:
    x_bend, angle = _bend(seed, ahead)
    place = Placement(np.random.default_rng(seed))
    region = place.geom(bent_road(x_bend, angle))
    ego = place.ego()
    beh = TurnaroundBehavior(V)
    # the rectangle's plan leaves the bent road
    plain = beh.plan(REQ, ego)
    assert plain.success and outside_m2(plain, region) > 0.01, (x_bend, angle)
    # with the region: inside it, by one of the alternatives, named in the message
    plan = beh.plan(REQ, ego, region=region)
    assert_turned_inside(plan, region, place)
    assert "shorter rectangle" in plan.message
    assert beh.tried[0].startswith("as requested: the footprint leaves the drivable region")


def test_a_bend_right_beside_the_front_is_turned_by_backing_up_first() -> None:
    # the road bends 0.3 m ahead of the front bumper, to the right: the rectangle leaves the
    # road beside the car, the straight road behind it holds the turn
    place = Placement(np.random.default_rng(7))
    region = place.geom(bent_road(V.front_length_m - 0.3, -30.0))
    plan = TurnaroundBehavior(V).plan(REQ, place.ego(), region=region)
    assert_turned_inside(plan, region, place)
    assert "earlier, backing up first" in plan.message
    assert plan.runs[0].gear is Gear.REVERSE


@pytest.mark.parametrize("seed", [0, 1])
def test_a_region_too_narrow_for_any_turn_fails_saying_where(seed: int) -> None:
    # the request says 7.32 m kerb to kerb, the road really is 4.6..6 m wide: no turn fits
    rng = np.random.default_rng(seed)
    width = float(rng.uniform(4.6, 6.0))
    place = Placement(rng)
    region = place.geom(shapely.box(-60.0, -WIDTH_M / 2, 60.0, -WIDTH_M / 2 + width))
    beh = TurnaroundBehavior(V)
    plan = beh.plan(REQ, place.ego(), region=region)
    assert not plan.success and plan.runs == ()
    assert plan.status is BehaviorStatus.INFEASIBLE
    assert "not wide or straight enough" in plan.message
    assert "leaves the drivable region beside the car itself" in plan.message
    assert "no part of it along the road inside the region holds the car's diagonal" \
        in plan.message
    # the same request on the road it describes turns
    assert beh.plan(REQ, place.ego()).success


def test_a_car_standing_outside_the_region_fails_before_any_solve() -> None:
    place = Placement(np.random.default_rng(3))
    region = place.geom(shapely.box(-60.0, 0.0, 60.0, WIDTH_M / 2))  # the opposing lane only
    beh = TurnaroundBehavior(V)
    plan = beh.plan(REQ, place.ego(), region=region)
    assert plan.status is BehaviorStatus.INFEASIBLE and beh.tried == ()
    assert "the car where it stands is not inside the drivable region" in plan.message


def test_no_region_is_the_rectangles_plan() -> None:
    place = Placement(np.random.default_rng(5))
    ego = place.ego()
    beh = TurnaroundBehavior(V)
    today = beh.plan(REQ, ego)
    none = beh.plan(REQ, ego, region=None)
    # a straight road that holds the rectangle: the same plan
    wide = beh.plan(REQ, ego, region=place.geom(bent_road(60.0, 0.0, WIDTH_M + 1.0)))
    for other in (none, wide):
        assert other.success and other.message == today.message
        assert len(other.runs) == len(today.runs)
        for a in ("t_s", "x_m", "y_m", "yaw_rad", "v_mps", "steer_rad"):
            np.testing.assert_array_equal(getattr(other.trajectory, a),
                                          getattr(today.trajectory, a))


class _Lanes:
    """A map's lane geometry as ``turn_region`` reads it."""

    def __init__(self, lanes: dict[str, tuple[np.ndarray, float]]) -> None:
        self.lanes = lanes

    def polygon(self, lane_id: str) -> shapely.Geometry:
        line, width = self.lanes[lane_id]
        return shapely.LineString(line).buffer(0.5 * width, cap_style="flat")

    def centerline(self, lane_id: str) -> np.ndarray:
        return self.lanes[lane_id][0]


def test_turn_region_joins_lanes_further_apart_than_their_widths() -> None:
    # two 3.66 m lanes with centres 5 m apart (a 1.34 m strip between the lane polygons)
    x = np.linspace(-40.0, 40.0, 9)
    geo = _Lanes({"1.1": (np.column_stack([x, np.zeros_like(x)]), 3.66),
                  "1.2": (np.column_stack([x[::-1], np.full_like(x, 5.0)]), 3.66)})
    assert not shapely.union(geo.polygon("1.1"), geo.polygon("1.2")).covers(
        shapely.box(-30.0, -1.83, 30.0, 6.83))
    region = turn_region(geo, ["1.1", "1.2"], 0.0)
    assert region.covers(shapely.box(-39.0, -1.83 + 1e-6, 39.0, 6.83 - 1e-6))
    assert not region.covers(shapely.box(-39.0, -2.0, 39.0, 7.0))
    # the margin grows it on every side
    grown = turn_region(geo, ["1.1", "1.2"])
    assert grown.covers(shapely.box(-39.0, -1.83 - TURN_REGION_MARGIN_M + 1e-3, 39.0,
                                    6.83 + TURN_REGION_MARGIN_M - 1e-3))
    assert lanes_region([geo.polygon("1.1")], margin_m=0.0).equals(geo.polygon("1.1").buffer(0))
    with pytest.raises(ValueError, match="no lane ids"):
        turn_region(geo, [])
    with pytest.raises(ValueError, match="margin_m"):
        lanes_region([geo.polygon("1.1")], margin_m=-0.1)


def test_ucfe_washington_st_pose_turns_inside_the_lanes() -> None:
    """The pose of the closed-loop run ucfe_closure_11_far (seed 0) where the K-turn starts,
    where Washington St (segment 11) bends: the region the navigator builds (the ego lane
    11.1 and the opposing lane 11.2, RNDF lane polygons 4.95 m apart) holds the turn."""
    net = rndf.load_builtin("ucfe")
    geo = network_geometry(net, 3.66)
    lanes = [rndf.LaneId(11, 1), *geo.neighbors(rndf.LaneId(11, 1)).opposing]
    assert lanes == [rndf.LaneId(11, 1), rndf.LaneId(11, 2)]
    region = turn_region(geo, lanes)
    ego = EgoState(30.3, -268.514, -226.914, -1.19374, 0.0)
    req = TurnaroundRequest(BehaviorKind.K_TURN, 0, 1, 5.488, 1, 9.146, 18.29, 14.0)
    plan = TurnaroundBehavior(V).plan(req, ego, region=region)
    assert plan.success, plan.message
    grown = region.buffer(1e-3)
    assert all(grown.covers(p) for p in run_footprints(plan))


def test_a_bend_and_a_static_box_together_within_the_work_budget(monkeypatch) -> None:
    """A road bending right 5.5 m ahead and a 1 m box in the opposing lane beside the car:
    the turn avoids both, and the alternatives after the first attempt spend no more solver
    work (IPOPT iterations x phases) than ``ALTERNATIVES_WORK``."""
    import ssti_plan.behaviors.turnaround as bt
    from ssti_plan.perception import ObstacleBox

    calls = []
    real = bt.plan_turnaround

    def record(*args, **kwargs):
        res = real(*args, **kwargs)
        calls.append(res)
        return res

    monkeypatch.setattr(bt, "plan_turnaround", record)
    place = Placement(np.random.default_rng(1))
    region = place.geom(bent_road(5.5, -25.0))
    c, s = math.cos(place.yaw), math.sin(place.yaw)
    bx, by = 1.4, 1.5  # local frame: the opposing lane's centre is at y = +1.83
    box = ObstacleBox("box", place.dx + c * bx - s * by, place.dy + s * bx + c * by, place.yaw,
                      1.0, 1.0, 0.0, 0.0)
    plan = TurnaroundBehavior(V).plan(REQ, place.ego(), [box], region=region)
    assert_turned_inside(plan, region, place)
    body = shapely.Polygon(box.corners_xy())
    assert not any(p.intersects(body) for p in run_footprints(plan))
    assert "'box'" in plan.message
    work = sum(a.iterations * a.n_phases for r in calls[1:] for a in r.attempts)
    assert len(calls) >= 2 and work <= bt.ALTERNATIVES_WORK
