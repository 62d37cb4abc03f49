"""A goal cut off before the car moves (issue 15.3): ``ssti-plan run`` ends at t = 0 with
outcome ``unreachable``, exit 3, and still writes run.json naming the leg and checkpoint."""

from __future__ import annotations

import json

from ssti_plan.cli import EXIT_NO_ROUTE, main

# 4.1 (Pit Ln on the UC final-event map) is a one-way dead end without exits: from its last
# waypoint nothing is reachable
SCENARIO = """\
name: start-unreachable
map: ucfe
mission: [23]
start: {waypoint: 4.1.2}
end: {time_limit_s: 100}
"""


def _run(tmp_path, text: str, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    code = main(["run", str(f), "--out", str(tmp_path / "out"), "--json"])
    return code, capsys.readouterr()


def test_unreachable_at_start_writes_run_json_and_exits_3(tmp_path, capsys):
    code, cap = _run(tmp_path, SCENARIO, capsys)
    assert code == EXIT_NO_ROUTE == 3
    doc = json.loads(cap.out)  # exactly one JSON document on stdout
    assert doc["outcome"] == "unreachable" and doc["completed"] is False
    assert doc["unreachable"]["leg"] == 0 and doc["unreachable"]["checkpoint"] == 23
    assert doc["unreachable"]["from_id"] == "4.1.2" and doc["unreachable"]["to_id"] == "15.2.4"
    assert doc["unreachable"]["excluded"] == [] and doc["unreachable"]["t_s"] == 0.0
    assert all(set(e) == {"t_s", "kind", "where", "detail"} for e in doc["events"])
    assert [e["kind"] for e in doc["events"]] == ["start", "unreachable", "end"]
    assert doc["error"]["type"] == "no_route"
    written = json.loads((tmp_path / "out" / "run.json").read_text())
    assert written["outcome"] == "unreachable" and "error" not in written
    # the file keeps the simulator's run.json names (ssti_plan.sim.result)
    assert written["unreachable"]["from"] == "4.1.2" and "t" in written["events"][0]
    assert "checkpoint 23" in cap.err and "before the car moved" in cap.err


def test_expectations_are_checked_at_start(tmp_path, capsys):
    met = SCENARIO + "expect: {outcome: unreachable, completed: false}\n"
    code, cap = _run(tmp_path, met, capsys)
    assert code == 3 and json.loads(cap.out)["expectations_met"] is True
    unmet = SCENARIO + "expect: {outcome: completed}\n"
    code, cap = _run(tmp_path, unmet, capsys)
    doc = json.loads(cap.out)
    assert code == 3 and doc["expectations_met"] is False
    assert doc["expectation_failures"] == ["outcome is unreachable, expected completed"]


def test_a_route_the_drive_plan_cannot_drive_is_exit_4_not_an_internal_error(
        tmp_path, capsys, monkeypatch):
    """A mission whose route the drive plan refuses (a lane change with no room, as campaign
    seed 3138 hit through a bug) is a clear infeasible answer naming the step, exit 4, not
    "internal error: this is a bug"."""
    from ssti_plan import drive_plan

    def refuse(self, route, start_xy_yaw=None):
        raise drive_plan.PlanError("lane change 2.1.13->2.2.14: no room on lane 2.1")

    monkeypatch.setattr(drive_plan.DrivePlanner, "plan", refuse)
    text = SCENARIO.replace("start: {waypoint: 4.1.2}", "start: {waypoint: 1.1.1}")
    code, cap = _run(tmp_path, text, capsys)
    assert code == 4
    doc = json.loads(cap.out)
    assert doc["error"]["type"] == "infeasible"
    assert "cannot be driven" in doc["error"]["message"] and "2.1.13->2.2.14" in cap.err
    assert "internal error" not in cap.err
