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
    code, doc = _run(["maneuver", "turnaround", "--road-width-m", "7", "--lanes-each-way", "1",
                      "--min-turn-radius-m", "6", "--vehicle-length-m", "4.5",
                      "--vehicle-width-m", "1.8", "--wheelbase-m", "2.7", "--rear-overhang-m",
                      "0.9", "--json", "--plot", str(png)], capsys)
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
    code, doc = _run(["maneuver", "turnaround", "--road-width-m", "20", "--lanes-each-way", "2",
                      "--min-turn-radius-m", "6", "--json"], capsys)
    assert code == EXIT_OK and doc["kind"] == "u_turn" and doc["cusps"] == 0


def test_turnaround_infeasible_exit_4(capsys) -> None:
    code = main(["maneuver", "turnaround", "--road-width-m", "7", "--lanes-each-way", "1",
                 "--min-turn-radius-m", "6", "--space-ahead-m", "4.5", "--space-behind-m", "1.2",
                 "--json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert code == EXIT_INFEASIBLE
    assert doc["feasible"] is False and doc["trajectory"] == [] and doc["reason"]
    assert "no turnaround" in cap.err


def test_turnaround_bad_input_exit_2(capsys) -> None:
    code = main(["maneuver", "turnaround", "--road-width-m", "7", "--lanes-each-way", "1",
                 "--min-turn-radius-m", "6", "--wheelbase-m", "9"])
    assert code == EXIT_BAD_INPUT
    assert "wheelbase_m" in capsys.readouterr().err


def test_lane_change_json_and_plot(capsys, tmp_path) -> None:
    png = tmp_path / "lc.png"
    code, doc = _run(["maneuver", "lane-change", "--speed-mps", "15", "--lane-width-m", "3.5",
                      "--direction", "left", "--obstacle-s-m", "70", "--json", "--plot", str(png)],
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
    code = main(["maneuver", "lane-change", "--speed-mps", "20", "--lane-width-m", "3.5",
                 "--direction", "right", "--obstacle-s-m", "12", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == EXIT_INFEASIBLE and doc["feasible"] is False and doc["length_m"] is None


def test_lane_change_text_output(capsys) -> None:
    code = main(["maneuver", "lane-change", "--speed-mps", "10", "--lane-width-m", "3.0",
                 "--direction", "right"])
    out = capsys.readouterr().out
    assert code == EXIT_OK and out.startswith("lane change right:")


def test_old_option_spellings_still_work_with_a_warning(capsys) -> None:
    new = ["maneuver", "turnaround", "--road-width-m", "20", "--lanes-each-way", "2",
           "--min-turn-radius-m", "6", "--wheelbase-m", "2.7", "--json"]
    old = ["maneuver", "turnaround", "--road-width", "20", "--lanes-each-way", "2",
           "--radius", "6", "--wheelbase", "2.7", "--json"]
    _, doc_new = _run(new, capsys)
    code = main(old)
    cap = capsys.readouterr()
    doc_old = json.loads(cap.out)
    assert code == EXIT_OK
    assert "--radius is deprecated, use --min-turn-radius-m" in cap.err
    assert "--road-width is deprecated, use --road-width-m" in cap.err
    drop = {"solve_time_s"}
    assert {k: v for k, v in doc_old.items() if k not in drop} == \
        {k: v for k, v in doc_new.items() if k not in drop}
    # a required option given only by its old spelling satisfies it; neither is a usage error
    assert main(["maneuver", "lane-change", "--speed", "10", "--lane-width", "3.0",
                 "--direction", "right"]) == EXIT_OK
    capsys.readouterr()
    assert main(["maneuver", "lane-change", "--lane-width-m", "3.0", "--direction", "right",
                 "--json"]) == EXIT_BAD_INPUT
    doc = json.loads(capsys.readouterr().out)
    assert doc["error"]["type"] == "usage" and "--speed-mps" in doc["error"]["message"]


def test_lane_change_max_speed_is_the_config_vehicles(capsys, tmp_path) -> None:
    lc = ["maneuver", "lane-change", "--speed-mps", "25", "--lane-width-m", "3.5",
          "--direction", "left", "--json"]
    # the package's vehicle: 20 m/s (the flag's old default of 35 let 25 through)
    assert main(lc) == EXIT_BAD_INPUT
    doc = json.loads(capsys.readouterr().out)
    assert doc["error"]["field"] == "--speed-mps" and "20 m/s" in doc["error"]["message"]
    assert main([*lc, "--set", "vehicle.max_speed_mps=30"]) == EXIT_OK
    capsys.readouterr()
    cfg = tmp_path / "slow.yaml"
    cfg.write_text("vehicle:\n  max_speed_mps: 12.0\n")
    assert main([*lc[:3], "11", *lc[4:], "--config", str(cfg)]) == EXIT_OK
    capsys.readouterr()
    assert main([*lc[:3], "13", *lc[4:], "--config", str(cfg)]) == EXIT_BAD_INPUT
    assert "12 m/s" in json.loads(capsys.readouterr().out)["error"]["message"]
    assert main([*lc[:3], "13", *lc[4:], "--config", str(cfg), "--max-speed-mps", "14"]) == EXIT_OK


def test_turnaround_vehicle_comes_from_the_config(capsys, tmp_path) -> None:
    cfg = tmp_path / "car.yaml"
    cfg.write_text("vehicle:\n  min_turn_radius_m: 7.5\n  length_m: 5.0\n")
    turn = ["maneuver", "turnaround", "--road-width-m", "20", "--lanes-each-way", "2", "--json"]
    _, doc = _run([*turn, "--config", str(cfg)], capsys)
    assert doc["vehicle"]["min_turn_radius_m"] == 7.5 and doc["vehicle"]["length_m"] == 5.0
    _, doc = _run([*turn, "--config", str(cfg), "--min-turn-radius-m", "6.5"], capsys)
    assert doc["vehicle"]["min_turn_radius_m"] == 6.5 and doc["vehicle"]["length_m"] == 5.0
    assert main([*turn, "--config", str(tmp_path / "missing.yaml")]) == EXIT_BAD_INPUT


def test_help_shows_the_new_spellings_only(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["maneuver", "lane-change", "--help"])
    out = capsys.readouterr().out
    assert "--speed-mps V" in out and "[--speed-mps" not in out  # required, not optional
    assert "--speed " not in out and "--lane-width " not in out and "--obstacle-s " not in out
