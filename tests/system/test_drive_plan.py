"""Basic Mobility's geometry: routes on the real DARPA maps become drivable paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from maneuvers import LaneChangeComfort, VehicleParams, lane_change_length
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.messages import Gear
from ssti_plan.path import fillet
from ssti_plan.routing import RoutePlanner

VEH = VehicleParams()


@pytest.fixture(scope="module")
def sample_plan():
    net = rndf.load_builtin("darpa_sample")
    mdf = rndf.load_builtin("darpa_sample_mdf")
    route = RoutePlanner(net, mission=mdf).mission()
    return net, mdf, route, DrivePlanner(net, mdf, VEH).plan(route)


def test_sample_mission_checkpoints_in_mdf_order(sample_plan) -> None:
    _, mdf, _, plan = sample_plan
    # the mission starts on its first checkpoint; every later one is marked, in order
    assert plan.checkpoints() == tuple(str(c) for c in mdf.checkpoints[1:])


def test_sample_plan_curvature_within_turn_radius(sample_plan) -> None:
    _, _, _, plan = sample_plan
    worst = max(float(np.abs(r.path.kappa_1pm).max()) for r in plan.runs)
    assert worst * VEH.min_turn_radius_m <= 1.0


def test_sample_plan_is_continuous_and_uniform(sample_plan) -> None:
    _, _, _, plan = sample_plan
    for run in plan.runs:
        steps = np.hypot(np.diff(run.path.x_m), np.diff(run.path.y_m))
        assert steps.max() < 0.51 and steps.min() > 0.0
        dyaw = np.abs(np.diff(run.path.yaw_rad))
        assert dyaw.max() < 0.1  # no heading jumps between 0.5 m samples
    # consecutive runs join where the gear changes
    for a, b in zip(plan.runs, plan.runs[1:], strict=False):
        gap = math.hypot(a.path.x_m[-1] - b.path.x_m[0], a.path.y_m[-1] - b.path.y_m[0])
        assert gap < 1e-6
        assert a.gear != b.gear


def test_parking_spots_entered_forward_left_in_reverse(sample_plan) -> None:
    _, _, route, plan = sample_plan
    spots = sum(1 for n in route.nodes if n.b != 0 and n.a == 14 and n.c == 2)
    gears = [r.gear for r in plan.runs]
    assert gears.count(Gear.REVERSE) == spots == 2
    assert gears[0] is Gear.DRIVE and gears[-1] is Gear.DRIVE


def test_stop_signs_on_route_are_marked_at_their_waypoints(sample_plan) -> None:
    net, _, route, plan = sample_plan
    stops = {w for lane in net.lanes() for w in lane.stops}
    # every stop waypoint the route passes (except the start) is a stop mark
    expected = sum(1 for n in route.nodes[1:] if n in stops)
    marks = [m for r in plan.runs for m in r.marks_of("stop_sign")]
    assert len(marks) == expected > 5
    for run in plan.runs:
        for m in run.marks_of("stop_sign"):
            w = net.waypoint(m.label)
            pr = run.path.project(w.x_m, w.y_m, hint_s_m=m.s_m, window_m=5.0)
            # the stop is where the path passes the waypoint (along-track), even where a
            # corner-rounded centreline passes beside a waypoint placed on the corner
            assert pr.s_m == pytest.approx(m.s_m, abs=0.05)
            assert abs(pr.lateral_m) < 1.5


def test_speed_caps_respect_limits_and_curves(sample_plan) -> None:
    _, mdf, _, plan = sample_plan
    top = max(s.max_mps for s in mdf.speed_limits if s.max_mph)
    for run in plan.runs:
        assert np.all(run.v_cap_mps > 0)
        assert np.all(run.v_cap_mps <= top + 1e-9)
        lat = run.v_cap_mps**2 * np.abs(run.path.kappa_1pm)
        assert np.all(lat <= 2.0 + 1e-6)
        if run.gear is Gear.REVERSE:
            assert np.all(run.v_cap_mps <= VEH.max_reverse_speed_mps)


def test_lane_change_longer_at_speed_or_speed_capped(sample_plan) -> None:
    _, _, _, plan = sample_plan
    changes = [(r, m) for r in plan.runs for m in r.marks_of("lane_change")]
    assert changes, "the sample mission changes lanes on segment 6"
    for run, m in changes:
        length = m.end_s_m - m.s_m
        i0, i1 = run.path.index_at(m.s_m), run.path.index_at(m.end_s_m)
        v = float(run.v_cap_mps[i0:i1].max())
        need = lane_change_length(v, 3.0, VEH, LaneChangeComfort()).comfortable_m
        # either a full comfortable change at the cap, or the cap lowered until it is one
        assert length >= need * 0.8
        assert m.side in ("left", "right")


@pytest.mark.parametrize("mdf_name", ["ucfe_mdf_1", "ucfe_mdf_2", "ucfe_mdf_3"])
def test_final_event_missions_plan_end_to_end(mdf_name: str) -> None:
    net = rndf.load_builtin("ucfe")
    mdf = rndf.load_builtin(mdf_name)
    route = RoutePlanner(net, mission=mdf).mission()
    plan = DrivePlanner(net, mdf, VEH).plan(route)
    assert plan.checkpoints() == tuple(str(c) for c in mdf.checkpoints[1:])
    worst = max(float(np.abs(r.path.kappa_1pm).max()) for r in plan.runs)
    # a few UCFE corners are tighter than R_min in the map itself (see docs/mobility.md)
    assert worst * VEH.min_turn_radius_m < 2.0


def test_fillet_known_right_angle() -> None:
    # corner at the origin: in along +x from (-20, 0), out along +y to (0, 20)
    f = fillet((-20.0, 0.0), 0.0, (0.0, 20.0), math.pi / 2, 6.0)
    assert f is not None
    retract, extend, radius = f
    assert (retract, extend) == (0.0, 0.0)
    assert radius == pytest.approx(20.0)  # the largest arc that fits: tangent length 20
    f = fillet((-3.0, 0.0), 0.0, (0.0, 4.0), math.pi / 2, 6.0)
    assert f == pytest.approx((3.0, 2.0, 6.0))
    assert fillet((0.0, 0.0), 0.0, (10.0, 0.0), 0.0, 6.0) is None  # straight: no corner


@pytest.mark.parametrize("before_m", [3.0, 8.0, 15.0])
def test_from_a_pose_just_before_the_checkpoint_the_plan_is_the_lane_up_to_it(before_m) -> None:
    """A route from a pose whose next lane point ahead is the checkpoint itself has one node
    (campaign seed 2007, NQE: after a turnaround 12 m before checkpoint 27 every reroute
    raised "a route needs at least two nodes" and the car stood to its time limit). The plan
    is the lane from the car to the checkpoint, with its mark."""
    from ssti_plan.routing import Pose

    net = rndf.load_builtin("darpa_sample")
    routes = RoutePlanner(net)
    paths = DrivePlanner(net, None, VehicleParams())
    cp = next(c for c in sorted(net.checkpoints(), key=lambda c: c.checkpoint_id)
              if c.waypoint_id.c > 2)
    path, _ = paths.lane_path(cp.waypoint_id.lane_id)
    s_cp = path.project(*paths.node_xy(cp.waypoint_id)).s_m
    x, y, yaw, _ = path.sample(s_cp - before_m)
    route = routes.mission([cp.checkpoint_id], start=Pose(x, y, yaw))
    plan = paths.plan(route, start_xy_yaw=(x, y, yaw))
    (run,) = plan.runs
    assert run.path.length_m == pytest.approx(before_m, abs=0.6)
    (mark,) = run.marks_of("checkpoint")
    assert mark.label == str(cp.checkpoint_id)
    assert mark.s_m == pytest.approx(run.path.length_m, abs=0.6)


def test_a_zone_exit_a_metre_from_its_lane_is_a_straight_hop() -> None:
    """UCFE 61.0.3 -> 35.1.1: the perimeter exit and the lane's first waypoint are 1.1 m
    apart, headings 2 degrees apart; every Dubins word at the zone radius is a 40-50 m loop
    (the car drove one off the road for 7 s). Such a hop is the straight line."""
    from rndf import WaypointId

    net = rndf.load_builtin("ucfe")
    paths = DrivePlanner(net, None, VehicleParams())
    u, v = WaypointId.parse("61.0.3"), WaypointId.parse("35.1.1")
    p0, p1 = paths.node_xy(u), paths.node_xy(v)
    h1 = paths.node_heading_rad(v)
    pts = paths._zone_link(p0, h1 - 0.04, p1, h1, u, v)
    length = float(np.sum(np.hypot(*np.diff(np.asarray(pts), axis=0).T)))
    assert length == pytest.approx(math.dist(p0, p1), abs=0.05)
    # a real turn is still a turn: the same exit from a heading 90 degrees off
    turned = paths._zone_link(p0, h1 + math.pi / 2, p1, h1, u, v)
    assert float(np.sum(np.hypot(*np.diff(np.asarray(turned), axis=0).T))) > 5.0


@pytest.mark.parametrize("map_name", ["darpa_sample", "ucfe"])
def test_a_lane_change_into_an_exit_waypoint_leaves_the_turn_its_room(map_name) -> None:
    """Every route lane change u -> v that ends at an exit waypoint v followed by the turn
    v -> w: the change ends early enough on v's lane for the turn's corner fillet, so the
    plan stays within the car's curvature limit. With the change ending at v itself the turn
    had no room behind and came out at 1.11 x the limit (DARPA sample 1.1.4 -> 1.2.6 ->
    4.1.1, the plan after a lane change was given up for a speeder)."""
    from shapely.geometry import Polygon

    from ssti_plan.routing import EdgeKind, Leg, Route
    from ssti_plan.sim.road import drivable_region

    net = rndf.load_builtin(map_name)
    routes = RoutePlanner(net)
    paths = DrivePlanner(net, None, VEH)
    g = routes.graph
    road = drivable_region(net, paths, 3.66, margin_m=0.0)
    front, rear, half_w = VEH.length_m - VEH.rear_overhang_m, VEH.rear_overhang_m, VEH.width_m / 2
    exits: dict[int, list[int]] = {}
    for a, b, k in zip(g.src, g.dst, g.kind, strict=True):
        if k == EdgeKind.EXIT:
            exits.setdefault(int(a), []).append(int(b))
    checked = 0
    for a, b, k in zip(g.src, g.dst, g.kind, strict=True):
        if k != EdgeKind.LANE_CHANGE or int(b) not in exits:
            continue
        u, v = g.ids[int(a)], g.ids[int(b)]
        before = rndf.WaypointId(u.a, u.b, u.c - 1)  # from the lane point before the change
        if u.c < 2 or before not in g.index:
            continue
        for w_i in exits[int(b)]:
            w = g.ids[w_i]
            after = rndf.WaypointId(w.a, w.b, w.c + 1)  # on along the lane turned into
            if after not in g.index:
                continue
            nodes = (before, u, v, w, after)
            kinds = (EdgeKind.ALONG, EdgeKind.LANE_CHANGE, EdgeKind.EXIT, EdgeKind.ALONG)
            route = Route((Leg(0, before, after, nodes, kinds, 0.0, 0.0, 0.0),))
            plan = paths.plan(route)
            worst = max(float(np.abs(r.path.kappa_1pm).max()) for r in plan.runs)
            assert worst * VEH.min_turn_radius_m <= 1.0 + 1e-6, f"{u}->{v}->{w}: {worst}"
            run = plan.runs[0]
            (lc,) = run.marks_of("lane_change")
            (turn,) = run.marks_of("turn")
            assert lc.end_s_m is not None and lc.end_s_m <= turn.s_m + 1e-6
            # the change is made beside both lanes: never past lane A's end where only B is
            # (1.1.4 is 1.1's last waypoint, 1.2.6 lies 47 m further on 1.2)
            # the car's footprint stays on the two lanes (and the road between them) over
            # the change and the turn
            for sm in np.arange(lc.s_m, turn.end_s_m or turn.s_m, 0.5):
                x, y, yaw, _ = run.path.sample(float(sm))
                c, sn = math.cos(yaw), math.sin(yaw)
                corners = [(x + a * c - b * sn, y + a * sn + b * c) for a, b in (
                    (front, half_w), (front, -half_w), (-rear, -half_w), (-rear, half_w))]
                out = Polygon(corners).difference(road).area
                assert out <= 0.05, f"{u}->{v}->{w}: {out:.2f} m2 off the road at s {sm:.0f}"
            checked += 1
    assert checked > 0, "no lane change into an exit waypoint on the shortest routes"


def test_every_route_lane_change_of_the_victorville_map_can_be_planned(shared_rndf_dir) -> None:
    """Each of Victorville's ~3,300 lane-change edges, driven from the lane point before it to
    the one after, gives a plan (campaign seed 3138: the change-beside-lane-A rule, applied
    to 2.1.13 -> 2.2.14 where B's start lies beside A's end, left no room and the run ended
    in an internal PlanError). Sampled with a fixed seed to keep the test short; the curvature
    stays within the limit but for 13.6.6 -> 13.4.85 (1.05, as before the rule)."""
    from ssti_plan.routing import EdgeKind, Leg, Route

    net = rndf.load(shared_rndf_dir / "cornell_victorville_1.2.rndf")
    assert isinstance(net, rndf.RoadNetwork)
    routes = RoutePlanner(net)
    paths = DrivePlanner(net, None, VEH)
    g = routes.graph
    edges = [(g.ids[int(a)], g.ids[int(b)]) for a, b, k in zip(g.src, g.dst, g.kind, strict=True)
             if k == EdgeKind.LANE_CHANGE]
    rng = np.random.default_rng(3138)
    picked = [edges[i] for i in rng.choice(len(edges), size=min(600, len(edges)), replace=False)]
    picked.append((rndf.WaypointId.parse("2.1.13"), rndf.WaypointId.parse("2.2.14")))
    planned, over = 0, []
    for u, v in picked:
        before = rndf.WaypointId(u.a, u.b, u.c - 1)
        after = rndf.WaypointId(v.a, v.b, v.c + 1)
        if u.c < 2 or before not in g.index or after not in g.index:
            continue
        kinds = (EdgeKind.ALONG, EdgeKind.LANE_CHANGE, EdgeKind.ALONG)
        plan = paths.plan(Route((Leg(0, before, after, (before, u, v, after), kinds,
                                     0.0, 0.0, 0.0),)))
        worst = max(float(np.abs(r.path.kappa_1pm).max()) for r in plan.runs)
        if worst * VEH.min_turn_radius_m > 1.0 + 1e-6:
            over.append(f"{u}->{v}")
        planned += 1
    assert planned > 400
    assert set(over) <= {"13.6.6->13.4.85"}, over
