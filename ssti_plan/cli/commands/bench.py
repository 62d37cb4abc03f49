"""``ssti-plan bench [NAME ...] [--quick] [--json]``: the benchmark suite."""

from __future__ import annotations

import argparse

NAME = "bench"
HELP = "run the benchmark suite (medians, p99, ratios to baselines; JSON + Markdown)"


def register(p: argparse.ArgumentParser) -> None:
    from benchmarks.cli import add_arguments

    add_arguments(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from benchmarks.cli import run_args

    return run_args(args)
