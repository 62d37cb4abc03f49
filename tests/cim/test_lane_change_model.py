"""One lane-change model (maneuvers.lane_change_length) for route management, the CIM, the
drive plan and the NMPC, and the NMPC can drive the length the CIM reckons with."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

import rndf
from maneuvers import (
    VehicleParams,
    check_feasibility,
    lane_change_length,
    plan_lane_change,
    shortest_lane_change_m,
)
from maneuvers.lane_change_problem import Obstacle
from ssti_plan.cim import CimParams
from ssti_plan.config import adapters, load_config
from ssti_plan.routing import EdgeKind, lane_graph
from ssti_plan.routing.turns import lane_change_geometry

CFG = load_config().config
VEH = adapters.vehicle_params(CFG)


def test_route_cim_and_drive_plan_lengths_come_from_one_function() -> None:
    """The route's minimal lane-change distance, the CIM's shortest and its length at speed,
    and the drive plan's comfortable length are all lane_change_length's, for the same
    vehicle (issue 17: routing 8.6 m, CIM 13.4 m, drive plan 27.0 m at 4.47 m/s on a
    3.66 m lane, with 15.8 m the real minimum)."""
    p = adapters.cim_params(CFG)
    h, v = CFG.map.default_lane_width_m, 4.4704
    at_v = lane_change_length(v, h, VEH, adapters.lane_change_comfort(CFG))
    assert p.lane_change_m(v) == pytest.approx(at_v.minimal_m)
    assert p.min_lane_change_m == pytest.approx(shortest_lane_change_m(h, VEH.min_turn_radius_m))
    assert lane_change_geometry(h, VEH.min_turn_radius_m).longitudinal_m == \
        pytest.approx(p.min_lane_change_m)
    # the order the paper asks for: shortest (slowing down) <= minimal at v <= comfortable
    assert p.min_lane_change_m < p.lane_change_m(v) <= at_v.comfortable_m
    assert lane_change_length(0.0, h, VEH).minimal_m == pytest.approx(p.min_lane_change_m)
    # every lane-change edge of a real map leaves at least the model's shortest change
    g = lane_graph(rndf.load_builtin("ucfe"))
    lc = np.flatnonzero(g.kind == EdgeKind.LANE_CHANGE)
    assert len(lc) > 0
    need = np.sqrt(10.0 / np.sqrt(3.0) * np.abs(g.lateral_m[lc]) * g.params.min_turn_radius_m)
    assert np.all(g.longitudinal_m[lc] >= need - 1e-9)


@pytest.mark.parametrize("width_m", [3.0, 3.66, 4.5])
@pytest.mark.parametrize("speed_mps", [2.0, 4.47, 10.0, 18.0])
def test_the_cim_length_is_feasible_for_the_nmpc(speed_mps: float, width_m: float) -> None:
    """A parked car leaving exactly the CIM's lane-change length at that speed (from the
    ego's front to the car's ellipse, less the margin) is passed by the NMPC within the
    vehicle's limits, inside the corridor."""
    p = CimParams(lane_width_m=width_m, min_turn_radius_m=VEH.min_turn_radius_m,
                  max_lat_accel_mps2=VEH.max_lat_accel_mps2,
                  max_steer_rate_radps=VEH.max_steer_rate_radps, wheelbase_m=VEH.wheelbase_m)
    veh = VehicleParams(length_m=VEH.length_m, width_m=VEH.width_m,
                        wheelbase_m=VEH.wheelbase_m, rear_overhang_m=VEH.rear_overhang_m,
                        min_turn_radius_m=VEH.min_turn_radius_m,
                        max_steer_rate_radps=VEH.max_steer_rate_radps,
                        max_lat_accel_mps2=VEH.max_lat_accel_mps2)
    length = p.lane_change_m(speed_mps)
    obs = Obstacle.from_box(0.0, 0.0, 4.8, 1.9)
    obstacle_s = length + obs.semi_s_m + veh.front_length_m + 0.2
    plan = plan_lane_change(speed_mps, width_m, "left", obstacle_s_m=obstacle_s, vehicle=veh)
    assert plan.feasible, plan.result.message
    assert plan.lengths is not None and plan.lengths.minimal_m == pytest.approx(length)
    region = plan.corridor.difference(
        shapely.box(obstacle_s - 2.4, -0.95, obstacle_s + 2.4, 0.95))
    assert check_feasibility(plan.result.trajectory, veh, region) == []
