"""Fixtures of the CIM tests: real MLRs on the DARPA sample map and a synthetic straight road
(same-direction lanes side by side heading +x, optional opposing lanes heading -x) whose
stations equal x, so that expected distances are plain arithmetic."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import rndf
from rndf import LaneId, WaypointId
from ssti_plan.mlr import MlrLane, MultiLaneRoute
from ssti_plan.routing import RoutePlanner
from ssti_plan.routing.lanes import LanePolyline

LANE_W = 3.66


def straight_road(n_same: int = 2, n_opp: int = 0, route_lane: int = 0, exit_x_m: float = 200.0,
                  length_m: float = 200.0, ends_m: dict[int, float] | None = None,
                  changes_after: int = 0) -> MultiLaneRoute:
    """One group: ``n_same`` lanes (index 0 the rightmost, at y = 0; lane ids 1.1, 1.2, ...
    left of each other) and ``n_opp`` opposing lanes beyond them (ids 2.1 nearest). The route
    lane is same-direction lane ``route_lane``; every lane's stretch is [0, length] except
    ``ends_m`` (same-lane index -> end station); the exit is abreast x = exit_x_m."""
    ends_m = ends_m or {}
    lanes: list[dict] = []
    for k in range(n_same):
        y = k * LANE_W
        n_wp = 5
        xs = np.linspace(0.0, length_m, n_wp)
        ids = tuple(WaypointId(1, k + 1, i + 1) for i in range(n_wp))
        poly = LanePolyline(LaneId(1, k + 1), ids, np.column_stack([xs, np.full(n_wp, y)]),
                            LANE_W)
        lanes.append(dict(lane=LaneId(1, k + 1), role="route" if k == route_lane else "passing",
                          s_start_m=0.0, s_end_m=ends_m.get(k, length_m), exit_s_m=exit_x_m,
                          polyline=poly))
    for k in range(n_opp):
        y = (n_same + k) * LANE_W
        xs = np.linspace(length_m, 0.0, 5)
        ids = tuple(WaypointId(2, k + 1, i + 1) for i in range(5))
        poly = LanePolyline(LaneId(2, k + 1), ids, np.column_stack([xs, np.full(5, y)]), LANE_W)
        lanes.append(dict(lane=LaneId(2, k + 1), role="opposing", s_start_m=length_m,
                          s_end_m=0.0, exit_s_m=length_m - exit_x_m, polyline=poly))
    out = []
    for i, d in enumerate(lanes):
        same = i < n_same
        left = (i + 1 if i + 1 < n_same else None) if same else None
        right = (i - 1 if i >= 1 else None) if same else None
        opp = tuple(range(n_same, n_same + n_opp)) if same else tuple(range(n_same - 1, -1, -1))
        out.append(MlrLane(index=i, group=0, visit=0, zone=None, width_m=LANE_W, left=left,
                           right=right, opposing=opp, next=None, prev=None, **d))
    return MultiLaneRoute(tuple(out), (route_lane,), None,  # type: ignore[arg-type]
                          {route_lane: changes_after})


@pytest.fixture(scope="session")
def road() -> Callable[..., MultiLaneRoute]:
    return straight_road


@pytest.fixture(scope="session")
def darpa_planner() -> RoutePlanner:
    return RoutePlanner(rndf.load_builtin("darpa_sample"))


@pytest.fixture(scope="session")
def darpa_mlr(darpa_planner: RoutePlanner) -> Callable[[str, str], MultiLaneRoute]:
    cache: dict[tuple[str, str], MultiLaneRoute] = {}

    def build(a: str, b: str) -> MultiLaneRoute:
        if (a, b) not in cache:
            route = darpa_planner.route(WaypointId.parse(a), WaypointId.parse(b))
            cache[(a, b)] = MultiLaneRoute.build(darpa_planner.graph, route)
        return cache[(a, b)]

    return build
