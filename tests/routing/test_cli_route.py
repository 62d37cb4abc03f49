"""``ssti-plan route``: exact JSON keys, exit codes, the plot."""

from __future__ import annotations

import json

import pytest

import rndf
from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_NO_ROUTE, EXIT_OK, main


def _json(capsys, argv: list[str]) -> tuple[int, dict]:
    rc = main(argv)
    out = capsys.readouterr().out
    return rc, json.loads(out)  # exactly one JSON document


def test_single_leg_json(capsys) -> None:
    rc, doc = _json(capsys, ["route", "darpa_sample", "--from", "1.1.1", "--to", "1.2.6",
                             "--exclude", "1.2.3", "--json"])
    assert rc == EXIT_OK
    assert {"legs", "length_m", "segments", "query_s", "nodes"} <= doc.keys()
    (leg,) = doc["legs"]
    assert {"index", "from_id", "to_id", "length_m", "nodes", "lane_changes"} <= leg.keys()
    assert leg["index"] == 0 and leg["from_id"] == "1.1.1" and leg["to_id"] == "1.2.6"
    assert "1.2.3" not in leg["nodes"] and leg["nodes"][0] == "1.1.1" and doc["nodes"] == leg["nodes"]
    assert leg["lane_changes"][0]["side"] == "right"
    assert doc["length_m"] == pytest.approx(leg["length_m"])
    assert set(doc["segments"]) == {"1.1", "1.2"}
    assert doc["query_s"] > 0 and doc["excluded"] == ["1.2.3"]


def test_mission_json_starts_at_the_first_checkpoint(capsys) -> None:
    rc, doc = _json(capsys, ["route", "darpa_sample", "darpa_sample_mdf", "--json"])
    assert rc == EXIT_OK
    mdf = rndf.load_builtin("darpa_sample_mdf")
    net = rndf.load_builtin("darpa_sample")
    assert len(doc["legs"]) == len(mdf.checkpoints) - 1
    assert doc["legs"][0]["from_id"] == str(net.checkpoint(mdf.checkpoints[0]))
    assert [leg["to_id"] for leg in doc["legs"]] == [str(net.checkpoint(c))
                                                   for c in mdf.checkpoints[1:]]
    assert doc["length_m"] == pytest.approx(sum(leg["length_m"] for leg in doc["legs"]), abs=0.01)


def test_pose_start(capsys) -> None:
    net = rndf.load_builtin("darpa_sample")
    w = net.waypoint(rndf.WaypointId.parse("1.1.2"))
    rc, doc = _json(capsys, ["route", "darpa_sample", f"--from-pose={w.x_m + 2},{w.y_m},0.05",
                             "--to", "1.2.6", "--json"])
    assert rc == EXIT_OK and doc["legs"][0]["nodes"][0] == "1.1.3"


def test_no_route_exits_3_with_the_leg_and_why(capsys) -> None:
    rc = main(["route", "darpa_sample", "--from", "1.1.1", "--to", "1.2.6",
               "--exclude", "1.2.5-1.2.6", "--json"])
    cap = capsys.readouterr()
    assert rc == EXIT_NO_ROUTE
    doc = json.loads(cap.out)
    assert doc["ok"] is False and doc["no_route"]["leg"] == 0 and "excluded" in doc["reason"]
    assert "leg 0" in cap.err


@pytest.mark.parametrize(
    "argv",
    [["route", "darpa_sample", "--from", "1.1.1", "--to", "9.9.9"],
     ["route", "no_such_map", "--to", "1.1.1"],
     ["route", "darpa_sample"],
     ["route", "darpa_sample", "--from-pose", "1,2", "--to", "1.2.6"],
     ["route", "darpa_sample", "--from", "1.1.1", "--to", "1.2.6", "--exclude", "1.2"]],
)
def test_bad_input_exits_2(capsys, argv: list[str]) -> None:
    assert main(argv) == EXIT_BAD_INPUT
    assert "ssti-plan route:" in capsys.readouterr().err


def test_plot(tmp_path, capsys) -> None:
    out = tmp_path / "route.png"
    rc = main(["route", "darpa_sample", "--from", "1.1.1", "--to", "3.1.5", "--exclude",
               "1.2.3", "--plot", str(out)])
    assert rc == EXIT_OK and out.stat().st_size > 10_000
    assert "plot:" in capsys.readouterr().out


def test_config_min_turn_radius_reaches_the_lane_changes(tmp_path, capsys) -> None:
    from tinymap import tiny_text

    rndf_file = tmp_path / "tiny.rndf"
    rndf_file.write_text(tiny_text(), encoding="utf-8")
    cfg = tmp_path / "big_radius.yaml"
    cfg.write_text("vehicle:\n  min_turn_radius_m: 40.0\n", encoding="utf-8")
    argv = ["route", str(rndf_file), "--from", "1.1.1", "--to", "1.2.11", "--json"]
    _, base = _json(capsys, argv)
    rc, big = _json(capsys, [*argv, "--config", str(cfg)])
    assert rc == EXIT_OK
    # R = 6 m: the change lands on the next waypoint (20 m on); R = 40 m needs 23.4 m: 40 m on
    assert base["legs"][0]["lane_changes"][0]["longitudinal_m"] == pytest.approx(20.0)
    assert big["legs"][0]["lane_changes"][0]["longitudinal_m"] == pytest.approx(40.0)
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle:\n  min_turn_radius_mm: 4\n", encoding="utf-8")
    assert main([*argv, "--config", str(bad)]) == EXIT_BAD_INPUT


def test_mission_progress_on_stderr_only(capsys) -> None:
    """``--json --progress``: the legs counted on stderr, one JSON document on stdout; plain
    ``--json`` keeps stderr quiet."""
    assert main(["route", "darpa_sample", "darpa_sample_mdf", "--json", "--progress"]) == EXIT_OK
    out, err = capsys.readouterr()
    doc = json.loads(out)
    n = len(doc["legs"])
    assert n == 17 and f"{n}/{n}" in err.replace("\r", "\n").splitlines()[-1]
    assert main(["route", "darpa_sample", "darpa_sample_mdf", "--json"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert json.loads(out) == {**doc, "query_s": json.loads(out)["query_s"]} and err == ""


def test_mission_on_leg_counts_every_leg() -> None:
    from ssti_plan.routing import RoutePlanner

    mission = rndf.load_builtin("darpa_sample_mdf")
    planner = RoutePlanner(rndf.load_builtin("darpa_sample"), mission=mission)
    seen: list[tuple[int, int]] = []
    route = planner.mission(on_leg=lambda done, total: seen.append((done, total)))
    n = len(route.legs)
    assert seen == [(k, n) for k in range(1, n + 1)]
