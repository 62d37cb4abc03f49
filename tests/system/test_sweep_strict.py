"""Sweeps judged with the strict metrics (issue 16.3): each record keeps the strict figures and
the checks it fails (``strict_violations``, apart from its class); the summary and the report
aggregate them per map and kind."""

from __future__ import annotations

import json
from dataclasses import asdict

import pytest

from ssti_plan.sim import sweep as S


def _metrics(**over: float) -> dict:
    """A clean run's metrics block with some values replaced ("group.key": value)."""
    doc = {
        "curvature": {"max_curvature_1pm": 0.1, "max_ratio": 0.6, "time_over_s": 0.0,
                      "steer_saturated_s": 0.0},
        "road": {"max_outside_area_m2": 0.0, "time_outside_s": 0.0, "outside_episodes": 0,
                 "opposing_lane_s": 0.0, "opposing_unauthorised_s": 0.0, "no_lane_s": 0.0},
        "clearance": {"safety_margin_m": 0.3, "min_clearance_m": None,
                      "time_below_margin_s": 0.0, "margin_violations": 0, "min_ttc_s": None,
                      "max_cut_in_decel_mps2": 0.0},
        "physics": {"gear_changes_moving": 0, "accel_over_limit_samples": 0,
                    "speed_change_over_limit_samples": 0, "max_speed_mps": 5.0,
                    "max_reverse_speed_mps": 0.0, "speed_over_limit_samples": 0},
    }
    for path, v in over.items():
        g, k = path.split(".")
        doc[g][k] = v
    return doc


def _rec(name: str, metrics: dict, map_: str = "darpa_sample", kind: str = "mission",
         cls: str = "completed", sim_s: float = 360.0) -> S.RunRecord:
    return S.RunRecord(name=name, seed=1, map=map_, kind=kind, expect="completed",
                       outcome="completed", cls=cls, as_expected=True, reason="",
                       scenario=f"/x/{name}.yaml", sim_time_s=sim_s, wall_time_s=10.0,
                       metrics=metrics)


def test_a_clean_run_fails_no_strict_check() -> None:
    figs, fails = S.strict_of(_metrics())
    assert fails == [] and set(figs) == set(S.STRICT_FIGURES)
    assert S.strict_of({}) == ({}, [])  # an exception: no metrics


@pytest.mark.parametrize("over, check", [
    ({"curvature.time_over_s": 0.4, "curvature.max_ratio": 1.3}, "curvature"),
    ({"road.time_outside_s": 2.0, "road.max_outside_area_m2": 0.7}, "off_road"),
    ({"road.opposing_unauthorised_s": 3.0}, "opposing_lane"),
    ({"road.no_lane_s": 1.0}, "no_lane"),
    ({"clearance.time_below_margin_s": 0.2}, "clearance"),
    ({"physics.gear_changes_moving": 1}, "gear_change_moving"),
    ({"physics.accel_over_limit_samples": 1}, "accel_limits"),
    ({"physics.speed_over_limit_samples": 5}, "speed_limits"),
])
def test_each_strict_check_fails_on_its_figure(over: dict, check: str) -> None:
    r = _rec("r", _metrics(**over))
    assert r.strict_violations == [check]
    # apart from the class: a completed run stays completed, as expected, not failed
    assert r.cls == "completed" and not r.failed


def test_an_old_record_gets_its_strict_fields() -> None:
    doc = asdict(_rec("old", _metrics(**{"road.time_outside_s": 1.5})))
    del doc["strict"], doc["strict_violations"]  # saved before the fields existed
    back = S.RunRecord(**json.loads(json.dumps(doc)))
    assert back.strict_violations == ["off_road"] and back.strict["offroad_s"] == 1.5


def test_summary_and_table_aggregate_per_map_and_kind() -> None:
    recs = [
        _rec("a", _metrics(**{"road.time_outside_s": 2.0, "road.max_outside_area_m2": 0.5,
                              "curvature.max_ratio": 0.9})),
        _rec("b", _metrics(**{"road.time_outside_s": 1.0, "road.max_outside_area_m2": 0.8,
                              "physics.gear_changes_moving": 2})),
        _rec("c", _metrics(), map_="ucfe", kind="closure"),
        _rec("d", {}, map_="ucfe", kind="closure", cls="exception"),
    ]
    doc = S.summary(recs)
    st = doc["strict"]
    assert st["runs_with_violations"] == 2
    assert st["checks"]["off_road"] == 2 and st["checks"]["gear_change_moving"] == 1
    assert sum(st["checks"].values()) == 3
    assert st["figures"]["offroad_s"] == pytest.approx(3.0)  # summed
    assert st["figures"]["offroad_max_m2"] == pytest.approx(0.8)  # max
    assert st["figures"]["curvature_ratio"] == pytest.approx(0.9)
    assert st["violations_per_hour"] == pytest.approx(3 / (4 * 360.0 / 3600.0))
    assert len(doc["strict_failed"]) == 2
    darpa = doc["by_map_kind"]["darpa_sample/mission"]
    assert darpa["runs"] == 2 and darpa["strict"]["figures"]["offroad_s"] == 3.0
    ucfe = doc["by_map_kind"]["ucfe/closure"]
    assert ucfe["strict"]["runs_with_violations"] == 0 and ucfe["classes"]["exception"] == 1
    md = S.table(recs)
    assert "Strict metrics" in md
    strict_part = md.split("Strict metrics")[1]
    row = next(ln for ln in strict_part.splitlines() if ln.startswith("| darpa_sample | mission"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:4] == ["2", "2"]  # runs, strict-failing runs
    assert cells[4 + S.STRICT_COLUMNS.index("offroad_s")] == "3"


def test_a_real_run_carries_the_strict_figures(tmp_path) -> None:
    f = tmp_path / "short.yaml"
    f.write_text("name: short\nmap: darpa_sample\nmission: [1, 2]\n"
                 "end: {time_limit_s: 20}\n")
    rec = S.run_scenario(str(f), {"name": "short", "map": "darpa_sample", "kind": "mission"})
    assert set(rec.strict) == set(S.STRICT_FIGURES)
    assert isinstance(rec.strict_violations, list)
    doc = json.loads(json.dumps(asdict(rec)))
    assert doc["strict"] == rec.strict and doc["strict_violations"] == rec.strict_violations
