"""The randomized scenario campaign (issue 16.5): ``python -m benchmarks campaign``.

N generated scenarios (``ssti_plan.sim.generate``: seeds S..S+N-1 over the real maps and the
ten kinds; ``--maps`` / ``--kinds`` to narrow) run in closed loop through the sweep
(``ssti_plan.sim.sweep``: Ray when installed, else a process pool; one worker runs in this
process). Every run is classified (completed / unreachable / stuck / time_limit / violation /
collision / exception, and whether that is what the independent reachability answer expects)
and judged by the strict metrics apart from its class (``strict_violations``).

The report gives outcome rates by map and kind; collisions and the in-loop road violations per
hour of simulated driving; the strict checks (runs failing each, failing (run, check) pairs per
hour) and figures: off-road time and area, unauthorised opposing-lane time (and all opposing-
lane time), the largest driven curvature ratio, clearance below the safety margin, stuck runs;
the throughput of this invocation (runs per minute, runs resumed from an earlier one not
counted) and the wall time per run (median, p99); library versions. ``--scaling`` runs a small
batch (``--scaling-n``, fresh folders, nothing resumed) with 1 and then 2 workers on the same
engine and reports runs per minute for each and their ratio.

Files under ``--out`` (default ``benchmarks/results/campaign/``): the sweep's ``scenarios/``
(each runnable alone with ``ssti-plan run``), ``runs/`` (a second campaign into the same
folder runs only the missing seeds), ``report.md``, ``summary.json``, ``sweep.png``,
``failing/``, and ``latest.json`` / ``latest.md`` (this report).

Exit codes: 0 every run ended as expected, in no failing class, with no strict violation; 1
otherwise; 2 bad arguments. With ``--json`` stdout holds one JSON document; progress goes to
stderr.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.harness import environment, percentile
from ssti_plan.sim import sweep as S

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "benchmarks" / "results" / "campaign"


def _per_hour(count: float, sim_s: float) -> float | None:
    return round(count / (sim_s / 3600.0), 3) if sim_s > 0 else None


def _rates(records: Sequence[S.RunRecord]) -> dict[str, float]:
    by = Counter(r.cls for r in records)
    return {c: round(by.get(c, 0) / len(records), 4) if records else 0.0 for c in S.CLASSES}


def _figures(records: Sequence[S.RunRecord]) -> dict[str, Any]:
    """The campaign's figures over ``records`` (one group or all)."""
    sim_s = sum(r.sim_time_s for r in records)
    st = S.strict_summary(records)
    f = st["figures"]
    by = Counter(r.cls for r in records)
    collisions = sum(r.collisions for r in records)
    road = sum(r.road_violations for r in records)
    opposing_all = sum((r.metrics.get("road", {}).get("opposing_lane_s") or 0.0)
                       for r in records)
    return {
        "runs": len(records),
        "classes": {c: by.get(c, 0) for c in S.CLASSES},
        "rates": _rates(records),
        "not_as_expected": sum(not r.as_expected for r in records),
        "sim_hours": round(sim_s / 3600.0, 4),
        "collisions": collisions,
        "collision_runs": sum(r.collisions > 0 for r in records),
        "road_violations": road,
        "safety_interventions": sum(r.safety_interventions for r in records),
        "safety_intervention_runs": sum(r.safety_interventions > 0 for r in records),
        "receding": S.receding_summary(records),
        "mover_conflicts": sum(r.mover_conflicts for r in records),
        "mover_conflict_runs": sum(r.mover_conflicts > 0 for r in records),
        "violations_per_hour": _per_hour(collisions + road, sim_s),
        "stuck_runs": by.get("stuck", 0),
        "strict_runs": st["runs_with_violations"],
        "strict_checks": st["checks"],
        "strict_violations_per_hour": st["violations_per_hour"],
        "offroad_s": f["offroad_s"],
        "offroad_max_m2": f["offroad_max_m2"],
        "opposing_lane_s": round(opposing_all, 4),
        "opposing_unauthorised_s": f["opposing_unauthorised_s"],
        "no_lane_s": f["no_lane_s"],
        "curvature_ratio_max": f["curvature_ratio"],
        "curvature_over_s": f["curvature_over_s"],
        "clearance_violation_runs": st["checks"]["clearance"],
        "margin_violations": f["margin_violations"],
        "below_margin_s": f["below_margin_s"],
        "gear_changes_moving": f["gear_changes_moving"],
        "accel_over_limit_samples": f["accel_over_limit_samples"],
    }


def campaign_report(records: Sequence[S.RunRecord], executed: Sequence[S.RunRecord],
                    elapsed_s: float, engine: str, workers: int) -> dict[str, Any]:
    """The campaign document from every run's record; ``executed``: the records this
    invocation ran (not resumed), ``elapsed_s`` the wall time it took."""
    groups: dict[str, list[S.RunRecord]] = defaultdict(list)
    for r in records:
        groups[f"{Path(r.map).stem}/{r.kind}"].append(r)
    walls = [r.wall_time_s for r in records if r.wall_time_s > 0]
    sim_s = sum(r.sim_time_s for r in records)
    return {
        "summary": _figures(records),
        "by_map_kind": {g: _figures(rs) for g, rs in sorted(groups.items())},
        "throughput": {
            "engine": engine, "workers": workers, "executed": len(executed),
            "resumed": len(records) - len(executed), "elapsed_s": round(elapsed_s, 2),
            "runs_per_minute": round(len(executed) / (elapsed_s / 60.0), 2)
            if executed and elapsed_s > 0 else None,
            "wall_s_median": round(statistics.median(walls), 2) if walls else None,
            "wall_s_p99": round(percentile(walls, 99.0), 2) if walls else None,
            "real_time_factor": round(sim_s / sum(walls), 1) if walls else None,
        },
        "failed": [f"{r.name}: {r.cls}: {r.reason}" for r in records if r.failed],
        "strict_failed": [f"{r.name}: {', '.join(r.strict_violations)}" for r in records
                          if r.strict_violations],
    }


TABLE = (("runs", "runs"), ("completed", "completed %"), ("unreachable", "unreachable %"),
         ("stuck", "stuck %"), ("time_limit", "time limit %"), ("violation", "violation %"),
         ("collision", "collision %"), ("exception", "exception %"))
FIGS = (("not_as_expected", "not as expected"), ("collisions", "collisions"),
        ("strict_runs", "strict-failing runs"), ("offroad_s", "off-road s"),
        ("opposing_unauthorised_s", "opposing unauth. s"),
        ("curvature_ratio_max", "max curvature ratio"),
        ("clearance_violation_runs", "clearance viol. runs"))


def table(doc: dict[str, Any]) -> str:
    """Markdown: per map and kind (and all), runs, outcome rates and the headline figures."""
    cols = [h for _, h in TABLE] + [h for _, h in FIGS]
    out = ["| map/kind | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 1)]

    def row(name: str, f: dict[str, Any]) -> str:
        cells = [str(f["runs"])] + [f"{100 * f['rates'][k]:.1f}" for k, _ in TABLE[1:]]
        cells += [f"{f[k]:g}" for k, _ in FIGS]
        return f"| {name} | " + " | ".join(cells) + " |"

    out += [row(g, f) for g, f in doc["by_map_kind"].items()]
    out.append(row("**all**", doc["summary"]))
    return "\n".join(out) + "\n"


def headline(doc: dict[str, Any]) -> str:
    s, t = doc["summary"], doc["throughput"]
    return (f"{s['runs']} runs, {s['sim_hours']:.2f} h simulated: {s['collisions']} collisions, "
            f"{s['road_violations']} road violations ({s['violations_per_hour']} per hour), "
            f"{s['stuck_runs']} stuck, {s['not_as_expected']} not as expected; strict: "
            f"{s['strict_runs']} runs failing ({s['strict_violations_per_hour']} per hour), "
            f"off-road {s['offroad_s']:g} s (max {s['offroad_max_m2']:g} m2), opposing lane "
            f"{s['opposing_unauthorised_s']:g} s unauthorised of {s['opposing_lane_s']:g} s, "
            f"max curvature ratio {s['curvature_ratio_max']:g}, "
            f"{s['clearance_violation_runs']} runs below the clearance margin; receding lane "
            f"changes: {s['receding']['applied']}/{s['receding']['ticks']} ticks applied, "
            f"{s['receding']['rejected']} rejected, {s['receding']['failed']} failed, driven vs "
            f"checked max {s['receding']['max_prediction_error_m']:g} m "
            f"({s['receding']['runs_over_0_3_m']} runs over 0.3 m); released plans meeting a "
            f"predicted mover: {s['mover_conflicts']} in {s['mover_conflict_runs']} runs\n"
            f"throughput: {t['runs_per_minute']} runs/min ({t['executed']} run, "
            f"{t['resumed']} resumed, {t['workers']} worker(s), {t['engine']}); wall per run "
            f"median {t['wall_s_median']} s, p99 {t['wall_s_p99']} s; real-time factor "
            f"{t['real_time_factor']}")


def versions() -> dict[str, Any]:
    """The machine and library versions (the harness's, and Ray's)."""
    from importlib import metadata

    env = environment()
    try:
        env["libraries"]["ray"] = metadata.version("ray")
    except metadata.PackageNotFoundError:
        env["libraries"]["ray"] = "not installed"
    return env


def _parallel_engine(engine: str) -> str:
    """``engine``, or for ``auto`` the one a 2-worker sweep uses: Ray when installed, else
    processes."""
    if engine != "auto":
        return engine
    try:
        import ray  # noqa: F401
    except ImportError:
        return "processes"
    return "ray"


def run_campaign(n: int, seed: int, out: Path, workers: int, engine: str,
                 maps: Sequence[str] | None, kinds: Sequence[str] | None,
                 log: Any = None) -> tuple[dict[str, Any], list[S.RunRecord], str]:
    """Generate and run the campaign's scenarios into ``out``; the document, every record and
    the engine used."""
    jobs = S.generated_jobs(out, n, seed, maps, kinds)
    executed: list[S.RunRecord] = []

    def on_record(rec: S.RunRecord, k: int, total: int) -> None:
        executed.append(rec)
        if log is not None:
            strict = f" strict: {','.join(rec.strict_violations)}" \
                if rec.strict_violations else ""
            log(f"[{k}/{total}] {rec.name}: {rec.cls} ({rec.wall_time_s:.0f} s)"
                f"{'' if not rec.failed else ' FAIL: ' + rec.reason}{strict}")

    t0 = time.perf_counter()
    records, used = S.execute(jobs, out, workers=workers, on_record=on_record, engine=engine)
    elapsed = time.perf_counter() - t0
    return campaign_report(records, executed, elapsed, used, workers), records, used


def scaling(n: int, seed: int, maps: Sequence[str] | None, kinds: Sequence[str] | None,
            engine: str, log: Any = None) -> dict[str, Any]:
    """The same ``n`` runs with 1 and with 2 workers (fresh folders, the engine a 2-worker
    campaign uses for both): runs per minute each and the ratio."""
    eng = _parallel_engine(engine)
    out: dict[str, Any] = {"n": n, "seed": seed, "engine": eng}
    for w in (1, 2):
        tmp = Path(tempfile.mkdtemp(prefix=f"campaign-scaling-{w}-"))
        try:
            doc, _, _ = run_campaign(n, seed, tmp, w, eng, maps, kinds, log)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        t = doc["throughput"]
        out[f"workers_{w}"] = {"elapsed_s": t["elapsed_s"],
                               "runs_per_minute": t["runs_per_minute"],
                               "wall_s_median": t["wall_s_median"]}
    r1, r2 = out["workers_1"]["runs_per_minute"], out["workers_2"]["runs_per_minute"]
    out["ratio"] = round(r2 / r1, 2) if r1 and r2 else None
    return out


def _names(value: str, known: Sequence[str], what: str) -> list[str] | None:
    names = [x for x in value.split(",") if x]
    bad = [x for x in names if x not in known]
    if bad:
        raise ValueError(f"unknown {what} {bad} (known: {', '.join(known)})")
    return names or None


def main(argv: list[str] | None = None) -> int:
    from ssti_plan.sim.generate import KINDS
    from ssti_plan.sim.maps import MAPS

    p = argparse.ArgumentParser(prog="python -m benchmarks campaign", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=1000, help="generated scenarios (default 1000)")
    p.add_argument("--seed", type=int, default=1, help="first seed (default 1)")
    p.add_argument("--workers", type=int, default=1, choices=(1, 2),
                   help="parallel runs (Ray when installed, else processes); default 1")
    p.add_argument("--engine", default="auto", choices=("auto", "ray", "processes", "inline"))
    p.add_argument("--maps", default="", help="comma-separated generator maps (default all)")
    p.add_argument("--kinds", default="", help="comma-separated kinds (default all)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="the campaign folder")
    p.add_argument("--fresh", action="store_true",
                   help="forget the runs of an earlier campaign in --out (run everything)")
    p.add_argument("--scaling", action="store_true",
                   help="also run --scaling-n runs with 1 then 2 workers: runs/min and ratio")
    p.add_argument("--scaling-n", type=int, default=4, help="the scaling batch (default 4)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    args = p.parse_args(argv)

    def log(m: str) -> None:
        print(m, file=sys.stderr, flush=True)

    if args.n < 1 or args.scaling_n < 1:
        log("campaign: --n and --scaling-n must be >= 1")
        return 2
    try:
        maps = _names(args.maps, list(MAPS), "map(s)")
        kinds = _names(args.kinds, KINDS, "kind(s)")
    except ValueError as exc:
        log(f"campaign: {exc}")
        return 2
    out = Path(args.out)
    if args.fresh and (out / "runs").is_dir():
        shutil.rmtree(out / "runs")
    doc, records, engine = run_campaign(args.n, args.seed, out, args.workers, args.engine,
                                        maps, kinds, log)
    S.write_report(records, out, engine)
    doc = {"n": args.n, "seed": args.seed, **doc, "versions": versions()}
    if args.scaling:
        doc["scaling"] = scaling(args.scaling_n, args.seed, maps, kinds, args.engine, log)
    md = table(doc)
    (out / "latest.json").write_text(json.dumps(doc, indent=2), encoding="utf-8")
    (out / "latest.md").write_text(md + "\n" + headline(doc) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(md)
        print(headline(doc))
        if "scaling" in doc:
            sc = doc["scaling"]
            print(f"scaling ({sc['n']} runs, {sc['engine']}): 1 worker "
                  f"{sc['workers_1']['runs_per_minute']} runs/min, 2 workers "
                  f"{sc['workers_2']['runs_per_minute']} runs/min, ratio {sc['ratio']}")
        lib = doc["versions"]
        print(f"versions: python {lib['python']}, " + ", ".join(
            f"{k} {v}" for k, v in lib["libraries"].items()) + f"; {lib['cpu']} x"
            f"{lib['cpu_count']}")
    bad = any(r.failed or r.strict_violations for r in records)
    return 1 if bad else 0
