"""Closed-loop simulation speed: real-time factor (sim time / wall time) of whole missions and
the worst deliberative tick. ``median_s`` is the wall time of one run."""

from __future__ import annotations

import time
from typing import Any

from benchmarks.harness import Case


def _scenario(name: str, quick: bool) -> Any:
    from ssti_plan.sim.scenario import parse_scenario

    if quick:  # a short leg with a stop sign: the smoke mode the tests run
        return parse_scenario(f"name: {name}\nmap: darpa_sample\nmission: [1, 2]\n")
    if name == "closed_loop_default":
        from ssti_plan.cli.commands.run import builtin_scenarios

        return parse_scenario(builtin_scenarios()["default"])
    return parse_scenario("name: ucfe10\nmap: ucfe\nmission: ucfe_mdf_1\n"
                          "end: {time_limit_s: 3000, stop_after_checkpoints: 10}\n")


def _case(name: str, quick: bool, description: str) -> Case:
    stats: dict[str, Any] = {}

    def measure(n: int) -> list[float]:
        from ssti_plan.config import default_config
        from ssti_plan.sim.simulator import Simulation

        out, rtf, worst, sim_t = [], [], [], []
        for _ in range(n):
            sim = Simulation(_scenario(name, quick), default_config())
            t0 = time.perf_counter()
            res = sim.run()
            out.append(time.perf_counter() - t0)
            assert res.completed, f"{name}: the mission did not complete"
            assert res.collisions == 0 and res.road_violations == 0
            rtf.append(res.real_time_factor)
            worst.append(res.worst_plan_tick_s)
            sim_t.append(res.sim_time_s)
        stats.update(real_time_factor=round(sorted(rtf)[len(rtf) // 2], 2),
                     worst_plan_tick_s=round(max(worst), 5), sim_time_s=round(sim_t[0], 2),
                     goal_real_time_factor=20.0)
        return out

    return Case(name=name, measure=measure, repeats=3, quick_repeats=1,
                extra=lambda: dict(stats), description=description)


def cases(quick: bool) -> list[Case]:
    return [
        _case("closed_loop_default", quick,
              "the DARPA sample mission (18 checkpoints) in closed loop; goal RTF >= 20"),
        _case("closed_loop_ucfe", quick,
              "UC final event MDF 1, first 10 checkpoints, in closed loop"),
    ]
