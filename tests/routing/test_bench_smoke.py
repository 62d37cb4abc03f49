"""The routing benchmarks run (quick mode) and their correctness checks pass; the city-grid
generator writes an RNDF the parser reads back with the promised size."""

from __future__ import annotations

import pytest

import rndf
from benchmarks import bench_routing, harness
from benchmarks.citygen import CitySpec, generate


@pytest.mark.parametrize("name", ["route_leg_sample", "route_mission_ucfe", "route_city_1e3"])
def test_routing_benchmark_case_runs(name: str) -> None:
    case = next(c for c in bench_routing.cases(quick=True) if c.name == name)
    rec = harness.run_case(case, "bench_routing", quick=True)
    assert rec.n > 0 and rec.median_s > 0


def test_city_grid_rndf_round_trips_through_the_parser() -> None:
    spec = CitySpec(4, 3, wps_per_lane=5, avenue_every=2, checkpoints=5)
    text, mdf_text = generate(spec)
    net = rndf.parse_rndf(text, filename="city.rndf")
    assert net.counts().waypoints == spec.n_waypoints
    assert net.frame.is_geodetic
    assert not [w for w in net.warnings if w.code != "local_xy_coordinates"]
    mdf = rndf.parse_mdf(mdf_text, filename="city.mdf")
    assert all(net.has_checkpoint(c) for c in mdf.checkpoints)
    # every street end connects: the graph of a grid is strongly connected
    from scipy.sparse.csgraph import connected_components

    from ssti_plan.routing import lane_graph

    g = lane_graph(net)
    n_comp, _ = connected_components(g.csr, directed=True, connection="strong")
    assert n_comp == 1
    with pytest.raises(ValueError, match="2x2"):
        CitySpec(1, 5)
