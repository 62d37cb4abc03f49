"""The road-block campaign (issue 15): ``python -m benchmarks blockages``.

A library of blockage cases on real maps (the DARPA sample and final-event maps, which ship in
the package, and the NQE, Victorville, UT Austin and Stanford maps of ``../shared``), each run
with several seeds in closed loop with the default car. A case says where the ego starts, which
checkpoints it must reach, and where the road is blocked; the seed moves every blockage along
its lane (uniform in +-``jitter_m``), moves single-lane barriers sideways a little, and seeds
the LIDAR noise. A *closure* is a barrier across every lane of the segment abreast the point
(both directions: the standard DARPA road block); a *lane* block stands in one lane.

Every case × seed must end as the case expects:

- ``completed``: every checkpoint reached, 0 collisions, 0 road violations;
- ``unreachable``: the goal really is cut off; the run ends with outcome ``unreachable`` (exit 3
  of ``ssti-plan run``) before half of its time limit, with the excluded points named;

and never by the time limit. Each generated scenario is written out (``--out``) as a scenario
file that ``ssti-plan run`` runs alone. Before running, each case is checked against the map:
the first route must pass within 3 m of every blockage (a case whose blockage is off the route
tests nothing and is an error).

The outcomes table gives, per case × seed: outcome, whether it met the expectation, time to
resolve (from the first sign of the blockage, ``blocked``/``back_up``/``stop``, to the
``reroute`` or ``unreachable``), turnaround moves, reroutes, collisions, road violations, sim
and wall time. The baseline in the same run is each completed case's mission without its
blockages (seed 0): ``detour_ratio`` = sim time with the blockage / without.

Exit codes: 0 every run met its case's expectation; 1 some did not; 2 bad arguments or a case
inconsistent with its map. With ``--json`` stdout holds one JSON document; progress goes to
stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from ssti_plan.sim import maps, reachability
from ssti_plan.sim.reachability import Block

REPO = Path(__file__).resolve().parents[1]
Expect = Literal["completed", "unreachable"]


@dataclass(frozen=True)
class Case:
    """A blockage case: map (built-in name, or ``shared:FILE`` in ../shared/data/rndf),
    mission checkpoints, start waypoint, blockages, extra traffic (scenario ``traffic``
    entries: movers, parked cars), the expected outcome and the time limit [s]."""

    name: str
    map: str
    mission: tuple[int, ...]
    start: str
    blocks: tuple[Block, ...]
    expect: Expect
    time_limit_s: float = 400.0
    traffic: tuple[dict[str, Any], ...] = ()
    description: str = ""
    quick: bool = False  # also run in the test suite (one seed)


# ---------------------------------------------------------------------------------------------
# the library
D, U = "darpa_sample", "ucfe"
NQE = "shared:darpa_nqe_rndf.rndf"
VV = "shared:cornell_victorville_1.2.rndf"
UT = "shared:utaustin_prc_large.rndf"
SF = "shared:stanford_shoreline.rndf"

CASES: tuple[Case, ...] = (
    # --- DARPA sample map
    Case("darpa_closure_4_unreachable", D, (10,), "4.2.1", (Block("4.2.1", 60.0),),
         "unreachable", 300.0, quick=True,
         description="closure across New York Rd; 4.2.2 is only reached through it"),
    Case("darpa_closure_4_kturn", D, (13,), "4.1.5", (Block("4.1.5", 40.0),), "completed",
         400.0, quick=True,
         description="closure across New York Rd heading south: K-turn, reroute north"),
    Case("darpa_lane_4_kturn", D, (13,), "4.1.5",
         (Block("4.1.5", 40.0, "lane", width_m=3.0),), "completed", 400.0,
         description="a barrier in the ego's lane only: back up, K-turn, reroute"),
    Case("darpa_after_exit_4", D, (13,), "10.2.3", (Block("4.2.1", 7.0, "lane", 2.0,
                                                          width_m=3.0),),
         "completed", 500.0, description="a barrier just after a left turn into 4.2"),
    Case("darpa_parked_6", D, (6,), "6.2.5", (Block("6.2.6", 0.0, "lane", 8.0, length_m=4.5,
                                                    width_m=1.8),),
         "completed", 300.0, description="a parked car on a two-lane one-way circle"),
    Case("darpa_closure_10", D, (1,), "10.1.2", (Block("10.1.2", 40.0),), "completed", 500.0,
         description="closure across Tennessee Rd"),
    Case("darpa_closure_13", D, (9,), "13.1.2", (Block("13.1.2", 60.0),), "completed", 500.0,
         description="closure across Virginia Rd: K-turn, back south and round by 10 and 3"),
    Case("darpa_closure_13_cp", D, (3,), "13.1.3", (Block("13.1.3", 30.0),), "unreachable",
         300.0, description="closure in the bend of Virginia Rd just before checkpoint 3, "
         "which is only reached through it"),
    # --- UC final-event map
    Case("ucfe_closure_24", U, (23,), "24.1.2", (Block("24.1.3", 30.0),), "completed", 400.0,
         quick=True, description="closure across Texas Ave"),
    Case("ucfe_dead_end_4", U, (75,), "3.1.3", (Block("4.1.1", 8.0, "lane", 2.0, width_m=4.0),),
         "unreachable", 300.0, quick=True,
         description="a barrier in the one-lane dead end Pit Ln before its checkpoint"),
    Case("ucfe_closure_11", U, (89,), "11.1.10", (Block("11.1.11", 20.0),), "unreachable",
         300.0, description="closure across Washington St before checkpoint 89, which is "
         "only reached through it"),
    Case("ucfe_closure_11_far", U, (32,), "11.1.10", (Block("11.1.11", 20.0),), "completed",
         600.0, description="closure across Washington St; the checkpoint beyond it is "
         "reached round the block"),
    Case("ucfe_closure_12", U, (26,), "12.1.25", (Block("12.1.27", 15.0),), "unreachable",
         300.0, description="closure across Carolina Ave (4.9 m lanes) before checkpoint 26"),
    Case("ucfe_lane_28", U, (83,), "28.2.5", (Block("28.2.8", 0.0, "lane", 8.0,
                                                    length_m=4.5, width_m=2.0),),
         "completed", 400.0, description="a stalled car in one lane of two-lane Phantom Rd"),
    # --- NQE map
    Case("nqe_closure_12", NQE, (14,), "12.1.6", (Block("12.1.8", 20.0),), "completed", 500.0,
         description="closure across Utah St"),
    Case("nqe_closure_11", NQE, (10,), "11.1.5", (Block("11.1.8", 10.0),), "completed", 600.0,
         description="closure across Carolina Ave (4.9 m lanes)"),
    Case("nqe_closure_10", NQE, (8,), "10.1.8", (Block("10.1.10", 10.0),), "completed",
         600.0, description="closure across Washington St, the checkpoint on the way back"),
    Case("nqe_dead_end_7", NQE, (4,), "6.1.3", (Block("7.1.1", 10.0, "lane", 3.0, width_m=4.0),),
         "unreachable", 300.0, description="a barrier in the dead end Pit Ln"),
    Case("nqe_checkpoint_8", NQE, (5,), "8.1.1", (Block("8.1.2", 15.0),), "unreachable",
         300.0, description="closure just before a checkpoint on Sabre Blvd"),
    # --- Victorville (Cornell)
    Case("vv_lane_3", VV, (23,), "3.1.5", (Block("3.1.10", 0.0, "lane", 4.0, length_m=4.5,
                                              width_m=2.0),),
         "completed", 300.0, description="a stalled car in one lane of a two-lane one-way road"),
    Case("vv_closure_10", VV, (87,), "10.1.5", (Block("10.1.15", 5.0),), "completed", 500.0,
         description="closure across a two-way road"),
    # --- UT Austin PRC
    Case("ut_closure_6", UT, (14,), "6.1.5", (Block("6.1.10", 10.0),), "completed", 500.0,
         description="closure across a two-way road"),
    Case("ut_closure_1", UT, (15,), "1.1.6", (Block("1.1.7", 10.0),), "unreachable", 300.0,
         description="closure across a two-way road before its checkpoint"),
    # --- Stanford shoreline
    Case("sf_closure_2", SF, (3,), "2.1.1", (Block("2.1.2", 5.0, jitter_m=3.0),),
         "unreachable", 300.0, description="closure across a short two-way block before "
         "its checkpoint"),
    Case("sf_closure_2_far", SF, (9,), "2.1.1", (Block("2.1.2", 5.0, jitter_m=3.0),),
         "completed", 500.0, description="closure across a short two-way block, the "
         "checkpoint on the next block"),
)


# ---------------------------------------------------------------------------------------------
def map_source(case: Case) -> str | None:
    """The scenario's ``map`` value: the built-in name, or the absolute path of the shared
    file (None when ../shared is absent)."""
    return maps.map_source(case.map)


class CaseError(ValueError):
    """A case inconsistent with its map (names the case)."""


def place(case: Case, seed: int, paths: Any, net: Any, default_width_m: float
          ) -> list[dict[str, Any]]:
    """The case's blockages for one seed as scenario ``traffic`` entries (map-frame boxes)."""
    rng = np.random.default_rng([seed, sum(map(ord, case.name))])
    try:
        return reachability.place_blocks(case.blocks, rng, paths, net, default_width_m, case.name)
    except ValueError as exc:
        raise CaseError(str(exc)) from exc


def reference_reachable(case: Case, traffic: list[dict[str, Any]], net: Any,
                        default_width_m: float, route_lanes: frozenset[Any] = frozenset()
                        ) -> bool:
    """The independent reachability answer (:func:`ssti_plan.sim.reachability.reference_reachable`)
    for the case's start and mission."""
    return reachability.reference_reachable(case.start, case.mission, traffic, net,
                                        default_width_m, route_lanes)


def scenario_doc(case: Case, seed: int, traffic: list[dict[str, Any]], map_value: str,
                 with_blocks: bool = True) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "name": f"{case.name}-s{seed}" if with_blocks else f"{case.name}-baseline",
        "description": case.description + f" (blockage campaign, seed {seed})",
        "map": map_value,
        "mission": list(case.mission),
        "start": {"waypoint": case.start},
        "traffic": (traffic if with_blocks else []) + [dict(t) for t in case.traffic],
        "end": {"time_limit_s": case.time_limit_s},
        "seed": seed,
    }
    if not doc["traffic"]:
        del doc["traffic"]
    return doc


@dataclass
class Outcome:
    case: str
    seed: int
    map: str
    expect: str
    outcome: str
    ok: bool
    why: str
    resolve_s: float | None
    moves: int
    reroutes: int
    collisions: int
    road_violations: int
    min_clearance_m: float
    sim_time_s: float
    wall_time_s: float
    events: list[str] = field(default_factory=list)


def _first(events: list[Any], kinds: tuple[str, ...]) -> float | None:
    return next((e.t_s for e in events if e.kind in kinds), None)


def judge(case: Case, res: Any) -> tuple[bool, str]:
    """Did the run meet the case's expectation? (ok, the reason when not)."""
    limit = case.time_limit_s
    if res.outcome == "time_limit":
        return False, f"hit the time limit ({limit:.0f} s)"
    if res.outcome != case.expect:
        return False, f"outcome {res.outcome}, expected {case.expect}"
    if res.collisions:
        return False, f"{res.collisions} collision(s)"
    if res.road_violations:  # also on the way to an unreachable (a back-up off the road)
        return False, f"{res.road_violations} road violation(s)"
    if case.expect == "unreachable":
        if res.sim_time_s >= 0.5 * limit:
            return False, f"unreachable only after {res.sim_time_s:.0f} s (>= half the limit)"
        if not (res.unreachable or {}).get("excluded") and case.blocks:
            return False, "unreachable without naming the excluded points"
    return True, ""


_UNBLOCKED: dict[tuple[str, str, tuple[int, ...], str], Any] = {}


def _unblocked(case: Case) -> Any:
    """The case's mission without its blockages, planned once per map, start and mission
    (routes, drive plan, map; a Case holds dicts, so it is not itself a cache key)."""
    key = (case.name, case.map, case.mission, case.start)
    if key in _UNBLOCKED:
        return _UNBLOCKED[key]
    from ssti_plan.config import default_config
    from ssti_plan.sim.scenario import parse_scenario
    from ssti_plan.sim.simulator import Simulation

    mv = map_source(case)
    assert mv is not None
    sim = Simulation(parse_scenario(yaml.safe_dump(scenario_doc(case, 0, [], mv)), case.name),
                     default_config())
    _UNBLOCKED[key] = sim
    return sim


def prepare(case: Case, seed: int) -> tuple[dict[str, Any], str] | None:
    """The scenario document of a case and seed (None when its map is absent); checks that
    the first route passes every blockage and that the document is a valid scenario."""
    from shapely.geometry import LineString, Point

    from ssti_plan.config import ConfigError
    from ssti_plan.sim.scenario import parse_scenario

    mv = map_source(case)
    if mv is None:
        return None
    base = _unblocked(case)
    traffic = place(case, seed, base.paths, base.net, base.cfg.map.default_lane_width_m)
    pts = np.vstack([np.column_stack([r.path.x_m, r.path.y_m]) for r in base.plan.runs])
    route = LineString(pts)
    for k in range(len(case.blocks)):
        mine = [t for t in traffic if t["id"].startswith(f"{case.name}_b{k}")]
        off = min((route.distance(Point(t["x_m"], t["y_m"])) for t in mine), default=math.inf)
        if off > 3.0:
            raise CaseError(f"{case.name}: blockage {k} ({case.blocks[k].at}) is {off:.1f} m "
                            "off the first route: the case tests nothing")
    doc = scenario_doc(case, seed, traffic, mv)
    try:
        parse_scenario(yaml.safe_dump(doc), case.name)
    except ConfigError as exc:
        raise CaseError(f"{case.name}: not a valid scenario: {exc}") from exc
    return doc, mv


def route_lanes(case: Case) -> frozenset[Any]:
    """The lanes of the case's first route (unblocked), for :func:`reference_reachable`."""
    from rndf import LaneId

    base = _unblocked(case)
    return frozenset(LaneId(n.a, n.b) for leg in base.route.legs for n in leg.nodes
                     if base.net.has_lane(LaneId(n.a, n.b)))


def run_one(case: Case, seed: int, out_dir: str | None = None) -> Outcome | None:
    """Run one case with one seed (None when its map is absent)."""
    from ssti_plan.config import default_config
    from ssti_plan.sim.scenario import parse_scenario
    from ssti_plan.sim.simulator import Simulation

    prep = prepare(case, seed)
    if prep is None:
        return None
    doc, _ = prep
    text = yaml.safe_dump(doc, sort_keys=False)
    if out_dir:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        (Path(out_dir) / f"{case.name}_s{seed}.yaml").write_text(text)
    t0 = time.perf_counter()
    res = Simulation(parse_scenario(text, case.name), default_config()).run()
    wall = time.perf_counter() - t0
    ok, why = judge(case, res)
    t_sign = _first(res.events, ("blocked", "back_up", "stop"))
    t_end = _first(res.events, ("reroute", "unreachable"))
    resolve = None if t_end is None else round(t_end - (t_sign if t_sign is not None
                                                        and t_sign <= t_end else 0.0), 2)
    return Outcome(case.name, seed, case.map, case.expect, res.outcome, ok, why, resolve,
                   sum(e.kind == "turnaround_done" for e in res.events),
                   sum(e.kind == "reroute" for e in res.events), res.collisions,
                   res.road_violations, round(res.min_clearance_m, 3),
                   round(res.sim_time_s, 2), round(wall, 2),
                   [f"{e.t_s:.1f} {e.kind} {e.where} {e.detail}"[:140] for e in res.events
                    if e.kind not in ("gear", "follow", "checkpoint_near")][-14:])


def baseline_s(case: Case) -> float | None:
    """Sim time of the case's mission without its blockages (None: absent map / not completed)."""
    from ssti_plan.config import default_config
    from ssti_plan.sim.scenario import parse_scenario
    from ssti_plan.sim.simulator import Simulation

    mv = map_source(case)
    if mv is None or case.expect != "completed":
        return None
    doc = scenario_doc(case, 0, [], mv, with_blocks=False)
    res = Simulation(parse_scenario(yaml.safe_dump(doc), case.name), default_config()).run()
    return round(res.sim_time_s, 2) if res.completed else None


# ---------------------------------------------------------------------------------------------
def _versions() -> dict[str, str]:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for pkg in ("numpy", "casadi", "osqp", "ruckig", "python-fcl", "shapely", "networkx",
                "ray"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            pass
    return out


def _quantile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(int(math.ceil(q * len(xs))) - 1, len(xs) - 1)] if xs else math.nan


def table(outcomes: list[Outcome], baselines: dict[str, float | None]) -> str:
    head = ("| case | seed | expect | outcome | ok | resolve s | moves | reroutes | coll | "
            "road | sim s | detour | wall s |\n|" + "---|" * 13 + "\n")
    rows = []
    for o in outcomes:
        b = baselines.get(o.case)
        det = f"{o.sim_time_s / b:.2f}" if b and o.outcome == "completed" else ""
        rows.append(f"| {o.case} | {o.seed} | {o.expect} | {o.outcome} | "
                    f"{'yes' if o.ok else 'NO: ' + o.why} | "
                    f"{'' if o.resolve_s is None else o.resolve_s} | {o.moves} | {o.reroutes} | "
                    f"{o.collisions} | {o.road_violations} | {o.sim_time_s} | {det} | "
                    f"{o.wall_time_s} |")
    return head + "\n".join(rows) + "\n"


def summary(outcomes: list[Outcome], baselines: dict[str, float | None]) -> dict[str, Any]:
    walls = [o.wall_time_s for o in outcomes]
    dets = [o.sim_time_s / b for o in outcomes
            if (b := baselines.get(o.case)) and o.outcome == "completed"]
    return {
        "runs": len(outcomes), "met": sum(o.ok for o in outcomes),
        "failed": [f"{o.case} s{o.seed}: {o.why}" for o in outcomes if not o.ok],
        "cases": len({o.case for o in outcomes}),
        "maps": sorted({o.map for o in outcomes}),
        "time_limit_endings": sum(o.outcome == "time_limit" for o in outcomes),
        "wall_s_median": round(statistics.median(walls), 2) if walls else None,
        "wall_s_p99": round(_quantile(walls, 0.99), 2) if walls else None,
        "real_time_factor_median": round(statistics.median(
            [o.sim_time_s / o.wall_time_s for o in outcomes if o.wall_time_s > 0]), 1)
        if outcomes else None,
        "detour_ratio_median": round(statistics.median(dets), 2) if dets else None,
        "detour_ratio_p99": round(_quantile(dets, 0.99), 2) if dets else None,
    }


def _run_all(jobs: list[tuple[Case, int]], out_dir: str | None, workers: int,
             log: Any) -> list[Outcome | None]:
    if workers <= 1:
        res = []
        for i, (c, s) in enumerate(jobs):
            o = run_one(c, s, out_dir)
            res.append(o)
            if o is not None:
                log(f"[{i + 1}/{len(jobs)}] {c.name} s{s}: {o.outcome}"
                    f"{'' if o.ok else ' FAILED: ' + o.why} ({o.wall_time_s:.0f} s)")
        return res
    try:
        import ray
    except ImportError:
        raise SystemExit("blockages: --workers > 1 needs Ray: pip install '.[distributed]'"
                         ) from None
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
             ignore_reinit_error=True)
    remote = ray.remote(run_one)
    refs = [remote.remote(c, s, out_dir) for c, s in jobs]
    done: dict[Any, Outcome | None] = {}
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        for r in ready:
            done[r] = o = ray.get(r)
            if o is not None:
                log(f"[{len(done)}/{len(jobs)}] {o.case} s{o.seed}: {o.outcome}"
                    f"{'' if o.ok else ' FAILED: ' + o.why} ({o.wall_time_s:.0f} s)")
    ray.shutdown()
    return [done[r] for r in refs]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks blockages", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=5, help="seeds per case (default 5)")
    p.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    p.add_argument("--quick", action="store_true", help="the test suite's cases, one seed")
    p.add_argument("--workers", type=int, default=1,
                   help="parallel runs on Ray (needs the 'distributed' extra); default 1")
    p.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "blockages"),
                   help="folder for the scenario files and the report")
    p.add_argument("--no-baseline", action="store_true", help="skip the unblocked baselines")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    args = p.parse_args(argv)

    def log(m: str) -> None:
        print(m, file=sys.stderr, flush=True)
    if args.list:
        for c in CASES:
            print(f"{c.name}\t{c.map}\t{c.expect}\t{c.description}")
        return 0
    if args.seeds < 1 or args.workers < 1:
        log("blockages: --seeds and --workers must be >= 1")
        return 2
    names = [n for n in args.cases.split(",") if n]
    by_name = {c.name: c for c in CASES}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        log(f"blockages: unknown case(s) {unknown}; see --list")
        return 2
    chosen = [by_name[n] for n in names] if names else [
        c for c in CASES if c.quick or not args.quick]
    seeds = range(1 if args.quick else args.seeds)
    skipped = [c.name for c in chosen if map_source(c) is None]
    if skipped:
        log(f"blockages: ../shared absent (set SSTI_SHARED_DATA): skipping {skipped}")
    chosen = [c for c in chosen if c.name not in skipped]
    out_dir = Path(args.out)
    try:
        outcomes = [o for o in _run_all([(c, s) for c in chosen for s in seeds],
                                        str(out_dir / "scenarios"), args.workers, log)
                    if o is not None]
    except CaseError as exc:
        log(f"blockages: {exc}")
        return 2
    baselines: dict[str, float | None] = {}
    if not args.no_baseline:
        for c in chosen:
            baselines[c.name] = baseline_s(c)
    report = {"summary": summary(outcomes, baselines), "versions": _versions(),
              "machine": platform.platform(), "skipped": skipped,
              "baselines_s": baselines, "outcomes": [asdict(o) for o in outcomes]}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "latest.json").write_text(json.dumps(report, indent=2))
    md = table(outcomes, baselines)
    (out_dir / "latest.md").write_text(md)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(md, end="")
        print(json.dumps(report["summary"], indent=2))
        print("versions: " + ", ".join(f"{k} {v}" for k, v in report["versions"].items()))
    return 0 if all(o.ok for o in outcomes) else 1
