"""Closed-loop missions on the real DARPA maps (issue 7's acceptance tests)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rndf
from ssti_plan.config import default_config
from ssti_plan.sim.scenario import load_scenario, parse_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


@pytest.fixture(scope="module")
def sample_run():
    sc, base = load_scenario(SCENARIOS / "default.yaml")
    sim = Simulation(sc, default_config(), base)
    return sim, sim.run()


def test_sample_mission_completes_cleanly(sample_run) -> None:
    sim, res = sample_run
    mdf = rndf.load_builtin("darpa_sample_mdf")
    assert res.completed
    assert res.checkpoints_reached == [str(c) for c in mdf.checkpoints]
    assert res.collisions == 0
    assert res.road_violations == 0
    assert res.max_curvature_ratio <= 1.0
    assert res.expectations_met, res.expectation_failures


def test_sample_mission_stops_at_every_stop_sign(sample_run) -> None:
    sim, res = sample_run
    stops = {w for lane in sim.net.lanes() for w in lane.stops}
    on_route = [str(n) for n in sim.route.nodes[1:] if n in stops]
    events = [e for e in res.events if e.kind == "stop_sign"]
    assert [e.where for e in events] == on_route
    tr = res.trace
    for e in events:
        gap = float(e.detail.split()[0])
        assert 0.0 <= gap <= 1.0, f"stopped {gap} m before the line at {e.where}"
        i = int(np.searchsorted(tr[:, 0], e.t_s))
        assert abs(tr[i, 4]) < 0.06  # the speed really reached zero there


def test_sample_mission_obeys_speed_limits(sample_run) -> None:
    _, res = sample_run
    mdf = rndf.load_builtin("darpa_sample_mdf")
    top = max(s.max_mps for s in mdf.speed_limits if s.max_mph)
    assert np.abs(res.trace[:, 4]).max() <= top * 1.05


def test_sample_mission_parks_forward_and_leaves_in_reverse(sample_run) -> None:
    _, res = sample_run
    kinds = [e.kind for e in res.events]
    assert kinds.count("spot") == 2
    gears = [e.where for e in res.events if e.kind == "gear"]
    assert gears == ["reverse", "drive", "reverse", "drive"]
    assert (res.trace[:, 4] < -0.1).any()  # it really drove backwards


def test_follow_lead_car_at_time_gap() -> None:
    sc, base = load_scenario(SCENARIOS / "follow_lead.yaml")
    sim = Simulation(sc, default_config(), base)
    res = sim.run()
    assert res.completed and res.collisions == 0 and res.expectations_met
    tr = res.trace
    obs = [o for o in res.obstacles if o[1] == "lead"]
    ot = np.array([o[0] for o in obs])
    lead_xy = np.array([(o[2], o[3]) for o in obs])
    acc = sim.controller.acc.params
    # steady following between 35 s and 50 s (the lead is at 3 m/s)
    gaps, want = [], []
    for t in np.arange(35.0, 50.0, 1.0):
        i, j = int(np.searchsorted(tr[:, 0], t)), int(np.searchsorted(ot, t))
        front = tr[i, 1:3] + sim.front_m * np.array([math.cos(tr[i, 3]), math.sin(tr[i, 3])])
        gaps.append(float(np.hypot(*(lead_xy[j] - front))) - 0.5 * 4.5)
        want.append(acc.desired_gap_m(abs(tr[i, 4])))
    assert np.allclose(gaps, want, rtol=0.05), (gaps, want)
    assert any(e.kind == "follow" for e in res.events)


@pytest.mark.slow
@pytest.mark.parametrize("mdf", ["ucfe_mdf_1", "ucfe_mdf_2", "ucfe_mdf_3"])
def test_final_event_first_ten_checkpoints(mdf: str) -> None:
    sc = parse_scenario(f"name: {mdf}\nmap: ucfe\nmission: {mdf}\n"
                        "end: {time_limit_s: 3000, stop_after_checkpoints: 10}\n")
    res = Simulation(sc, default_config()).run()
    order = rndf.load_builtin(mdf).checkpoints
    assert res.completed
    assert res.checkpoints_reached == [str(c) for c in order[:10]]
    assert res.collisions == 0 and res.road_violations == 0
    assert res.max_curvature_ratio <= 1.0


def test_cli_run_json_and_files(tmp_path: Path) -> None:
    scen = tmp_path / "s.yaml"
    scen.write_text("name: short\nmap: darpa_sample\nmission: [1, 2]\n"
                    "expect: {completed: true, events_in_order: [stop_sign, checkpoint]}\n")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "ssti_plan.cli", "run", str(scen), "--out",
                           str(out), "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)  # exactly one JSON document on stdout
    for key in ("completed", "checkpoints_reached", "events", "collisions", "road_violations",
                "max_curvature_ratio", "min_clearance_m", "sim_time_s", "wall_time_s",
                "vehicle", "expectations_met", "expectation_failures"):
        assert key in doc
    assert set(doc["vehicle"]) == {"length_m", "width_m", "wheelbase_m", "rear_overhang_m",
                                   "min_turn_radius_m"}
    assert all(set(e) == {"t_s", "kind", "where", "detail"} for e in doc["events"])
    for f in ("run.json", "run.png", "traces.png", "trace.csv", "obstacles.csv", "map.geojson"):
        assert (out / f).stat().st_size > 0
    header = (out / "trace.csv").read_text().splitlines()[0]
    assert header.startswith("t,x,y,yaw,v,steer,accel,gear,behavior,")  # + strict metrics
    assert json.loads((out / "map.geojson").read_text())["type"] == "FeatureCollection"


def test_cli_run_bad_scenario_exit_2(tmp_path: Path) -> None:
    scen = tmp_path / "bad.yaml"
    scen.write_text("name: bad\nmap: darpa_sample\nmission: [1, 999]\n")
    proc = subprocess.run([sys.executable, "-m", "ssti_plan.cli", "run", str(scen), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert "checkpoint 999" in proc.stderr
    typo = tmp_path / "typo.yaml"
    typo.write_text("name: t\nmap: darpa_sample\nmision: [1]\n")
    proc = subprocess.run([sys.executable, "-m", "ssti_plan.cli", "run", str(typo)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "mision: unknown key" in proc.stderr


def test_expectation_failure_exit_5(tmp_path: Path) -> None:
    scen = tmp_path / "e.yaml"
    scen.write_text("name: e\nmap: darpa_sample\nmission: [1, 2]\n"
                    "expect: {events_in_order: [u_turn]}\n")
    proc = subprocess.run([sys.executable, "-m", "ssti_plan.cli", "run", str(scen), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 5
    assert "event 'u_turn' missing" in proc.stdout


def test_sample_mission_figures_show_its_events(sample_run, tmp_path: Path) -> None:
    """run.png lists every timeline event of the sample mission, its lane changes in insets;
    traces.png has the speed cap, the steering limit and the gear band with park and reverse
    (the parking spot)."""
    from ssti_plan.plotting.sidecar_check import sidecar_problems
    from ssti_plan.plotting.style import read_sidecar
    from ssti_plan.sim.record import write_outputs

    _, res = sample_run
    paths = write_outputs(res, tmp_path, title="darpa-sample-mission")
    run_doc, traces_doc = read_sidecar(paths["run.png"]), read_sidecar(paths["traces.png"])
    assert sidecar_problems(res, run_doc, traces_doc) == []
    # its lane changes are its only CIM-styled events: an inset each where they happened
    assert {k for i in run_doc["insets"] for k in i["kinds"]} == {"lane_change"}
    assert sum(e.kind == "lane_change" for e in res.events) == sum(
        len(i["events"]) for i in run_doc["insets"])
    assert run_doc["title"].startswith("darpa-sample-mission: completed")
    assert {b["gear"] for b in traces_doc["bands"]["gear"]} >= {"drive", "reverse"}
    assert "speed cap of the last plan" in traces_doc["panels"]["speed"]
    assert traces_doc["steer_limit_deg"] > 0 and not traces_doc["lead"]["shown"]
    assert paths["run.png.json"].is_file() and paths["traces.png.json"].is_file()
