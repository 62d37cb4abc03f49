"""Benchmarks of the maneuvers package: the lane-change NMPC tick and turnaround solves.

``lane_change_nmpc``: warm IPOPT solves (compiled NLP functions, ``codegen``) along a moving
initial state (N = 50, dt = 0.1 s), one sample per tick; the lateral target alternates between the two lanes every 50 ticks
(a new lane change starts at each switch) and the measured state is the predicted one plus
a small deterministic disturbance, so no tick is a trivial re-solve. Baseline: the same
ticks cold. ``lane_change_nmpc_sx``: the same warm ticks with the NLP evaluated in CasADi's SX
virtual machine (baseline: the compiled ticks). FATROP (compiled) side by side (warm, baseline the IPOPT warm ticks; and cold).
``lane_change_nmpc_mover``: the warm IPOPT ticks with a slower car ahead (the formulation
with obstacle slots; without obstacles the planner uses its obstacle-free formulation).
``lane_change_nmpc_rti``: the production per-tick mode, the SQP real-time iteration (one
HPIPM QP per tick from the previous solution shifted, ``solver="rti"``; IPOPT seeds the first
tick of every lane change, cold, as the closed loop does at each release, and is the
fallback), the same ticks; baseline: the cold IPOPT ticks.
``lane_change_nmpc_rti_mover``: the same with the slower car ahead; baseline: the warm IPOPT
mover ticks. ``lane_change_one_shot``: what the closed loop solved before the receding horizon,
one cold solve of the closed-loop formulation (N = 60, dt = 0.15 s, two obstacle slots) per
decision, on the same states.
``turnaround_grid``: one sample per road of the test grid (parameter-only solves of the
cached phase problems); ``turnaround_hard_7m``: the 7 m road, R_min 6 m, 4.5 x 1.8 m car;
``turnaround_narrow_6m``: the 6 m road, R_min 7 m, 4.9 x 1.9 m car (more moves than the
regular 9: the probes 3-9, then the geometric construction's count).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import replace

from benchmarks.harness import Case
from maneuvers import (
    FrenetState,
    LaneChangeConfig,
    LaneChangePlanner,
    LaneChangeRequest,
    Obstacle,
    ReferencePath,
    Road,
    VehicleParams,
    plan_turnaround,
)
from ssti_plan.behaviors.lane_change import DEFAULT_NMPC_CONFIG

VEH = VehicleParams(max_speed_mps=35.0)
LANE_M = 3.5
SPEED_MPS = 12.0
_planners: dict[str, LaneChangePlanner] = {}
_ref = ReferencePath.straight(5000.0)
_stats: dict[str, dict] = {}


def _planner(solver: str) -> LaneChangePlanner:
    """``ipopt`` / ``fatrop``: compiled NLP functions (codegen, cached on disk: the first run
    of a new formulation compiles for ~1 min); ``ipopt_sx``: the same problem in CasADi's SX
    virtual machine."""
    if solver not in _planners:
        if solver == "one_shot":
            cfg = replace(DEFAULT_NMPC_CONFIG, codegen=True)
        else:
            cfg = LaneChangeConfig(horizon_steps=50, dt_s=0.1, solver=solver.removesuffix("_sx"),
                                   codegen=not solver.endswith("_sx"))
        _planners[solver] = LaneChangePlanner(VEH, cfg)
    return _planners[solver]


def _request(state: FrenetState, target: float, start_s: float, start_d: float,
             obstacles: tuple[Obstacle, ...] = ()) -> LaneChangeRequest:
    return LaneChangeRequest(state, target, SPEED_MPS, -0.5 * LANE_M, 1.5 * LANE_M,
                             start_s_m=start_s, start_offset_m=start_d, obstacles=obstacles)


def _mover(t_s: float) -> tuple[Obstacle, ...]:
    """A car in the ego's first lane, 30 m ahead at t = 0, driving 11 m/s (the ego 12 m/s)."""
    return (Obstacle.from_box(30.0 + 11.0 * t_s, 0.0, 4.8, 1.9, vs_mps=11.0),)


def _loop(solver: str, warm: bool, n: int, name: str, with_mover: bool = False) -> list[float]:
    pl = _planner(solver)
    pl.reset()
    state = FrenetState(0.0, 0.0, 0.0, SPEED_MPS)
    target, start_s, start_d = LANE_M, 0.0, 0.0
    times: list[float] = []
    kinds: list[str] = []
    solver_s: list[float] = []
    iters: list[int] = []
    failures = 0
    fallbacks0 = sum(c.rti_fallbacks for c in pl._cores.values())
    for k in range(n):
        if k > 0 and k % 50 == 0:
            start_s, start_d = state.s_m, target
            target = 0.0 if target > 0 else LANE_M
            if solver == "rti":
                # production: a new lane change starts a new receding session (the closed
                # loop resets the planner when the CIM releases a change), seeded cold
                pl.reset()
        if not warm:
            pl.reset()
        t0 = time.perf_counter()
        obs = _mover(0.1 * k) if with_mover else ()
        res = pl.solve(_ref, _request(state, target, start_s, start_d, obs), warm_start=warm)
        times.append(time.perf_counter() - t0)
        kinds.append(res.message.split(":")[0])
        solver_s.append(res.solve_time_s)
        iters.append(res.iterations)
        if not res.success:
            failures += 1
            pl.reset()
            state = FrenetState(state.s_m + SPEED_MPS * 0.1, state.d_m, state.mu_rad, state.v_mps)
            continue
        z = res.frenet_states[1]
        state = FrenetState(z[0], z[1] + 0.005 * math.sin(0.7 * k), z[2], z[3], z[4], z[5])
    # where a tick's time goes: inside the solver call vs the Python around it (parameters,
    # warm-start shift, trajectory); both medians in milliseconds
    glue_s = [t - s for t, s in zip(times, solver_s, strict=True)]
    _stats[name] = {"mean_iterations": sum(iters) / len(iters), "max_iterations": max(iters),
                    "median_solver_ms": round(1e3 * statistics.median(solver_s), 3),
                    "median_python_glue_ms": round(1e3 * statistics.median(glue_s), 3),
                    "failures": failures, "solver": solver, "warm": warm,
                    "horizon_steps": pl.config.horizon_steps, "dt_s": pl.config.dt_s,
                    "rti_fallbacks": sum(c.rti_fallbacks for c in pl._cores.values()) - fallbacks0}
    if solver == "rti":
        # the ticks the RTI solved, without the cold IPOPT seed of each new lane change
        own = sorted(t for t, k in zip(times, kinds, strict=True) if k == "rti")
        if own:
            _stats[name].update({
                "rti_ticks": len(own), "seed_ticks": len(times) - len(own),
                "rti_only_median_ms": round(1e3 * statistics.median(own), 3),
                "rti_only_p99_ms": round(1e3 * own[min(int(0.99 * len(own)), len(own) - 1)], 3),
            })
    return times


def _measure(solver: str, warm: bool, name: str,
             with_mover: bool = False) -> Callable[[int], list[float]]:
    return lambda n: _loop(solver, warm, n, name, with_mover)


def _check(solver: str) -> Callable[[], None]:
    def check() -> None:
        pl = _planner(solver)
        pl.reset()
        res = pl.solve(_ref, _request(FrenetState(0, 0, 0, SPEED_MPS), LANE_M, 0.0, 0.0))
        assert res.success, res.message
        # a 5 s horizon holds most of the ~5.6 s comfortable lane change at 12 m/s
        assert res.frenet_states[-1, 1] > 0.5 * LANE_M
    return check


def _extra(name: str) -> Callable[[], dict]:
    def extra() -> dict:
        out = dict(_stats.get(name, {}))
        assert out.get("failures", 0) == 0, f"{name}: {out.get('failures')} failed ticks"
        return out
    return extra


GRID = [(1, 3.5, 5.0), (1, 5.0, 5.0), (1, 5.0, 7.0), (1, 5.0, 9.0), (2, 2.7, 5.0), (2, 2.7, 9.0),
        (2, 3.5, 5.0), (2, 3.5, 7.0), (2, 5.0, 7.0), (2, 5.0, 9.0)]
HARD = (Road(7.0, 1), VehicleParams(length_m=4.5, width_m=1.8, wheelbase_m=2.7,
                                    rear_overhang_m=0.9, min_turn_radius_m=6.0))


def _grid_cases() -> list[tuple[Road, VehicleParams]]:
    return [(Road(2 * n * w, n), VehicleParams(min_turn_radius_m=r)) for n, w, r in GRID]


def _turn_check() -> None:
    for road, veh in [*_grid_cases(), HARD]:
        res = plan_turnaround(road, veh)  # also builds and caches the phase problems
        assert res.feasible, (road, res.reason)


def _turn_measure(n: int) -> list[float]:
    out: list[float] = []
    rows = []
    cases = _grid_cases()
    for i in range(n):
        road, veh = cases[i % len(cases)]
        t0 = time.perf_counter()
        res = plan_turnaround(road, veh)
        out.append(time.perf_counter() - t0)
        assert res.feasible
        if i < len(cases):
            rows.append({"road_width_m": road.width_m, "lanes_each_way": road.lanes_each_way,
                         "radius_m": veh.min_turn_radius_m, "kind": res.kind.value,
                         "cusps": res.cusps, "phases_tried": [a.n_phases for a in res.attempts],
                         "solve_time_s": round(out[-1], 4)})
    _stats["turnaround_grid"] = {"cases": rows}
    return out


def _hard() -> None:
    res = plan_turnaround(*HARD)
    assert res.feasible and res.cusps == 4


NARROW = (Road(6.0, 1), VehicleParams(length_m=4.9, width_m=1.9, wheelbase_m=2.85,
                                      rear_overhang_m=1.0, min_turn_radius_m=7.0))


def _narrow() -> None:
    res = plan_turnaround(*NARROW)
    assert res.feasible and res.n_phases > 9


def cases(quick: bool) -> list[Case]:
    return [
        Case("lane_change_nmpc_cold", measure=_measure("ipopt", False, "lane_change_nmpc_cold"),
             repeats=200, quick_repeats=10, check=_check("ipopt"),
             extra=_extra("lane_change_nmpc_cold"),
             description="IPOPT cold solves along the moving state (N=50, dt=0.1 s)"),
        Case("lane_change_nmpc", measure=_measure("ipopt", True, "lane_change_nmpc"),
             baseline="lane_change_nmpc_cold", repeats=200, quick_repeats=10,
             check=_check("ipopt"), extra=_extra("lane_change_nmpc"), goal_s=0.005,
             description="IPOPT warm solves (shifted solution + multipliers), N=50, dt=0.1 s, "
                         "compiled NLP functions"),
        Case("lane_change_nmpc_sx", measure=_measure("ipopt_sx", True, "lane_change_nmpc_sx"),
             baseline="lane_change_nmpc", repeats=200, quick_repeats=10,
             check=_check("ipopt_sx"), extra=_extra("lane_change_nmpc_sx"),
             description="IPOPT warm solves, the NLP in CasADi's SX virtual machine (no codegen); "
                         "baseline = the compiled ticks"),
        Case("lane_change_nmpc_fatrop_cold",
             measure=_measure("fatrop", False, "lane_change_nmpc_fatrop_cold"),
             repeats=200, quick_repeats=10, check=_check("fatrop"),
             extra=_extra("lane_change_nmpc_fatrop_cold"),
             description="FATROP cold solves along the moving state"),
        Case("lane_change_nmpc_fatrop", measure=_measure("fatrop", True, "lane_change_nmpc_fatrop"),
             baseline="lane_change_nmpc", repeats=200, quick_repeats=10, check=_check("fatrop"),
             extra=_extra("lane_change_nmpc_fatrop"), goal_s=0.005,
             description="FATROP warm solves; baseline = IPOPT warm"),
        Case("lane_change_nmpc_mover", measure=_measure("ipopt", True, "lane_change_nmpc_mover", True),
             baseline="lane_change_nmpc", repeats=200, quick_repeats=10, check=_check("ipopt"),
             extra=_extra("lane_change_nmpc_mover"), goal_s=0.005,
             description="IPOPT warm ticks with a slower car ahead (2 obstacle slots active)"),
        Case("lane_change_nmpc_rti", measure=_measure("rti", True, "lane_change_nmpc_rti"),
             baseline="lane_change_nmpc_cold", repeats=200, quick_repeats=10,
             check=_check("rti"), extra=_extra("lane_change_nmpc_rti"), goal_s=0.002,
             description="production per-tick receding NMPC: SQP real-time iteration (one "
                         "OSQP QP per tick, warm: shifted primal and dual), N=50, dt=0.1 s; "
                         "baseline = IPOPT cold"),
        Case("lane_change_nmpc_rti_mover",
             measure=_measure("rti", True, "lane_change_nmpc_rti_mover", True),
             baseline="lane_change_nmpc_mover", repeats=200, quick_repeats=10,
             check=_check("rti"), extra=_extra("lane_change_nmpc_rti_mover"), goal_s=0.002,
             description="the RTI ticks with the slower car ahead; baseline = IPOPT warm"),
        Case("lane_change_one_shot", measure=_measure("one_shot", False, "lane_change_one_shot"),
             baseline="lane_change_nmpc_rti", repeats=50, quick_repeats=5,
             check=_check("one_shot"), extra=_extra("lane_change_one_shot"),
             description="the closed loop's one-shot cold solve per decision (N=60, dt=0.15 s, "
                         "2 obstacle slots); baseline = the RTI ticks"),
        Case("turnaround_grid", measure=_turn_measure, repeats=len(GRID) * 3,
             quick_repeats=len(GRID), check=_turn_check, extra=lambda: dict(_stats["turnaround_grid"]),
             goal_s=0.3, description="plan_turnaround over the test grid (cached problems)"),
        Case("turnaround_hard_7m", fn=_hard, repeats=10, quick_repeats=2, warmup=1, goal_s=0.3,
             description="7 m road, R_min 6 m, 4.5 x 1.8 m car: 5 moves, 4 cusps"),
        Case("turnaround_narrow_6m", fn=_narrow, repeats=5, quick_repeats=1, warmup=1,
             description="6 m road, R_min 7 m, 4.9 x 1.9 m car: 17 moves after the 3-9 probes"),
    ]
