"""Configuration loading: precedence, validation, error messages naming file/line/key."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ssti_plan.cli import main
from ssti_plan.config import ConfigError, default_config, load_config


def test_defaults_load_and_derived_values() -> None:
    cfg = default_config()
    assert cfg.vehicle.length_m == 4.8
    assert math.isclose(cfg.vehicle.max_steer_rad, math.atan(2.8 / 6.0))
    assert math.isclose(cfg.vehicle.front_overhang_m, 4.8 - 2.8 - 1.0)


def test_precedence_default_file_override(tmp_path: Path) -> None:
    f = tmp_path / "user.yaml"
    f.write_text("vehicle:\n  length_m: 5.0\n  width_m: 2.0\n")
    lc = load_config(f, ["vehicle.width_m=2.1"])
    assert lc.config.vehicle.length_m == 5.0
    assert lc.config.vehicle.width_m == 2.1
    assert lc.sources["vehicle.length_m"] == str(f)
    assert lc.sources["vehicle.width_m"] == "override"
    assert lc.sources["vehicle.wheelbase_m"] == "default"


def test_unknown_key_in_file_names_file_line_and_key(tmp_path: Path) -> None:
    f = tmp_path / "typo.yaml"
    f.write_text("vehicle:\n  length_m: 5.0\n  widht_m: 2.0\n")
    with pytest.raises(ConfigError, match=r"typo\.yaml:3: vehicle\.widht_m: unknown key"):
        load_config(f)


def test_unknown_section_rejected(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text("vehicel:\n  length_m: 5.0\n")
    with pytest.raises(ConfigError, match=r"s\.yaml:1: vehicel: unknown key"):
        load_config(f)


def test_out_of_range_value_names_key(tmp_path: Path) -> None:
    f = tmp_path / "r.yaml"
    f.write_text("vehicle:\n  min_turn_radius_m: -1\n")
    with pytest.raises(ConfigError, match=r"r\.yaml:2: vehicle\.min_turn_radius_m: .*greater"):
        load_config(f)


def test_cross_field_geometry_check() -> None:
    with pytest.raises(ConfigError, match="rear_overhang_m"):
        load_config(overrides={"vehicle.wheelbase_m": 4.0, "vehicle.rear_overhang_m": 1.0})


def test_bad_yaml_and_top_level(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping of sections"):
        load_config(lst)


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config("/nonexistent/x.yaml")


def test_override_syntax_errors() -> None:
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        load_config(overrides=["vehicle.length_m"])
    with pytest.raises(ConfigError, match="malformed key"):
        load_config(overrides=["vehicle..length_m=3"])


def test_config_is_frozen() -> None:
    cfg = default_config()
    with pytest.raises(Exception, match="frozen"):
        cfg.vehicle.length_m = 3.0  # type: ignore[misc]


def test_cli_show_json_is_one_document(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["config", "show", "--json", "--set", "vehicle.length_m=5.5"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["config"]["vehicle"]["length_m"] == 5.5
    row = next(r for r in doc["sources"] if r["key"] == "vehicle.length_m")
    assert row["source"] == "override"


def test_cli_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = tmp_path / "g.yaml"
    good.write_text("map:\n  default_lane_width_m: 3.5\n")
    assert main(["config", "check", str(good)]) == 0
    bad = tmp_path / "b.yaml"
    bad.write_text("map:\n  default_lane_width_m: 99\n")
    assert main(["config", "check", str(bad), "--json"]) == 2
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert doc["valid"] is False and doc["key"] == "map.default_lane_width_m"
