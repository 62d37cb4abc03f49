"""Our scenarios written as CommonRoad scenarios: read back by commonroad-io and by our own
importer, routed on, against the original scenario."""

from __future__ import annotations

import math
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from tests.interop.data import requires_commonroad

pytestmark = requires_commonroad


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory):
    from ssti_plan.config import default_config
    from ssti_plan.interop.commonroad_write import (
        commonroad_scenario_of,
        write_commonroad_scenario,
    )
    from ssti_plan.sim.scenario import load_scenario

    sc, base = load_scenario(Path(str(files("ssti_plan") / "scenarios" / "follow_lead.yaml")))
    cfg = default_config()
    w = commonroad_scenario_of(sc, cfg, base)
    path = write_commonroad_scenario(w, tmp_path_factory.mktemp("cr") / "follow_lead.xml")
    return sc, cfg, w, path


def test_file_reads_back_in_commonroad_io(written) -> None:
    from ssti_plan.interop.commonroad_map import read_commonroad

    sc, cfg, w, path = written
    cr, problems = read_commonroad(path)
    net = cr.lanelet_network
    assert len(net.lanelets) == len(w.lanelet_of_lane) + w.connectors
    ids = {ll.lanelet_id for ll in net.lanelets}
    for ll in net.lanelets:
        assert set(ll.successor) <= ids and set(ll.predecessor) <= ids
        assert ll.left_vertices.shape == ll.right_vertices.shape == ll.center_vertices.shape
    (pp,) = problems.planning_problem_dict.values()
    # the start: the car's centre 1.4 m ahead of our rear axle at waypoint 4.1.4
    import rndf

    wp = rndf.load_builtin("darpa_sample").waypoint("4.1.4")
    assert math.hypot(pp.initial_state.position[0] - wp.x_m,
                      pp.initial_state.position[1] - wp.y_m) == pytest.approx(1.4, abs=0.2)
    # the lead car drives the mover's path: 30 m ahead at 3 m/s
    (ob,) = cr.dynamic_obstacles
    s10 = ob.state_at_time(10)
    d0 = np.asarray(ob.initial_state.position)
    assert ob.initial_state.velocity == pytest.approx(3.0)
    assert np.hypot(*(np.asarray(s10.position) - d0)) == pytest.approx(3.0, abs=0.1)
    assert np.hypot(*(d0 - pp.initial_state.position)) == pytest.approx(30.0 - 1.4, abs=1.5)


def test_route_on_the_written_map_matches_the_original(written) -> None:
    """Our importer reads the written file; the route from the start to the goal there is as
    long as the original mission's route on the RNDF (the exits became Dubins connectors at
    the same turn radius)."""
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.routing import Pose, RoutePlanner
    from ssti_plan.sim.simulator import SimParams, Simulation

    sc, cfg, w, path = written
    original = Simulation(sc, cfg, params=SimParams(lidar=False, cim=False))
    imp = load_commonroad_scenario(path)
    net = imp.imported.network
    st = imp.scenario.start
    route = RoutePlanner(net).route(Pose(st.x_m, st.y_m, st.yaw_rad), net.checkpoint(1))
    assert route.length_m == pytest.approx(original.route.length_m, rel=0.05)
    assert len(imp.scenario.traffic) == 1
