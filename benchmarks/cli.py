"""Command line of the benchmark suite (shared by ``python -m benchmarks`` and ``ssti-plan bench``)."""

from __future__ import annotations

import argparse
import json
import sys

from benchmarks import harness
from ssti_plan.cli import progress


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", help="benchmark or module names (default: all)")
    p.add_argument("--quick", action="store_true", help="smoke mode: few repeats, no warm-up")
    p.add_argument("--json", action="store_true", help="print the JSON report on stdout")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    progress.add_flags(p)


def run_args(args: argparse.Namespace) -> int:
    if args.list:
        for mod_name, case, _ in harness.select(harness.discover(), (), args.quick):
            print(f"{case.name}\t{mod_name}\t{case.description}")
        return 0
    show = progress.wanted(args)
    try:
        with progress.bar(show, None, "bench", unit="case") as b:

            def on_case(done: int, total: int, name: str) -> None:
                b.total = total
                b.set_postfix_str(name, refresh=False)
                b.update(done - b.n)

            # the per-case lines go above the bar (and, without progress, to stderr as before)
            report = harness.run(args.names, quick=args.quick, on_case=on_case,
                                 log=lambda s: b.write(s, file=sys.stderr))
    except KeyError as exc:
        print(f"ssti-plan bench: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(harness.markdown(report), end="")
        print(f"(written to {harness.RESULTS_DIR}/latest.json and latest.md)")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    add_arguments(p)
    return run_args(p.parse_args(argv))
