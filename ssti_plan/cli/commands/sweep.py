"""``ssti-plan sweep``: many closed-loop runs of generated (or listed) scenarios, on Ray when
installed (``pip install ".[distributed]"``), else a local process pool; resumable; a report
with the outcome of every run (docs/scenarios.md, "Sweeps")."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ssti_plan.cli import EXIT_NOT_COMPLETED, EXIT_OK, progress
from ssti_plan.cli.checks import output_dir, writing
from ssti_plan.cli.errors import CliError

NAME = "sweep"
HELP = "run N generated scenarios (or listed files) in closed loop on Ray; classify and report"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="scenario files to run instead of generated ones")
    p.add_argument("--n", type=int, default=20, help="generated scenarios (default 20)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--maps", default="", help="comma-separated generator maps (default: all "
                   "available)")
    p.add_argument("--kinds", default="", help="comma-separated scenario kinds (default: all)")
    p.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    p.add_argument("--address", default=None, help="an existing Ray cluster's address")
    p.add_argument("--engine", choices=("auto", "ray", "processes", "inline"), default="auto",
                   help="where runs execute (default: Ray when installed)")
    p.add_argument("--out", default="sweep", help="output folder (default sweep/); a second "
                   "sweep into it runs only what is not finished")
    p.add_argument("--json", action="store_true", help="print the summary document on stdout")
    progress.add_flags(p)
    p.add_argument("--list-kinds", action="store_true", help="list the maps and kinds and exit")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ssti_plan.sim import generate
    from ssti_plan.sim.maps import MAPS, map_source
    from ssti_plan.sim.sweep import execute, generated_jobs, listed_jobs, write_report

    if args.list_kinds:
        doc = {"maps": {m: map_source(s) is not None
                        for m, s in MAPS.items()}, "kinds": list(generate.KINDS)}
        print(json.dumps(doc) if args.json else
              "maps: " + ", ".join(f"{m}{'' if ok else ' (absent)'}"
                                   for m, ok in doc["maps"].items())
              + "\nkinds: " + ", ".join(doc["kinds"]))
        return EXIT_OK
    if args.n < 1 or args.workers < 1:
        raise CliError("--n and --workers must be >= 1", type="bad_value",
                       field="--n" if args.n < 1 else "--workers")
    maps = [m for m in args.maps.split(",") if m] or None
    kinds = [k for k in args.kinds.split(",") if k] or None
    for m in maps or ():
        if m not in MAPS:
            raise CliError(f"unknown map {m!r}; known: {', '.join(MAPS)}",
                           type="bad_value", field="--maps")
    for k in kinds or ():
        if k not in generate.KINDS:
            raise CliError(f"unknown kind {k!r}; known: {', '.join(generate.KINDS)}",
                           type="bad_value", field="--kinds")
    out = output_dir(args.out, "--out")
    with writing(out, "--out", folder=True):
        out.mkdir(parents=True, exist_ok=True)
        if args.scenarios:
            jobs = listed_jobs(args.scenarios)
        else:
            try:
                jobs = generated_jobs(out, args.n, args.seed, maps, kinds)
            except generate.GenerateError as exc:
                raise CliError(str(exc), type="bad_value", field="--maps") from None
    show = progress.wanted(args)
    if show:
        print(f"ssti-plan sweep: {len(jobs)} runs into {out}/ ...", file=sys.stderr)
    with progress.bar(show, len(jobs), "sweep", unit="run") as b:

        def on_record(rec, k: int, total: int) -> None:
            if show:
                mark = "ok" if not rec.failed else f"FAIL {rec.cls}: {rec.reason}"
                b.write(f"[{k}/{total}] {rec.name}: {rec.cls} ({rec.wall_time_s:.0f} s) {mark}",
                        file=sys.stderr)
            b.set_postfix_str(f"last {rec.name}: {rec.cls}", refresh=False)
            b.update(k - b.n)

        records, engine = execute(jobs, out, workers=args.workers, address=args.address,
                                  on_record=on_record, engine=args.engine)
        b.update(len(records) - b.n)  # the runs resumed from runs/ (no on_record for them)
    with writing(out, "--out", folder=True):
        doc = write_report(records, out, engine)
    for r in doc["records"]:
        r["scenario"] = str(Path(r["scenario"]))
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print((out / "report.md").read_text(encoding="utf-8"))
        print(f"outputs in {out}/: report.md summary.json sweep.png runs/ scenarios/"
              f"{' failing/' if doc['summary']['failed'] else ''}")
    return EXIT_OK if not doc["summary"]["failed"] else EXIT_NOT_COMPLETED
