"""``ssti-plan bench [NAME ...] [--quick] [--json]``: the benchmark suite."""

from __future__ import annotations

import argparse
import json

from ssti_plan.cli.errors import CliError

NAME = "bench"
HELP = "run the benchmark suite (medians, p99, ratios to baselines; JSON + Markdown)"


def register(p: argparse.ArgumentParser) -> None:
    from benchmarks.cli import add_arguments

    add_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from benchmarks import harness
    from benchmarks.cli import run_args

    if args.list and args.json:  # one JSON document, as --json promises
        print(json.dumps([{"name": case.name, "module": mod, "description": case.description}
                          for mod, case, _ in harness.select(harness.discover(), (),
                                                             args.quick)]))
        return 0
    if not args.list:
        try:  # unknown names: exit 2 before anything runs (and a JSON error document)
            harness.select(harness.discover(), args.names, args.quick)
        except KeyError as exc:
            raise CliError(str(exc.args[0] if exc.args else exc), field="NAME") from None
    return run_args(args)
