"""Scenario sweeps (issue 16): run many generated (or listed) scenarios, classify each run,
and summarise; ``ssti-plan sweep`` is the command line (ssti_plan/cli/commands/sweep.py).

One run = one scenario file; :func:`run_scenario` simulates it and returns a :class:`RunRecord`
(seed, map, kind, expected and actual outcome, the class, the reason, headline figures, the
scenario path). Classes, first match wins:

- ``exception``: the simulator raised (the exception type and message are the reason);
- ``collision``: a collision was counted;
- ``violation``: the footprint left the drivable region (road-edge violations);
- ``stuck``: the run did not complete and the car moved less than ``stuck_move_m`` during
  some ``stuck_s`` window (a wait without a way out);
- ``time_limit``: the run hit its time limit while making progress;
- ``unreachable``: the planner reported the goal unreachable (``as_expected`` says whether the
  independent reachability answer agrees);
- ``completed``.

Separately, each record carries the strict metrics' headline figures (``strict``: the run's
``metrics`` block, ssti_plan/sim/metrics/, reduced to :data:`STRICT_FIGURES`) and the names
of the strict checks it fails (``strict_violations``, :data:`STRICT_CHECKS`: any time, area or
count above zero). They do not change the class, ``as_expected`` or ``failed``: the in-loop
checks above still classify; the summary and the report count both.

Runs execute on Ray when it is installed (a local Ray by default, ``address`` for an existing
cluster; one task per run, results streamed back as they finish), else on a local process
pool (``concurrent.futures``), or in this process for one worker. A sweep is resumable: each
finished run is saved as ``runs/<name>.json`` under the output folder and not run again.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import time
import traceback
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

CLASSES = ("completed", "unreachable", "stuck", "time_limit", "violation", "collision",
           "exception")
FAILING = frozenset({"stuck", "time_limit", "violation", "collision", "exception"})
QUIET_EVENTS = frozenset({"end", "gear", "acc.engaged", "acc.released"})
"""Events a stuck run's reason does not name as its last (the controller's, the end)."""


STRICT_FIGURES: dict[str, tuple[str, str, str]] = {
    # name: (metrics group, key, how runs aggregate: sum / max)
    "curvature_ratio": ("curvature", "max_ratio", "max"),
    "curvature_over_s": ("curvature", "time_over_s", "sum"),
    "steer_saturated_s": ("curvature", "steer_saturated_s", "sum"),
    "offroad_s": ("road", "time_outside_s", "sum"),
    "offroad_max_m2": ("road", "max_outside_area_m2", "max"),
    "opposing_unauthorised_s": ("road", "opposing_unauthorised_s", "sum"),
    "no_lane_s": ("road", "no_lane_s", "sum"),
    "below_margin_s": ("clearance", "time_below_margin_s", "sum"),
    "margin_violations": ("clearance", "margin_violations", "sum"),
    "gear_changes_moving": ("physics", "gear_changes_moving", "sum"),
    "accel_over_limit_samples": ("physics", "accel_over_limit_samples", "sum"),
    "speed_over_limit_samples": ("physics", "speed_over_limit_samples", "sum"),
}
"""The strict metrics a sweep record keeps (``RunRecord.strict``) and how the summary and the
report aggregate them over runs."""
STRICT_CHECKS: dict[str, str] = {
    # check: the figure above zero that fails it
    "curvature": "curvature_over_s",
    "off_road": "offroad_s",
    "opposing_lane": "opposing_unauthorised_s",
    "no_lane": "no_lane_s",
    "clearance": "below_margin_s",
    "gear_change_moving": "gear_changes_moving",
    "accel_limits": "accel_over_limit_samples",
    "speed_limits": "speed_over_limit_samples",
}
"""The strict checks (``RunRecord.strict_violations``): a run fails one when its figure is
above zero (the metrics have no margins: their own tolerances are in sim/metrics/results.py)."""


def strict_of(metrics: dict[str, Any]) -> tuple[dict[str, float], list[str]]:
    """The strict figures of a run's ``metrics`` block (run.json's) and the checks it fails
    (empty for a run without metrics: an exception)."""
    figs: dict[str, float] = {}
    for name, (group, key, _) in STRICT_FIGURES.items():
        v = metrics.get(group, {}).get(key)
        if v is not None:
            figs[name] = v
    return figs, [c for c, f in STRICT_CHECKS.items() if figs.get(f, 0) > 0]


@dataclass(frozen=True)
class SweepParams:
    """``stuck_s`` / ``stuck_move_m``: a run that does not complete and moves less than
    ``stuck_move_m`` [m] in some ``stuck_s`` [s] window is stuck."""

    stuck_s: float = 45.0
    stuck_move_m: float = 1.0


@dataclass
class RunRecord:
    """One run of a sweep (JSON-ready)."""

    name: str
    seed: int | None
    map: str
    kind: str
    expect: str
    outcome: str
    cls: str
    as_expected: bool
    reason: str
    scenario: str
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    collisions: int = 0
    road_violations: int = 0
    safety_interventions: int = 0
    receding: dict[str, Any] = field(default_factory=dict)  # run.json's receding counts
    mover_conflicts: int = 0  # released plans meeting a predicted mover (verify.py, reported)
    min_clearance_m: float | None = None
    checkpoints: int = 0
    longest_still_s: float = 0.0
    metrics: dict[str, Any] = field(default_factory=dict)
    strict: dict[str, float] = field(default_factory=dict)
    strict_violations: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.metrics and not self.strict:  # a new record, or one saved before these fields
            self.strict, self.strict_violations = strict_of(self.metrics)

    @property
    def failed(self) -> bool:
        """Failed by its class or its expectation (the strict checks are counted apart)."""
        return self.cls in FAILING or not self.as_expected


def longest_still_s(trace: np.ndarray, move_m: float) -> float:
    """The longest time window [s] in which the car (trace rows t, x, y, ...) stayed within
    ``move_m`` [m] of where the window began."""
    if len(trace) < 2:
        return 0.0
    t, x, y = trace[:, 0], trace[:, 1], trace[:, 2]
    best, i = 0.0, 0
    for j in range(1, len(t)):
        if math.hypot(x[j] - x[i], y[j] - y[i]) > move_m:
            best = max(best, t[j - 1] - t[i])
            i = j
    return float(max(best, t[-1] - t[i]))


def classify(res: Any, expect: str, params: SweepParams) -> tuple[str, bool, str, float]:
    """(class, as expected, reason, longest still window [s]) of a finished run."""
    still = longest_still_s(np.asarray(res.trace), params.stuck_move_m)
    if res.collisions:
        return "collision", False, f"{res.collisions} collision(s)", still
    if res.road_violations:
        where = next((f"{e.where} {e.detail}" for e in res.events
                      if e.kind == "road_violation"), "")
        return "violation", False, f"{res.road_violations} road violation(s): {where}", still
    if res.outcome == "unreachable":
        ok = expect == "unreachable"
        why = (res.unreachable or {}).get("reason", "")
        return "unreachable", ok, ("" if ok else f"reported unreachable ({why}), but the "
                                   "reference finds a way"), still
    if not res.completed:
        if still >= params.stuck_s:
            last = next((f"{e.kind} {e.detail}" for e in reversed(res.events)
                         if e.kind not in QUIET_EVENTS), "")
            return "stuck", False, f"no progress for {still:.0f} s (last: {last})", still
        return "time_limit", False, f"hit the time limit ({res.sim_time_s:.0f} s)", still
    ok = expect == "completed"
    return "completed", ok, "" if ok else "completed, but the reference says unreachable", still


def run_scenario(path: str, meta: dict[str, Any], params: SweepParams | None = None
                 ) -> RunRecord:
    """Simulate the scenario file at ``path``; ``meta`` holds seed, map, kind and expect."""
    from ssti_plan.config import load_config
    from ssti_plan.sim.scenario import load_scenario
    from ssti_plan.sim.simulator import Simulation

    params = params or SweepParams()
    base = dict(name=meta.get("name", Path(path).stem), seed=meta.get("seed"),
                map=meta.get("map", ""), kind=meta.get("kind", "listed"),
                expect=meta.get("expect", "completed"), scenario=str(path))
    t0 = time.perf_counter()
    try:
        sc, folder = load_scenario(path)
        cfg = load_config(None, dict(sc.config) or None).config
        res = Simulation(sc, cfg, folder).run()
    except Exception as exc:  # the sweep goes on; the record says what broke
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        return RunRecord(**base, outcome="exception", cls="exception", as_expected=False,
                         reason=f"{type(exc).__name__}: {exc} ({Path(frame.filename).name}:"
                                f"{frame.lineno})", wall_time_s=time.perf_counter() - t0)
    cls, ok, why, still = classify(res, base["expect"], params)
    metrics = res.metrics.to_json() if getattr(res, "metrics", None) is not None else {}
    return RunRecord(**base, outcome=res.outcome, cls=cls, as_expected=ok, reason=why,
                     sim_time_s=round(res.sim_time_s, 2),
                     wall_time_s=round(time.perf_counter() - t0, 2),
                     collisions=res.collisions, road_violations=res.road_violations,
                     safety_interventions=getattr(res, "safety_interventions", 0),
                     receding=dict(getattr(res, "receding", None) or {}),
                     mover_conflicts=int((getattr(res, "plans", None) or {}).get(
                         "mover_conflicts", 0)),
                     min_clearance_m=None if not math.isfinite(res.min_clearance_m)
                     else round(res.min_clearance_m, 3),
                     checkpoints=len(res.checkpoints_reached), longest_still_s=round(still, 1),
                     metrics=metrics)


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Job:
    """A run to do: the scenario file and its metadata."""

    path: str
    meta: dict[str, Any]

    @property
    def name(self) -> str:
        return str(self.meta.get("name", Path(self.path).stem))


def generated_jobs(out_dir: Path, n: int, seed: int, maps: Sequence[str] | None,
                   kinds: Sequence[str] | None) -> list[Job]:
    """Generate seeds ``seed .. seed + n - 1`` and write their scenario files (a scenario that
    already exists is not regenerated: the same seed gives the same file)."""
    from ssti_plan.sim.generate import generate

    folder = out_dir / "scenarios"
    folder.mkdir(parents=True, exist_ok=True)
    jobs = []
    for s in range(seed, seed + n):
        g = generate(s, maps, kinds)
        p = folder / f"{g.name}.yaml"
        if not p.exists():
            p.write_text(yaml.safe_dump(g.doc, sort_keys=False), encoding="utf-8")
        jobs.append(Job(str(p), {"name": g.name, "seed": s, "map": g.map, "kind": g.kind,
                                 "expect": g.expect}))
    return jobs


def listed_jobs(paths: Iterable[str]) -> list[Job]:
    """Scenario files given by the user (expected to complete unless they say otherwise)."""
    from ssti_plan.sim.scenario import load_scenario

    jobs = []
    for p in paths:
        sc, _ = load_scenario(p)
        expect = "completed"
        if sc.expect is not None and sc.expect.outcome is not None:
            expect = sc.expect.outcome
        jobs.append(Job(str(p), {"name": sc.name, "seed": sc.seed, "map": sc.map,
                                 "kind": "listed", "expect": expect}))
    return jobs


def _run_job(job: Job, params: SweepParams) -> RunRecord:
    return run_scenario(job.path, job.meta, params)


def execute(jobs: Sequence[Job], out_dir: Path, workers: int = 1, address: str | None = None,
            params: SweepParams | None = None,
            on_record: Callable[[RunRecord, int, int], None] | None = None,
            engine: str = "auto") -> tuple[list[RunRecord], str]:
    """Run the jobs not finished before (``runs/<name>.json``), save each record as it comes
    back, and return every job's record in job order, and the engine used (``ray``,
    ``processes``, ``inline``). ``engine``: ``auto`` (Ray when installed and more than one
    worker or an address is asked for; else processes for more than one worker; else
    inline), or one of the three."""
    params = params or SweepParams()
    runs = out_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    done: dict[str, RunRecord] = {}
    for j in jobs:
        f = runs / f"{j.name}.json"
        if f.exists():
            try:
                done[j.name] = RunRecord(**json.loads(f.read_text(encoding="utf-8")))
            except (ValueError, TypeError):
                pass  # a torn or old record: run it again
    todo = [j for j in jobs if j.name not in done]
    total, count = len(jobs), len(done)

    def save(rec: RunRecord) -> None:
        nonlocal count
        tmp = runs / f".{rec.name}.json.tmp"
        tmp.write_text(json.dumps(asdict(rec)), encoding="utf-8")
        os.replace(tmp, runs / f"{rec.name}.json")  # atomic: a resumed sweep never sees half
        done[rec.name] = rec
        count += 1
        if on_record is not None:
            on_record(rec, count, total)

    if engine == "auto":
        try:
            import ray  # noqa: F401
            has_ray = True
        except ImportError:
            has_ray = False
        engine = ("ray" if has_ray and (workers > 1 or address) else
                  "processes" if workers > 1 else "inline")
    if engine == "ray" and todo:
        import ray

        ray.init(address=address, num_cpus=None if address else workers,
                 include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
        try:
            task = ray.remote(_run_job)
            pending = [task.remote(j, params) for j in todo]
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for r in ready:
                    save(ray.get(r))
        finally:
            ray.shutdown()
    elif engine == "processes" and todo:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=workers,
                                 mp_context=mp.get_context("spawn")) as pool:
            futs = [pool.submit(_run_job, j, params) for j in todo]
            for fut in as_completed(futs):
                save(fut.result())
    else:
        for j in todo:
            save(_run_job(j, params))
    return [done[j.name] for j in jobs], engine


# ---------------------------------------------------------------------------------------------
def _group(r: RunRecord) -> str:
    return f"{Path(r.map).stem}/{r.kind}"


def strict_summary(records: Sequence[RunRecord]) -> dict[str, Any]:
    """The strict metrics over ``records``: per check the runs failing it, how many runs fail
    any, the failing (run, check) pairs per hour of simulated driving, and each figure's sum or
    max over the runs (STRICT_FIGURES)."""
    sims = sum(r.sim_time_s for r in records)
    checks = Counter(c for r in records for c in r.strict_violations)
    figs: dict[str, float | int] = {}
    for name, (_, _, how) in STRICT_FIGURES.items():
        vals = [r.strict[name] for r in records if name in r.strict]
        agg = (max(vals) if how == "max" else sum(vals)) if vals else 0
        figs[name] = agg if isinstance(agg, int) else round(float(agg), 4)
    n_viol = sum(checks.values())
    return {
        "runs_with_violations": sum(bool(r.strict_violations) for r in records),
        "checks": {c: checks.get(c, 0) for c in STRICT_CHECKS},
        "violations_per_hour": round(n_viol / (sims / 3600.0), 3) if sims > 0 else None,
        "figures": figs,
    }


def receding_summary(records: Sequence[RunRecord]) -> dict[str, Any]:
    """The receding lane-change ticks over ``records``: ticks, applied, rejected, failed,
    the largest driven-vs-checked distance and the runs where it exceeds 0.3 m."""
    rec = [r.receding for r in records if r.receding]
    keys = ("ticks", "applied", "rejected", "failed", "not_applied")
    out: dict[str, Any] = {k: sum(int(d.get(k, 0)) for d in rec) for k in keys}
    errs = [float(d.get("max_prediction_error_m", 0.0)) for d in rec if d.get("ticks")]
    out["max_prediction_error_m"] = round(max(errs), 4) if errs else 0.0
    out["runs_over_0_3_m"] = sum(e > 0.3 for e in errs)
    out["runs_with_ticks"] = len(errs)
    return out


def summary(records: Sequence[RunRecord]) -> dict[str, Any]:
    """Counts per class, per map and kind; failures; figures; the strict metrics (overall and
    per map/kind)."""
    by = Counter(r.cls for r in records)
    walls = [r.wall_time_s for r in records if r.wall_time_s > 0]
    sims = sum(r.sim_time_s for r in records)
    groups: dict[str, list[RunRecord]] = defaultdict(list)
    for r in records:
        groups[_group(r)].append(r)
    return {
        "runs": len(records),
        "classes": {c: by.get(c, 0) for c in CLASSES},
        "as_expected": sum(r.as_expected for r in records),
        "failed": [f"{r.name}: {r.cls}: {r.reason}" for r in records if r.failed],
        "collisions": sum(r.collisions for r in records),
        "road_violations": sum(r.road_violations for r in records),
        "safety_interventions": sum(r.safety_interventions for r in records),
        "receding": receding_summary(records),
        "mover_conflicts": sum(r.mover_conflicts for r in records),
        "violations_per_hour": round(sum(r.road_violations + r.collisions for r in records)
                                     / (sims / 3600.0), 3) if sims > 0 else None,
        "sim_hours": round(sims / 3600.0, 3),
        "wall_s_median": round(statistics.median(walls), 2) if walls else None,
        "real_time_factor": round(sims / sum(walls), 1) if walls and sum(walls) > 0 else None,
        "strict": strict_summary(records),
        "strict_failed": [f"{r.name}: {', '.join(r.strict_violations)}" for r in records
                          if r.strict_violations],
        "by_map_kind": {g: {"runs": len(rs),
                            "classes": {c: n for c, n in Counter(r.cls for r in rs).items()},
                            "strict": strict_summary(rs)}
                        for g, rs in sorted(groups.items())},
    }


STRICT_COLUMNS = ("curvature_ratio", "offroad_s", "offroad_max_m2", "opposing_unauthorised_s",
                  "below_margin_s", "gear_changes_moving", "accel_over_limit_samples")
"""The strict figures in the report's second table (max or sum per map and kind)."""


def table(records: Sequence[RunRecord]) -> str:
    """Markdown: runs per map and kind by class; then per map and kind the runs failing a
    strict check and the strict figures (sums, max)."""
    cells: dict[tuple[str, str], Counter] = defaultdict(Counter)
    groups: dict[tuple[str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        cells[(Path(r.map).stem, r.kind)][r.cls] += 1
        cells[(Path(r.map).stem, r.kind)]["wrong"] += not r.as_expected
        groups[(Path(r.map).stem, r.kind)].append(r)
    head = "| map | kind | runs | " + " | ".join(CLASSES) + " | not as expected |\n"
    head += "|" + "---|" * (len(CLASSES) + 4) + "\n"
    rows = []
    for (m, k), c in sorted(cells.items()):
        n = sum(c[x] for x in CLASSES)
        rows.append(f"| {m} | {k} | {n} | " + " | ".join(str(c[x]) for x in CLASSES)
                    + f" | {c['wrong']} |")
    strict_head = ("| map | kind | runs | strict-failing runs | "
                   + " | ".join(f"{STRICT_FIGURES[f][2]} {f}" for f in STRICT_COLUMNS)
                   + " |\n" + "|" + "---|" * (len(STRICT_COLUMNS) + 4) + "\n")
    strict_rows = []
    for (m, k), rs in sorted(groups.items()):
        st = strict_summary(rs)
        strict_rows.append(f"| {m} | {k} | {len(rs)} | {st['runs_with_violations']} | "
                           + " | ".join(f"{st['figures'][f]:g}" for f in STRICT_COLUMNS)
                           + " |")
    return (head + "\n".join(rows) + "\n\nStrict metrics (reported apart from the class):\n\n"
            + strict_head + "\n".join(strict_rows) + "\n")


def write_report(records: Sequence[RunRecord], out_dir: Path, engine: str,
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """report.md, summary.json, sweep.png and the failing runs' scenario files under
    ``failing/``; returns the summary document."""
    import shutil

    doc = {"summary": summary(records), "engine": engine, **(extra or {}),
           "records": [asdict(r) for r in records]}
    fail_dir = out_dir / "failing"
    if fail_dir.exists():
        shutil.rmtree(fail_dir)
    failing = [r for r in records if r.failed]
    if failing:
        fail_dir.mkdir(parents=True)
        for r in failing:
            if Path(r.scenario).is_file():
                shutil.copy(r.scenario, fail_dir / Path(r.scenario).name)
    (out_dir / "summary.json").write_text(json.dumps(doc, indent=2), encoding="utf-8")
    md = ["# Sweep report", "", table(records), "",
          "```", json.dumps(doc["summary"], indent=2), "```", ""]
    if failing:
        md += ["## Failing runs (scenario files in failing/: `ssti-plan run failing/FILE`)",
               ""] + [f"- `{Path(r.scenario).name}`: {r.cls}: {r.reason}" for r in failing]
    strict = [r for r in records if r.strict_violations]
    if strict:
        md += ["", "## Runs failing a strict check (`ssti-plan run SCENARIO`)", ""] + [
            f"- `{r.scenario}`: {r.cls}; " + ", ".join(
                f"{c} ({STRICT_CHECKS[c]} {r.strict[STRICT_CHECKS[c]]:g})"
                for c in r.strict_violations) for r in strict]
    (out_dir / "report.md").write_text("\n".join(md) + "\n", encoding="utf-8")
    _plot(records, out_dir / "sweep.png")
    return doc


def _plot(records: Sequence[RunRecord], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(15, 4.2))
    counts = Counter(r.cls for r in records)
    colors = {"completed": "tab:green", "unreachable": "tab:blue"}
    axs[0].bar(list(CLASSES), [counts.get(c, 0) for c in CLASSES],
               color=[colors.get(c, "tab:red") for c in CLASSES])
    axs[0].set_title(f"outcomes of {len(records)} runs")
    axs[0].tick_params(axis="x", rotation=35)
    clear = [r.min_clearance_m for r in records if r.min_clearance_m is not None]
    axs[1].hist(clear, bins=30, color="tab:gray")
    axs[1].set_title("minimum clearance to obstacles [m]")
    rtf = [r.sim_time_s / r.wall_time_s for r in records if r.wall_time_s > 0]
    axs[2].hist(rtf, bins=30, color="tab:purple")
    axs[2].set_title("real-time factor (sim s / wall s)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
