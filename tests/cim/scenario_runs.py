"""Running scenario files in the CIM tests with their traffic moved and another LIDAR seed (the
schema has no jitter): one helper for test_blockages, test_gap_acceptance, test_turn_hold and
test_traffic_circle."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ssti_plan.config import load_config
from ssti_plan.sim.scenario import Scenario, load_scenario
from ssti_plan.sim.simulator import RunResult, Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


def jitter_m(seed: int, spread_m: float) -> float:
    """A seeded shift of half to all of ``spread_m`` [m], forward for odd seeds and back for
    even ones (seed 0: none, the file's positions), so three seeds cover both sides."""
    if seed == 0:
        return 0.0
    size = float(np.random.default_rng(seed).uniform(0.5, 1.0)) * spread_m
    return size if seed % 2 else -size


def run_scenario(path: Path | str, shift_m: float = 0.0, seed: int | None = None,
                 ids: tuple[str, ...] | None = None) -> tuple[Scenario, RunResult]:
    """Run a scenario file (a name in ssti_plan/scenarios or a path) with its traffic moved
    ``shift_m`` [m] along the lane (statics' ``offset_m``, movers' ``start_offset_m``; only
    the entries in ``ids`` when given) and, when given, ``seed`` as the LIDAR noise seed."""
    p = Path(path)
    if not p.suffix:
        p = SCENARIOS / f"{path}.yaml"
    scenario, base = load_scenario(p)
    traffic = []
    for t in scenario.traffic:
        if ids is not None and t.id not in ids:
            traffic.append(t)
            continue
        key = "start_offset_m" if hasattr(t, "start_offset_m") else "offset_m"
        traffic.append(t.model_copy(update={key: getattr(t, key) + shift_m}))
    update: dict[str, object] = {"traffic": tuple(traffic)}
    if seed is not None:
        update["seed"] = seed
    scenario = scenario.model_copy(update=update)
    cfg = load_config(None, dict(scenario.config) or None).config
    return scenario, Simulation(scenario, cfg, base).run()


def assert_rerouted_around(res: RunResult, point: str) -> Any:
    """``res`` (a simulation result) was not reported unreachable, had no collision and no
    road violation, and asked for a new route whose detail names ``point`` (the excluded
    waypoint); returns that reroute event."""
    kinds = [e.kind for e in res.events]
    assert res.outcome != "unreachable", res.events
    assert res.collisions == 0 and res.road_violations == 0, res.events
    assert "reroute" in kinds, kinds
    reroute = next(e for e in res.events if e.kind == "reroute")
    assert point in reroute.detail, reroute
    return reroute
