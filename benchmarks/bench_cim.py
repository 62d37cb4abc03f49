"""The CIM scenarios in closed loop (ssti_plan/scenarios/cim_*.yaml): one case runs all of
them; ``median_s`` is the wall time of the whole battery. Extra fields per scenario:
completion, events (the CIM's and the route's), real-time factor, the worst deliberative tick
and the worst CIM tick, and the turnaround's planning time. ``--quick`` runs three of them."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from benchmarks.harness import Case

SCENARIOS = Path(__file__).resolve().parents[1] / "ssti_plan" / "scenarios"
QUICK = ("cim_static_lane_change", "cim_pass", "cim_k_turn")
SKIP_EVENTS = {"stop_sign", "turn_done", "lane_change_done", "turnaround_done", "gear",
               "start"}


def _run_all(names: list[str]) -> dict[str, Any]:
    from ssti_plan.config import load_config
    from ssti_plan.sim.scenario import load_scenario
    from ssti_plan.sim.simulator import Simulation

    out: dict[str, Any] = {}
    for name in names:
        scenario, base = load_scenario(SCENARIOS / f"{name}.yaml")
        cfg = load_config(None, dict(scenario.config) or None).config
        res = Simulation(scenario, cfg, base).run()
        out[name] = {
            "completed": res.completed,
            "expectations_met": res.expectations_met,
            "events": [e.kind for e in res.events if e.kind not in SKIP_EVENTS],
            "collisions": res.collisions,
            "road_violations": res.road_violations,
            "sim_time_s": round(res.sim_time_s, 1),
            "wall_time_s": round(res.wall_time_s, 2),
            "real_time_factor": round(res.real_time_factor, 1),
            "worst_plan_tick_s": round(res.worst_plan_tick_s, 4),
            "worst_cim_tick_s": round(res.worst_cim_tick_s, 4),
            "turnaround_plan_s": [round(x, 3) for x in res.turnaround_plan_s],
        }
    return out


def cases(quick: bool) -> list[Case]:
    names = list(QUICK) if quick else sorted(p.stem for p in SCENARIOS.glob("cim_*.yaml"))
    stats: dict[str, Any] = {}

    def measure(n: int) -> list[float]:
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            res = _run_all(names)
            times.append(time.perf_counter() - t0)
            bad = [k for k, v in res.items() if not v["expectations_met"]]
            assert not bad, f"scenarios failing their expectations: {bad}"
            stats["scenarios"] = res
        runs = stats["scenarios"].values()
        stats["completed"] = sum(v["completed"] for v in runs)
        stats["total"] = len(names)
        stats["worst_cim_tick_s"] = max(v["worst_cim_tick_s"] for v in runs)
        turns = [t for v in runs for t in v["turnaround_plan_s"]]
        stats["turnaround_plan_s_max"] = max(turns) if turns else None
        stats["real_time_factor_min"] = min(v["real_time_factor"] for v in runs)
        return times

    return [Case(name="cim_scenarios", measure=measure, repeats=1, quick_repeats=1,
                 extra=lambda: dict(stats),
                 description="every CIM scenario in closed loop (completion, events, RTF, "
                             "worst ticks, turnaround planning time)")]
