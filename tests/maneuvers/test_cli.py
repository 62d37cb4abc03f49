"""`ssti-plan maneuver ...`: exact JSON keys, exit codes, plots."""

from __future__ import annotations

import json
import math

import pytest

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_OK, main

TURN_KEYS = {"kind", "feasible", "cusps", "moves_lower_bound", "length_m", "solve_time_s",
             "vehicle", "trajectory"}
LC_KEYS = {"feasible", "length_m", "duration_s", "max_lat_accel_mps2", "max_lat_jerk_mps3",
           "solve_time_s", "trajectory"}


def _run(argv: list[str], capsys) -> tuple[int, dict]:
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out)  # exactly one JSON document on stdout


def test_turnaround_json_hard_case(capsys, tmp_path) -> None:
    png = tmp_path / "turn.png"
    code, doc = _run(["maneuver", "turnaround", "--road-width", "7", "--lanes-each-way", "1",
                      "--radius", "6", "--vehicle-length", "4.5", "--vehicle-width", "1.8",
                      "--wheelbase", "2.7", "--rear-overhang", "0.9", "--json",
                      "--plot", str(png)], capsys)
    assert code == EXIT_OK
    assert TURN_KEYS <= doc.keys()
    assert doc["kind"] == "k_turn" and doc["feasible"] is True
    assert doc["cusps"] == 4 and doc["moves_lower_bound"] == 3
    assert doc["vehicle"] == {"length_m": 4.5, "width_m": 1.8, "wheelbase_m": 2.7,
                              "rear_overhang_m": 0.9, "min_turn_radius_m": 6.0}
    traj = doc["trajectory"]
    assert all(len(row) == 6 for row in traj)
    t, x, y, yaw, v, steer = traj[-1]
    assert yaw == pytest.approx(math.pi, abs=1e-4) and y == pytest.approx(5.25, abs=1e-4)
    # length = sum of the rear-axle steps
    length = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(traj, traj[1:], strict=False))
    assert doc["length_m"] == pytest.approx(length, rel=1e-9)
    assert png.stat().st_size > 10_000
    # the figure's sidecar: footprints in both gears, the cusps, the three time panels, the
    # legend beside the plan (not over the start)
    side = json.loads((tmp_path / "turn.png.json").read_text())
    assert side["kind"] == "turnaround" and len(side["cusps"]) == doc["cusps"]
    assert {f["gear"] for f in side["footprints"]} == {"drive", "reverse"}
    assert side["start_m"] == pytest.approx([traj[0][1], traj[0][2]], abs=1e-3)
    assert set(side["panels"]) == {"speed [m/s]", "steering [deg]", "lateral accel [m/s²]"}
    assert side["legend"]["outside_plan"] and "footprint, reverse" in side["legend"]["entries"]


def test_turnaround_u_turn(capsys) -> None:
    code, doc = _run(["maneuver", "turnaround", "--road-width", "20", "--lanes-each-way", "2",
                      "--radius", "6", "--json"], capsys)
    assert code == EXIT_OK and doc["kind"] == "u_turn" and doc["cusps"] == 0


def test_turnaround_infeasible_exit_4(capsys) -> None:
    code = main(["maneuver", "turnaround", "--road-width", "7", "--lanes-each-way", "1",
                 "--radius", "6", "--space-ahead-m", "4.5", "--space-behind-m", "1.2", "--json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert code == EXIT_INFEASIBLE
    assert doc["feasible"] is False and doc["trajectory"] == [] and doc["reason"]
    assert "no turnaround" in cap.err


def test_turnaround_bad_input_exit_2(capsys) -> None:
    code = main(["maneuver", "turnaround", "--road-width", "7", "--lanes-each-way", "1",
                 "--radius", "6", "--wheelbase", "9"])
    assert code == EXIT_BAD_INPUT
    assert "wheelbase_m" in capsys.readouterr().err


def test_lane_change_json_and_plot(capsys, tmp_path) -> None:
    png = tmp_path / "lc.png"
    code, doc = _run(["maneuver", "lane-change", "--speed", "15", "--lane-width", "3.5",
                      "--direction", "left", "--obstacle-s", "70", "--json", "--plot", str(png)],
                     capsys)
    assert code == EXIT_OK
    assert LC_KEYS <= doc.keys() and doc["feasible"] is True
    assert 0 < doc["length_m"] < 70 and doc["duration_s"] > 0
    assert doc["max_lat_accel_mps2"] <= 2.5
    assert doc["trajectory"][-1][2] == pytest.approx(3.5, abs=0.06)
    assert png.stat().st_size > 10_000
    side = json.loads((tmp_path / "lc.png.json").read_text())
    (box,) = side["obstacles"]  # the parked car drawn as its box (the ellipse only dotted)
    assert box["s_m"] == pytest.approx(70.0, abs=3.0) and 3.0 < box["length_m"] < 6.0
    lat = side["panels"]["lateral accel [m/s²]"]
    assert lat["max_abs"] == pytest.approx(doc["max_lat_accel_mps2"], abs=0.05)
    assert lat["limit"] == 2.5


def test_lane_change_infeasible_exit_4(capsys) -> None:
    code = main(["maneuver", "lane-change", "--speed", "20", "--lane-width", "3.5",
                 "--direction", "right", "--obstacle-s", "12", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == EXIT_INFEASIBLE and doc["feasible"] is False and doc["length_m"] is None


def test_lane_change_text_output(capsys) -> None:
    code = main(["maneuver", "lane-change", "--speed", "10", "--lane-width", "3.0",
                 "--direction", "right"])
    out = capsys.readouterr().out
    assert code == EXIT_OK and out.startswith("lane change right:")
