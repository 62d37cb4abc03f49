"""Files and values the library layers refuse with their own typed errors (issue 14.5/14.6),
below the CLI's checks: config and scenario files are bounded UTF-8 regular files, scenario
numbers are finite, a scenario's map is an RNDF and its mission an MDF, vehicle parameters
have physical upper bounds, and the lane-graph cache cannot hold every map ever loaded."""

from __future__ import annotations

import gc
import os
import weakref
from pathlib import Path

import pytest

import rndf
from maneuvers import VehicleParams
from ssti_plan.config.loader import ConfigError, load_config, read_yaml_file
from ssti_plan.routing import graph as graph_mod
from ssti_plan.sim.scenario import load_scenario, parse_scenario
from ssti_plan.sim.simulator import load_map, load_mission


@pytest.mark.parametrize("kind", ["binary", "dev_zero", "fifo", "directory", "nul"])
def test_config_and_scenario_files_must_be_bounded_utf8(tmp_path: Path, kind: str) -> None:
    if kind == "binary":
        path = tmp_path / "c.yaml"
        path.write_bytes(b"\xff\xfe\x00binary")
    elif kind == "nul":
        path = tmp_path / "c.yaml"
        path.write_bytes(b"vehicle:\x00\n")
    elif kind == "dev_zero":
        path = Path("/dev/zero")
    elif kind == "fifo":
        path = tmp_path / "c.yaml"
        os.mkfifo(path)
    else:
        path = tmp_path
    for call in (lambda: load_config(path), lambda: load_scenario(path)):
        with pytest.raises(ConfigError) as e:
            call()
        assert str(path) in str(e.value)


def test_a_large_yaml_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    path.write_text("# x\n" * 300_000)
    with pytest.raises(ConfigError, match="at most"):
        read_yaml_file(path, "config file")


@pytest.mark.parametrize("start", [".nan", ".inf", "-.inf"])
def test_scenario_numbers_must_be_finite(start: str) -> None:
    text = ("name: t\nmap: darpa_sample\nmission: [2]\n"
            f"start: {{x_m: {start}, y_m: 0.0, yaw_rad: 0.0}}\n")
    with pytest.raises(ConfigError):
        parse_scenario(text)


def test_scenario_map_and_mission_kinds_are_checked() -> None:
    with pytest.raises(ConfigError, match="is an MDF, not an RNDF"):
        load_map("darpa_sample_mdf")
    with pytest.raises(ConfigError, match="is an RNDF, not an MDF"):
        load_mission("darpa_sample")
    assert isinstance(load_map("darpa_sample"), rndf.RoadNetwork)
    assert isinstance(load_mission("darpa_sample_mdf"), rndf.Mission)


@pytest.mark.parametrize("field,value", [("min_turn_radius_m", 1e308), ("max_speed_mps", 1e6),
                                         ("length_m", 500.0)])
def test_vehicle_parameters_have_physical_upper_bounds(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"VehicleParams.{field} must be at most"):
        VehicleParams(**{field: value})


def test_the_lane_graph_cache_is_bounded_and_frees_old_maps() -> None:
    text = rndf.builtin.builtin_text("darpa_sample")
    nets = [rndf.parse_rndf(text) for _ in range(graph_mod.CACHE_SIZE + 3)]
    refs = [weakref.ref(n) for n in nets]
    for n in nets:
        graph_mod.lane_graph(n)
    assert len(graph_mod._CACHE) <= graph_mod.CACHE_SIZE
    del nets, n
    gc.collect()
    # the oldest maps left the cache and nothing else holds them: they are freed
    assert refs[0]() is None and refs[1]() is None
    # drop_cached frees a map at once
    net = rndf.parse_rndf(text)
    ref = weakref.ref(net)
    graph_mod.lane_graph(net)
    graph_mod.drop_cached(net)
    del net
    gc.collect()
    assert ref() is None
