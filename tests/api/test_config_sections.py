"""The config sections of every node: default.yaml == schema defaults, docs/config.md tables
== schema, file:line:key errors in the new sections, adapters produce valid node params."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest
import yaml

from ssti_plan.cli import main
from ssti_plan.config import Config, ConfigError, load_config
from ssti_plan.config import adapters as A
from ssti_plan.config.docs import readers, readers_table, section_table

DOCS = Path(__file__).resolve().parents[2] / "docs" / "config.md"
NEW = ("routing", "lane_change", "turnaround", "acc", "profile", "steering", "speed_control",
       "cim", "lidar", "collision", "service")


def test_default_yaml_equals_schema_defaults() -> None:
    text = resources.files("ssti_plan.config").joinpath("default.yaml").read_text("utf-8")
    assert yaml.safe_load(text) == Config().model_dump(mode="json")


@pytest.mark.parametrize("section", NEW)
def test_docs_tables_match_schema(section: str) -> None:
    assert section_table(section) in DOCS.read_text("utf-8"), \
        f"docs/config.md is stale for {section}: python -m ssti_plan.config.docs {section}"


def test_docs_who_reads_what_matches_the_code() -> None:
    assert readers_table() in DOCS.read_text("utf-8"), \
        "docs/config.md's who-reads-what table is stale: python -m ssti_plan.config.docs --readers"


def test_every_section_is_read_somewhere_and_the_scan_sees_the_simulator() -> None:
    by_section = {r.section: r for r in readers()}
    assert set(by_section) == set(Config.model_fields)
    unread = [s for s, r in by_section.items() if not (r.via_adapters or r.direct)]
    assert not unread, f"config sections nothing reads: {unread}"
    assert "ssti_plan/sim/simulator.py" in by_section["acc"].via_adapters
    assert "safety_params" in by_section["collision"].adapters


@pytest.mark.parametrize("text, where", [
    ("acc:\n  time_gap_s: 3.0\n", r"x\.yaml:2: acc\.time_gap_s: .*less than or equal"),
    ("routing:\n  objective: fastest\n", r"x\.yaml:2: routing\.objective: "),
    ("lane_change:\n  solver: ipopt\n  horizon_stepz: 3\n", r"x\.yaml:3: lane_change\.horizon_stepz: unknown key"),
    ("service:\n  port: 70000\n", r"x\.yaml:2: service\.port"),
    ("turnaround:\n  max_phases: 4\n", r"max_phases \(4\) must be odd"),
    ("lidar:\n  range_min_m: 9\n  range_max_m: 5\n", r"range_min_m"),
    ("acc:\n  safe_standstill_gap_m: 9\n", r"safe_standstill_gap_m"),
])
def test_new_section_errors_name_file_line_key(tmp_path: Path, text: str, where: str) -> None:
    f = tmp_path / "x.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=where):
        load_config(f)


def test_adapters_build_valid_params_from_a_file(tmp_path: Path) -> None:
    f = tmp_path / "tuned.yaml"
    f.write_text("acc:\n  time_gap_s: 1.2\nsteering:\n  preview_time_s: 1.1\n"
                 "speed_control:\n  kp_per_s: 2.0\nlidar:\n  range_max_m: 80\n"
                 "lane_change:\n  horizon_steps: 40\nturnaround:\n  max_phases: 5\n"
                 "routing:\n  straight_tolerance_deg: 90\nvehicle:\n  min_turn_radius_m: 7.0\n")
    cfg = load_config(f).config
    assert A.acc_params(cfg).time_gap_s == 1.2
    assert A.steering_params(cfg).preview_time_s == 1.1
    assert A.speed_controller_params(cfg).kp_per_s == 2.0
    assert A.lidar_model(cfg).range_max_m == 80.0
    assert A.lane_change_config(cfg).horizon_steps == 40
    assert A.turnaround_config(cfg).max_phases == 5
    rp = A.routing_params(cfg)
    assert abs(rp.straight_tolerance_rad - 1.5707963) < 1e-6 and rp.min_turn_radius_m == 7.0
    assert A.vehicle_params(cfg).min_turn_radius_m == 7.0
    assert A.safety_params(cfg).margin_m == 0.3  # collision.safety_margin_m


def test_config_show_lists_new_sections(capsys) -> None:
    assert main(["config", "show", "--json", "--set", "acc.time_gap_s=2.0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    rows = {r["key"]: r for r in doc["sources"]}
    assert rows["acc.time_gap_s"]["source"] == "override" and rows["acc.time_gap_s"]["value"] == 2.0
    for s in NEW:
        assert any(k.startswith(s + ".") for k in rows), s


def test_cim_section_mirrors_cim_params() -> None:
    import dataclasses

    from ssti_plan.cim import CimParams

    # from the vehicle and map sections (the lane-change model's inputs among them)
    geometry = {"front_m", "rear_m", "width_m", "min_turn_radius_m", "lane_width_m",
                "max_lat_accel_mps2", "max_steer_rate_radps", "wheelbase_m"}
    ref = CimParams()
    fields = {f.name for f in dataclasses.fields(CimParams)} - geometry
    cfg = load_config().config
    assert set(cfg.cim.model_dump()) == fields
    built = A.cim_params(cfg)
    for name in fields:
        assert getattr(built, name) == getattr(ref, name), name
    v = cfg.vehicle
    assert built.front_m == v.length_m - v.rear_overhang_m and built.width_m == v.width_m
    assert built.wheelbase_m == v.wheelbase_m and built.lane_width_m == cfg.map.default_lane_width_m
    assert built.max_lat_accel_mps2 == v.max_lat_accel_mps2
    assert built.max_steer_rate_radps == v.max_steer_rate_radps
    tuned = load_config(overrides={"cim.view_range_m": 90.0}).config
    assert A.cim_params(tuned).view_range_m == 90.0


def test_closed_loop_behaviours_take_their_nmpc_settings_from_the_sections(tmp_path: Path) -> None:
    """The CIM's lane-change NMPC and turnarounds are tuned in ``lane_change.cim_*`` and
    ``turnaround.cim_edge_margin_m``; the defaults are what the behaviours used before the
    keys existed, and the Navigator the simulator builds carries the file's values."""
    from ssti_plan.behaviors.lane_change import DEFAULT_NMPC_CONFIG
    from ssti_plan.behaviors.turnaround import DEFAULT_TURNAROUND_CONFIG
    from ssti_plan.sim.scenario import load_scenario
    from ssti_plan.sim.simulator import Simulation

    d = load_config().config
    assert A.cim_lane_change_config(d) == DEFAULT_NMPC_CONFIG
    assert A.cim_turnaround_config(d) == DEFAULT_TURNAROUND_CONFIG
    assert (DEFAULT_NMPC_CONFIG.horizon_steps, DEFAULT_NMPC_CONFIG.dt_s) == (60, 0.15)
    f = tmp_path / "tuned.yaml"
    f.write_text("lane_change:\n  cim_horizon_steps: 40\n  cim_dt_s: 0.2\n  w_lateral: 2.0\n"
                 "turnaround:\n  cim_edge_margin_m: 0.3\n  max_phases: 7\n")
    cfg = load_config(f).config
    lc = A.cim_lane_change_config(cfg)
    assert (lc.horizon_steps, lc.dt_s, lc.w_lateral, lc.max_obstacles) == (40, 0.2, 2.0, 2)
    assert A.lane_change_config(cfg).horizon_steps == 50  # the one-shot query keeps its own
    ta = A.cim_turnaround_config(cfg)
    assert (ta.edge_margin_m, ta.max_phases) == (0.3, 7)
    scenario, base = load_scenario(
        Path(str(resources.files("ssti_plan.scenarios").joinpath("cim_static_lane_change.yaml"))))
    sim = Simulation(scenario, cfg, base)
    assert sim.navigator is not None
    assert sim.navigator.lane_change.config.horizon_steps == 40
    assert sim.navigator.turnaround.config.edge_margin_m == 0.3
