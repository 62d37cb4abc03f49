"""Scenario files: schema validation and error messages naming the line and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from ssti_plan.config import ConfigError
from ssti_plan.sim.scenario import Mover, StaticObstacle, load_scenario, parse_scenario

GOOD = """
name: pass-a-slow-car
map: darpa_sample
mission: [1, 2, 3]
start: {waypoint: 1.1.1}
traffic:
  - {kind: static, id: parked, waypoint: 1.1.3, lateral_m: 0.5}
  - kind: mover
    id: slow
    start: 1.2.1
    speed: [{t_s: 0, v_mps: 4.0}, {s_m: 100, v_mps: 8.0}]
end: {time_limit_s: 120}
expect: {completed: true, events_in_order: [lane_change, checkpoint]}
"""


def test_good_scenario_parses() -> None:
    s = parse_scenario(GOOD)
    assert s.mission == (1, 2, 3)
    assert isinstance(s.traffic[0], StaticObstacle) and isinstance(s.traffic[1], Mover)
    assert s.traffic[1].speed[1].s_m == 100
    assert s.expect is not None and s.expect.events_in_order == ("lane_change", "checkpoint")


def test_typo_reported_before_missing_and_with_line() -> None:
    with pytest.raises(ConfigError, match=r"<scenario>:3: mision: unknown key"):
        parse_scenario("name: t\nmap: m\nmision: [1]\n")


def test_bad_waypoint_id_named() -> None:
    text = GOOD.replace("start: 1.2.1", "start: 1.x.1")
    with pytest.raises(ConfigError, match=r"traffic\.1\.mover\.start: .*not a waypoint id"):
        parse_scenario(text)


def test_speed_point_needs_one_axis() -> None:
    text = GOOD.replace("{t_s: 0, v_mps: 4.0}", "{t_s: 0, s_m: 3, v_mps: 4.0}")
    with pytest.raises(ConfigError, match="exactly one of t_s or s_m"):
        parse_scenario(text)


def test_static_needs_a_place_and_ids_unique() -> None:
    with pytest.raises(ConfigError, match="needs waypoint or both"):
        parse_scenario("name: t\nmap: m\nmission: [1]\ntraffic:\n  - {kind: static, id: a}\n")
    dup = GOOD.replace("id: slow", "id: parked")
    with pytest.raises(ConfigError, match="duplicate traffic ids"):
        parse_scenario(dup)


def test_load_from_file_and_missing_file(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(GOOD)
    s, base = load_scenario(f)
    assert s.name == "pass-a-slow-car" and base == tmp_path
    with pytest.raises(ConfigError, match="cannot read scenario"):
        load_scenario(tmp_path / "nope.yaml")
