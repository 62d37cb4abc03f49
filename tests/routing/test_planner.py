"""Legs, missions, reroutes with exclusions, pose starts, travel times and NoRoute."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra
from tinymap import tiny_mdf_text

import rndf
from rndf import WaypointId as W
from ssti_plan.routing import (
    EdgeKind,
    Exclusion,
    LaneStretch,
    NoRoute,
    Pose,
    RoutePlanner,
    RoutingParams,
)


def _assert_path_is_in_graph(planner: RoutePlanner, nodes) -> None:
    lookup = planner.graph.edge_lookup()
    idx = [planner.graph.index[n] for n in nodes]
    for u, v in zip(idx, idx[1:], strict=False):
        assert (u, v) in lookup, f"{planner.graph.ids[u]} -> {planner.graph.ids[v]} is no edge"


def test_lane_change_to_reach_the_exit_lane(tiny_planner: RoutePlanner) -> None:
    leg = tiny_planner.route("1.1.1", "2.1.3").legs[0]
    # 1.1.11 also exits to 2.1.1: the cheapest way stays on 1.1 (no lane-change penalty)
    assert leg.lane_changes == ()
    leg = tiny_planner.route("1.1.1", "1.2.11").legs[0]
    assert len(leg.lane_changes) == 1
    lc = leg.lane_changes[0]
    assert lc.side == "right" and lc.lateral_m == pytest.approx(3.5)
    assert leg.kinds.count(EdgeKind.LANE_CHANGE) == 1
    # 10 pieces of 20 m, one of which replaced by the lane change (longer than 20 m)
    assert 200.0 < leg.length_m < 202.0


def test_mission_visits_checkpoints_in_order_with_repeats(tiny_net) -> None:
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2, 3, 4, 1, 1]))
    p = RoutePlanner(tiny_net, mission=mdf)
    route = p.mission()
    assert [leg.checkpoint for leg in route.legs] == [2, 3, 4, 1, 1]
    cps = [tiny_net.checkpoint(c) for c in mdf.checkpoints]
    assert route.legs[0].from_id == cps[0]
    assert [leg.to_id for leg in route.legs] == cps[1:]
    for a, b in zip(route.legs, route.legs[1:], strict=False):
        assert a.to_id == b.from_id
    # the same checkpoint twice in a row: a loop that leaves and comes back
    loop = route.legs[-1]
    assert loop.from_id == loop.to_id == cps[0] and len(loop.nodes) > 2 and loop.length_m > 0
    _assert_path_is_in_graph(p, route.nodes)
    # the U-turn at the dead end is used to reach checkpoint 2 (on 2.2)
    assert EdgeKind.U_TURN in route.legs[0].kinds
    # and the zone for checkpoint 3 (a spot)
    assert EdgeKind.ZONE in route.legs[1].kinds


def test_travel_time_uses_the_mdf_speed_limits(tiny_net) -> None:
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2]))
    p = RoutePlanner(tiny_net, mission=mdf)
    leg = p.route("1.2.1", "1.2.5").legs[0]
    assert leg.travel_time_s == pytest.approx(80.0 / (20 * 0.44704))
    leg = p.route("2.1.1", "2.1.3").legs[0]
    assert leg.travel_time_s == pytest.approx(40.0 / (10 * 0.44704))
    leg = p.route("3.1.1", "3.1.2").legs[0]  # segment 3 has no limit: the default speed
    assert leg.travel_time_s == pytest.approx(leg.length_m / RoutingParams().default_speed_mps)


def test_exclusion_forces_a_detour_and_is_never_passed(tiny_planner: RoutePlanner) -> None:
    base = tiny_planner.route("1.2.1", "1.2.11").legs[0]
    assert W.parse("1.2.6") in base.nodes
    r = tiny_planner.reroute("1.2.1", "1.2.11", Exclusion.of("1.2.6"))
    leg = r.legs[0]
    assert W.parse("1.2.6") not in leg.nodes
    assert [c.side for c in leg.lane_changes] == ["left", "right"]
    assert leg.cost > base.cost
    r = tiny_planner.reroute("1.2.1", "1.2.11", Exclusion.of("1.2.5-1.2.7"))
    assert not set(r.nodes) & {W.parse(f"1.2.{k}") for k in (5, 6, 7)}


def test_no_route_names_the_leg_and_why(tiny_planner: RoutePlanner) -> None:
    both = Exclusion.of(LaneStretch(W.parse("1.1.5"), W.parse("1.1.8")), "1.2.5-1.2.8")
    with pytest.raises(NoRoute) as info:
        tiny_planner.route("1.2.1", "2.1.3", both)
    assert info.value.leg == 0 and info.value.to_id == W.parse("2.1.3")
    assert "leg 0" in str(info.value) and "1.2.1" in str(info.value)
    with pytest.raises(NoRoute, match="goal 2.1.3 is excluded"):
        tiny_planner.route("1.2.1", "2.1.3", Exclusion.of("2.1.3"))
    with pytest.raises(NoRoute, match="excluded on the only way"):
        tiny_planner.route("2.1.2", "2.2.5", Exclusion.of("2.1.6"))  # a single-lane dead end
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2, 4]))
    with pytest.raises(NoRoute) as info:
        tiny_planner.mission(mdf, exclude=Exclusion.of("3.1.2"))
    assert info.value.leg == 1  # checkpoint 2 -> 4 passes 3.1.2, the only way back


def test_unknown_ids_are_key_errors(tiny_planner: RoutePlanner) -> None:
    with pytest.raises(KeyError, match="9.9.9"):
        tiny_planner.route("1.2.1", "9.9.9")
    with pytest.raises(KeyError, match="8.1.1"):
        tiny_planner.route("1.2.1", "1.2.3", Exclusion.of("8.1.1"))
    with pytest.raises(ValueError, match="malformed"):
        Exclusion.of("1.2")


def test_pose_start_between_waypoints(tiny_planner: RoutePlanner) -> None:
    leg = tiny_planner.route(Pose(47.0, 0.3, 0.02), "1.2.6").legs[0]
    assert leg.nodes[0] == W.parse("1.2.4")  # 1.2.3 is at x = 40, behind the car
    assert leg.start is not None and leg.start.s_m == pytest.approx(47.0)
    assert leg.start.distance_m == pytest.approx(13.0)
    assert leg.length_m == pytest.approx(13.0 + 40.0)
    # heading west at the same spot: no westbound lane there within reach -> 2.2 is far;
    # a pose facing west on lane 2.1's position snaps to the westbound 2.2 instead
    leg = tiny_planner.route(Pose(305.0, 1.0, math.pi), "2.2.11").legs[0]
    assert leg.start is not None and str(leg.start.lane) == "2.2"
    with pytest.raises(NoRoute, match="no lane"):
        tiny_planner.route(Pose(5000.0, 5000.0, 0.0), "1.2.6")


def test_a_pose_whose_lane_is_blocked_ahead_starts_with_a_lane_change(
        tiny_planner: RoutePlanner) -> None:
    """The car on 1.2 at x = 47 with 1.2.4 (x = 60) excluded, a blockage just ahead: its own
    lane has no way on, the leg starts with a lane change into 1.1, at its first waypoint at
    least the shortest lane change (sqrt(5.774 * 3.5 * 6) = 11.0 m) ahead: 1.1.4, 13 m on.
    With 1.1.4 excluded too, 1.1.5; with every 1.1 waypoint ahead gone, no route."""
    excl = Exclusion.of("1.2.4")
    leg = tiny_planner.route(Pose(47.0, 0.3, 0.02), "1.2.11", excl).legs[0]
    assert leg.start is not None and str(leg.start.lane) == "1.1"
    assert leg.nodes[0] == W.parse("1.1.4")
    assert leg.start.distance_m == pytest.approx(13.0, abs=0.05)
    assert leg.start.lateral_m == pytest.approx(-3.2, abs=0.05)  # the car is right of 1.1
    assert W.parse("1.2.4") not in leg.nodes
    # the lane change may not start closer than the model's shortest: at x = 50, 1.1.4
    # lies 10 m ahead, too close; 1.1.5 it is
    leg = tiny_planner.route(Pose(50.0, 0.0, 0.0), "1.2.11", excl).legs[0]
    assert leg.nodes[0] == W.parse("1.1.5") and leg.start is not None
    leg = tiny_planner.route(Pose(47.0, 0.3, 0.02), "1.2.11",
                             Exclusion.of("1.2.4", "1.1.4")).legs[0]
    assert leg.nodes[0] == W.parse("1.1.5")
    everything = Exclusion.of("1.2.4", *(f"1.1.{k}" for k in range(3, 12)))
    with pytest.raises(NoRoute, match="1.2.4"):
        tiny_planner.route(Pose(47.0, 0.3, 0.02), "1.2.11", everything)


def test_darpa_sample_mission_routes(sample_planner: RoutePlanner) -> None:
    route = sample_planner.mission()
    mdf = sample_planner.mission_spec
    assert mdf is not None and len(route.legs) == len(mdf.checkpoints) - 1
    _assert_path_is_in_graph(sample_planner, route.nodes)
    assert route.length_m > 0 and route.travel_time_s > 0


@pytest.mark.parametrize("mdf", ["ucfe_mdf_1", "ucfe_mdf_2", "ucfe_mdf_3"])
def test_ucfe_missions_route_end_to_end(ucfe_net, mdf: str) -> None:
    mission = rndf.load_builtin(mdf)
    p = RoutePlanner(ucfe_net, mission=mission)
    route = p.mission()
    assert [leg.checkpoint for leg in route.legs] == list(mission.checkpoints[1:])
    cps = [ucfe_net.checkpoint(c) for c in mission.checkpoints]
    assert [leg.to_id for leg in route.legs] == cps[1:]
    _assert_path_is_in_graph(p, route.nodes)
    # checkpoints are visited in MDF order along the concatenated path
    pos = 0
    nodes = route.nodes
    for cp in cps:
        pos = nodes.index(cp, pos)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_reroute_never_passes_excluded_points_and_is_optimal(sample_planner, data) -> None:
    g = sample_planner.graph
    n = g.n_nodes
    s = data.draw(st.integers(0, n - 1), label="s")
    t = data.draw(st.integers(0, n - 1), label="t")
    excl = data.draw(st.sets(st.integers(0, n - 1), max_size=12), label="excluded") - {s, t}
    ex = Exclusion.of(*(g.ids[i] for i in excl))
    # the independent reference: scipy on the graph with the excluded nodes' edges removed
    keep = ~np.isin(g.src, list(excl)) & ~np.isin(g.dst, list(excl))
    m = sp.csr_matrix((g.cost[keep], (g.src[keep], g.dst[keep])), shape=(n, n))
    expect = float(dijkstra(m, indices=s)[t])
    try:
        leg = sample_planner.reroute(g.ids[s], g.ids[t], ex).legs[0]
    except NoRoute:
        assert not np.isfinite(expect)
        return
    assert not set(leg.nodes) & {g.ids[i] for i in excl}
    assert leg.cost == pytest.approx(expect, abs=1e-6)
    _assert_path_is_in_graph(sample_planner, leg.nodes)


def test_start_at_the_first_checkpoint_is_a_zero_leg(tiny_net) -> None:
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2]))
    route = RoutePlanner(tiny_net, mission=mdf).mission(start="1.2.5")
    assert route.legs[0].nodes == (W.parse("1.2.5"),) and route.legs[0].length_m == 0.0
    assert route.legs[1].to_id == W.parse("2.2.6")


def test_reroute_resumes_the_mission_at_a_later_checkpoint(tiny_net) -> None:
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2, 3, 4]))
    p = RoutePlanner(tiny_net, mission=mdf)
    # the car turned around at the dead end and asks for the rest of the mission from 2.2.8
    route = p.mission(start="2.2.8", first_checkpoint=2, exclude=Exclusion.of("1.2.6"))
    assert [leg.checkpoint for leg in route.legs] == [3, 4]
    with pytest.raises(NoRoute) as info:  # 2.2.10 is on the only way on from 2.2.8
        p.mission(start="2.2.8", first_checkpoint=2, exclude=Exclusion.of("2.2.10"))
    assert info.value.leg == 0 and "2.2.10" in info.value.reason
    with pytest.raises(ValueError, match="first_checkpoint"):
        p.mission(first_checkpoint=9)


def test_mission_from_an_unplaceable_pose_names_leg_0(tiny_net) -> None:
    mdf = rndf.parse_mdf(tiny_mdf_text([1, 2]))
    with pytest.raises(NoRoute) as info:
        RoutePlanner(tiny_net, mission=mdf).mission(start=Pose(9e3, 9e3, 0.0))
    assert info.value.leg == 0 and info.value.from_id is None and "no lane" in info.value.reason
