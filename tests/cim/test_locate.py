"""The CIM's one ego locator (``ssti_plan.cim.locate.locate_ego``), which the Navigator calls
every tick: on a straight road whose stations are x, the answer for a car inside a lane, off
the road, beside its lane while a blockage is handled, before a route's first stretch, and
on a stalled lead's group; on the DARPA sample, along a route's groups."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from ssti_plan.cim import CimMode, CimState, locate_ego
from ssti_plan.cim.locate import ROUTE_START_SLACK_M
from ssti_plan.mlr import MultiLaneRoute
from tests.cim.conftest import LANE_W


def test_inside_a_lane_the_car_is_on_it_at_its_station(road) -> None:
    mlr = road(2)
    found = locate_ego(mlr, 50.0, LANE_W + 0.3, 0.0, 4.0, 1.0)
    assert found is not None and found.group == 0
    assert found.ego.lane == 1 and found.ego.s_m == pytest.approx(50.0)
    assert (found.ego.v_mps, found.ego.t_s) == (4.0, 1.0)


def test_off_the_road_the_car_is_nowhere_unless_it_is_manoeuvring(road) -> None:
    mlr = road(2)
    assert locate_ego(mlr, 50.0, 20.0, 0.0, 0.0, 0.0) is None
    for mode in (CimMode.BACK_UP, CimMode.TURNAROUND, CimMode.REROUTE):
        found = locate_ego(mlr, 50.0, 20.0, 0.0, 0.0, 0.0, state=CimState(mode))
        assert found is not None and found.ego.lane == 1, mode   # the nearest lane


@pytest.mark.parametrize("off_m,on", [(3.0, True), (2.0 * LANE_W - 0.1, True),
                                      (2.0 * LANE_W + 0.5, False)])
def test_while_a_blockage_is_handled_two_lane_widths_beside_a_lane_are_on_it(
        road, off_m: float, on: bool) -> None:
    """The filleted path cuts a bend's corner beyond the lane's half width (NQE, UCFE 22.1)."""
    mlr = road(1)
    st = CimState(blocked_lane=0, blocked_s_m=80.0)
    found = locate_ego(mlr, 50.0, -off_m, 0.0, 0.0, 0.0, state=st)
    assert (found is not None) is on
    assert locate_ego(mlr, 50.0, -off_m, 0.0, 0.0, 0.0) is None   # not otherwise


def test_a_few_metres_before_the_first_stretch_the_car_is_on_it(road) -> None:
    """A route planned from the car's pose starts at the lane point ahead of it: the lane's
    stretch begins at x = 40, the car stands at 35 (within ROUTE_START_SLACK_M) or 20."""
    base = road(1)
    mlr = MultiLaneRoute((replace(base.lanes[0], s_start_m=40.0),), (0,), None, {0: 0})
    found = locate_ego(mlr, 35.0, 0.2, 0.0, 0.0, 0.0, group=0)
    assert found is not None and found.ego.lane == 0 and found.ego.s_m == pytest.approx(35.0)
    assert locate_ego(mlr, 40.0 - ROUTE_START_SLACK_M - 2.0, 0.2, 0.0, 0.0, 0.0) is None


def test_a_stalled_leads_group_places_the_car_there_even_outside_it(road) -> None:
    mlr = road(2, n_opp=1)
    found = locate_ego(mlr, 50.0, 30.0, 0.0, 0.0, 0.0, stall_group=0)
    assert found is not None and mlr[found.ego.lane].role != "opposing"


def test_along_a_darpa_route_the_car_is_found_group_after_group(darpa_mlr) -> None:
    mlr = darpa_mlr("1.1.1", "4.1.2")
    group = 0
    seen = []
    for ml in mlr.lanes:
        if ml.role != "route" or ml.lane is None:
            continue
        s = 0.5 * (ml.s_start_m + ml.s_end_m)
        x, y = ml.polyline.point_at(s)
        yaw = math.atan2(*reversed(tuple(b - a for a, b in zip(
            ml.polyline.point_at(max(s - 1.0, 0.0)), ml.polyline.point_at(s), strict=True))))
        yaw = yaw if ml.heading_sign > 0 else yaw + math.pi
        found = locate_ego(mlr, float(x), float(y), yaw, 5.0, 0.0, group=group)
        assert found is not None and found.group == ml.group, (ml.lane, ml.group)
        group = found.group
        seen.append(found.group)
    assert seen == sorted(seen) and len(set(seen)) >= 2
