"""Map and route figures (ssti_plan/plotting/map.py, route.py): the map's name as the title,
segment, lane and zone ids printed, the legend beside the map, a sidecar of what was drawn."""

from __future__ import annotations

import rndf
from ssti_plan.plotting import map as map_plot
from ssti_plan.plotting.map import plot_network
from ssti_plan.plotting.route import plot_route
from ssti_plan.plotting.style import read_sidecar
from ssti_plan.routing import RoutePlanner


def test_map_figure_names_its_lanes_and_segments(tmp_path) -> None:
    net = rndf.load_builtin("darpa_sample")
    out = plot_network(net, tmp_path / "map.png")
    doc = read_sidecar(out)
    assert doc["title"] == net.name == "Sample_RNDF_Rev_1.5"
    assert "Mercator" not in doc["title"] and "Mercator" in doc["frame"]
    n_lanes = sum(1 for _ in net.lanes())
    assert doc["labels"] == {"lanes": n_lanes, "segments": len(net.segments),
                             "zones": len(net.zones), "note": ""}
    assert doc["legend"]["outside_map"] and "lane id" in doc["legend"]["entries"]


def test_map_figure_drops_lane_ids_on_a_big_map(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(map_plot, "LABEL_LANES_MAX", 5)
    net = rndf.load_builtin("darpa_sample")
    doc = read_sidecar(plot_network(net, tmp_path / "map.png", size_in=6))
    assert doc["labels"]["lanes"] == 0 and doc["labels"]["segments"] == len(net.segments)
    assert "lane ids left out" in doc["labels"]["note"] and doc["size_in"] == 6


def test_route_figure_sidecar(tmp_path) -> None:
    planner = RoutePlanner(rndf.load_builtin("darpa_sample"),
                           mission=rndf.load_builtin("darpa_sample_mdf"))
    route = planner.mission()
    doc = read_sidecar(plot_route(planner.graph, route, tmp_path / "route.png"))
    assert len(doc["legs"]) == len(route.legs) == 17
    assert [leg["checkpoint"] for leg in doc["legs"]] == [leg.checkpoint for leg in route.legs]
    assert doc["legend"]["outside_map"] and doc["lane_changes"] == len(route.lane_changes)
