"""``ssti-plan map info|check|plot|export`` through the CLI entry point."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_OK, main

RNDF_KEYS = {"name", "segments", "lanes", "waypoints", "zones", "spots", "perimeter_points",
             "exits", "stops", "checkpoints", "lanes_with_width", "bounds_m", "warnings"}
MDF_KEYS = {"name", "rndf", "checkpoints", "speed_limits", "warnings"}


def run(argv: list[str], capsys) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_info_json_rndf(capsys) -> None:
    code, out, _ = run(["map", "info", "darpa_sample", "--json"], capsys)
    assert code == EXIT_OK
    doc = json.loads(out)
    assert set(doc) == RNDF_KEYS
    assert (doc["segments"], doc["lanes"], doc["waypoints"], doc["exits"], doc["stops"],
            doc["checkpoints"], doc["lanes_with_width"]) == (13, 21, 146, 49, 21, 17, 16)
    assert all(set(w) == {"line", "code", "message"} for w in doc["warnings"])


def test_info_json_mdf(capsys) -> None:
    code, out, _ = run(["map", "info", "darpa_sample_mdf", "--json"], capsys)
    assert code == EXIT_OK
    doc = json.loads(out)
    assert set(doc) == MDF_KEYS
    assert doc["checkpoints"][:4] == [1, 2, 3, 2] and len(doc["checkpoints"]) == 18
    assert doc["speed_limits"][1] == {"id": 2, "min_mph": 0.0, "max_mph": 20.0}


def test_info_several_files_with_a_failure(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "bad.rndf"
    bad.write_text("RNDF_name\tb\nsegment\t1\nnum_lanes\t1\nlane\t1.1\n1.1.1\t38\tx\n"
                   "end_lane\nend_segment\nend_file\n")
    code, out, err = run(["map", "info", "darpa_sample", str(bad), "ucfe_mdf_2", "--json"],
                         capsys)
    assert code == EXIT_BAD_INPUT
    doc = json.loads(out)
    assert [d["file"] for d in doc] == ["darpa_sample", str(bad), "ucfe_mdf_2"]
    assert set(doc[0]) == RNDF_KEYS | {"file"} and set(doc[2]) == MDF_KEYS | {"file"}
    assert doc[1]["error"] == {
        "code": 2, "type": "parse_error", "file": str(bad), "line": 5,
        "message": f"{bad}:5: non-numeric longitude 'x' (expected a decimal number)"}
    assert set(doc[1]) == {"file", "error"}
    assert f"{bad}:5: non-numeric longitude" in err


def test_info_text_and_parse_error(capsys, tmp_path: Path) -> None:
    code, out, err = run(["map", "info", "ucfe"], capsys)
    assert code == EXIT_OK and "waypoints         628" in out
    bad = tmp_path / "x.mdf"
    bad.write_text("MDF_name\tm\nRNDF\tr\ncheckpoints\nnum_checkpoints\t1\nfirst\nend_checkpoints\n")
    code, out, err = run(["map", "info", str(bad)], capsys)
    assert code == EXIT_BAD_INPUT
    assert err.strip() == f"{bad}:5: malformed checkpoint id 'first' (expected an integer >= 0)"


def test_info_strict(capsys) -> None:
    code, _, err = run(["map", "info", "darpa_sample", "--strict"], capsys)
    assert code == EXIT_BAD_INPUT
    assert err.startswith("builtin:darpa_sample:10: fields delimited by spaces")


def test_info_unknown_file(capsys) -> None:
    code, out, err = run(["map", "info", "no_such_map", "--json"], capsys)
    assert code == EXIT_BAD_INPUT
    err = json.loads(out)["error"]
    assert err["message"].startswith("no_such_map: no such file or built-in map")
    assert (err["code"], err["type"], err["file"]) == (2, "bad_file", "no_such_map")


def test_check(capsys, tmp_path: Path) -> None:
    code, out, _ = run(["map", "check", "ucfe", "ucfe_mdf_3", "--json"], capsys)
    assert code == EXIT_OK
    doc = json.loads(out)
    assert doc["ok"] is True and doc["errors"] == []
    mdf = tmp_path / "m.mdf"
    mdf.write_text("MDF_name\tm\nRNDF\tr\ncheckpoints\nnum_checkpoints\t2\n1\n999\n"
                   "end_checkpoints\nend_file\n")
    code, out, err = run(["map", "check", "darpa_sample", str(mdf), "--json"], capsys)
    assert code == EXIT_BAD_INPUT
    doc = json.loads(out)
    assert doc["ok"] is False
    assert doc["errors"][0]["line"] == 6 and doc["errors"][0]["code"] == "unknown_checkpoint"
    assert f"{mdf}:6: error[unknown_checkpoint]: checkpoint 999" in err
    code, _, err = run(["map", "check", "darpa_sample_mdf", "darpa_sample"], capsys)
    assert code == EXIT_BAD_INPUT and "expected an RNDF" in err


def test_plot(capsys, tmp_path: Path) -> None:
    out_png = tmp_path / "sub" / "map.png"
    code, out, _ = run(["map", "plot", "darpa_sample", "-o", str(out_png), "--json"], capsys)
    assert code == EXIT_OK
    assert json.loads(out)["output"] == str(out_png)
    data = out_png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_export_wgs84_and_local(capsys, tmp_path: Path) -> None:
    gj = tmp_path / "m.geojson"
    code, _, _ = run(["map", "export", "darpa_sample", "-o", str(gj)], capsys)
    assert code == EXIT_OK
    doc = json.loads(gj.read_text())
    assert doc["type"] == "FeatureCollection"
    kinds = {}
    for f in doc["features"]:
        kinds[f["properties"]["kind"]] = kinds.get(f["properties"]["kind"], 0) + 1
    assert kinds == {"lane": 21, "centerline": 21, "waypoint": 146, "stop": 21, "checkpoint": 17,
                     "exit": 49, "zone": 1, "perimeter_point": 6, "spot": 6}
    lane = next(f for f in doc["features"] if f["properties"]["id"] == "1.1"
                and f["properties"]["kind"] == "lane")
    assert lane["geometry"]["type"] == "Polygon"
    lon, lat = lane["geometry"]["coordinates"][0][0]
    assert -77.21 < lon < -77.19 and 38.86 < lat < 38.88
    assert lane["properties"]["left_boundary"] == "double_yellow"
    assert lane["properties"]["right_lane"] == "1.2"
    wp = next(f for f in doc["features"] if f["properties"]["id"] == "1.1.1")
    assert wp["geometry"]["coordinates"] == [-77.205045, 38.875413]
    loc = tmp_path / "local.geojson"
    code, out, _ = run(["map", "export", "darpa_sample", "-o", str(loc), "--frame", "local",
                        "--json"], capsys)
    assert code == EXIT_OK and json.loads(out)["frame"] == "local"
    ldoc = json.loads(loc.read_text())
    assert ldoc["frame"]["kind"] == "tmerc"
    x, y = next(f for f in ldoc["features"] if f["properties"]["id"] == "1.1.1")["geometry"][
        "coordinates"]
    assert abs(x) < 1000 and abs(y) < 1000


def test_export_local_xy_file_needs_local_frame(capsys, tmp_path: Path) -> None:
    text = ("RNDF_name\tl\nnum_segments\t1\nnum_zones\t0\nsegment\t1\nnum_lanes\t1\nlane\t1.1\n"
            "num_waypoints\t3\nlane_width\t12\n1.1.1\t0.0\t0.0\n1.1.2\t50.0\t0.0\n"
            "1.1.3\t100.0\t5.0\nend_lane\nend_segment\nend_file\n")
    f = tmp_path / "local.rndf"
    f.write_text(text)
    code, _, err = run(["map", "export", str(f), "-o", str(tmp_path / "o.geojson")], capsys)
    assert code == EXIT_BAD_INPUT and "frame 'local'" in err
    code, _, _ = run(["map", "export", str(f), "-o", str(tmp_path / "o.geojson"), "--frame",
                      "local"], capsys)
    assert code == EXIT_OK
    doc = json.loads((tmp_path / "o.geojson").read_text())
    pts = [f["geometry"]["coordinates"] for f in doc["features"]
           if f["properties"]["kind"] == "waypoint"]
    assert pts == [[0.0, 0.0], [50.0, 0.0], [100.0, 5.0]]


def test_console_script_json_only_on_stdout() -> None:
    out = subprocess.run([sys.executable, "-m", "ssti_plan.cli", "map", "info", "ucfe",
                          "--json"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["waypoints"] == 628


@pytest.mark.parametrize("argv", [["map"], ["map", "plot", "darpa_sample"]])
def test_bad_arguments(argv: list[str], capsys) -> None:
    assert main(argv) == 2  # a usage error is returned, not raised as SystemExit
    assert "usage: ssti-plan map" in capsys.readouterr().err
