"""Progress on stderr (ssti_plan/cli/progress.py) and the simulator's progress hook
(ssti_plan/sim/progress.py): reports come while the run goes on (every simulated second),
the command line draws them on stderr only, and with ``--json`` stdout still holds exactly one
JSON document."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ssti_plan.cli import main
from ssti_plan.config import load_config
from ssti_plan.sim.progress import SimProgress
from ssti_plan.sim.scenario import load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"
SCENARIO = "cim_k_turn"  # a few seconds of wall time, ~170 s simulated


def _sim() -> Simulation:
    scenario, base = load_scenario(SCENARIOS / f"{SCENARIO}.yaml")
    return Simulation(scenario, load_config(None, dict(scenario.config) or None).config, base)


def test_hook_reports_during_the_run_every_simulated_second() -> None:
    seen: list[SimProgress] = []
    res = _sim().run(progress=seen.append, progress_every_s=1.0)
    # the first report at t = 0, before anything was simulated
    assert seen[0].t_s == 0.0 and not seen[0].done and seen[0].fraction == 0.0
    # one report per simulated second while running, then the final one
    running = [p for p in seen if not p.done]
    assert len(running) == pytest.approx(res.sim_time_s, abs=2)
    ts = [p.t_s for p in running]
    assert ts == sorted(ts) and all(b - a == pytest.approx(1.0, abs=0.05)
                                    for a, b in zip(ts, ts[1:], strict=False))
    assert all(p.time_limit_s == 400.0 and p.checkpoints_total == 1 for p in seen)
    last = seen[-1]
    assert last.done and last.fraction == 1.0 and sum(p.done for p in seen) == 1
    assert last.t_s == pytest.approx(res.sim_time_s)
    assert last.checkpoints_reached == len(res.checkpoints_reached) == 1
    # the behaviours reported are the run's (the k-turn scenario backs up)
    assert {"drive", "back_up"} <= {p.behavior for p in running} <= set(res.behaviors)


def test_progress_fraction_is_clamped() -> None:
    assert SimProgress(500.0, 400.0, 0, 1, "drive").fraction == 1.0
    assert SimProgress(-1.0, 400.0, 0, 1, "drive").fraction == 0.0
    assert SimProgress(100.0, 400.0, 0, 1, "drive").fraction == 0.25
    assert SimProgress(3.0, 0.0, 0, 1, "drive").fraction == 0.0
    assert SimProgress(3.0, 400.0, 1, 1, "drive", done=True).fraction == 1.0


def test_run_json_with_progress(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", SCENARIO, "--out", str(tmp_path), "--json", "--progress"])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)  # exactly one JSON document: json.loads refuses trailing text
    assert doc["completed"] is True
    frames = err.replace("\r", "\n").splitlines()
    bars = [f for f in frames if f.startswith("simulating:")]
    assert bars, err
    assert any("checkpoints 0/1" in f for f in bars) and "%|" in bars[-1]
    assert "outputs written" in err


@pytest.mark.parametrize("flags", [["--json"], ["--json", "--no-progress"], ["--no-progress"]])
def test_run_quiet_without_progress(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    flags: list[str]) -> None:
    code = main(["run", SCENARIO, "--out", str(tmp_path), *flags])
    out, err = capsys.readouterr()
    assert code == 0, err
    if "--json" in flags:
        json.loads(out)
    assert "simulating:" not in err and "%|" not in err and "%|" not in out
    # the one-line summary is still said
    assert "planned; simulating ..." in err


def test_progress_flags_exclude_each_other(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--progress", "--no-progress", "--json"]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert doc["error"]["type"] == "usage"
