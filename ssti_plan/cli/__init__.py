"""The ``ssti-plan`` command line.

Each sub-command is a module in :mod:`ssti_plan.cli.commands` defining::

    NAME = "map"                 # the sub-command word
    HELP = "one line of help"
    def register(parser: argparse.ArgumentParser) -> None: ...   # adds its arguments
                                                                  # and sets defaults(func=...)

``func(args) -> int`` returns the exit code. Exit codes (documented in docs/cli.md):
0 success, 1 unexpected internal error, 2 bad input (parse error, bad arguments),
3 no route, 4 infeasible maneuver / no turnaround, 5 mission not completed / expectations unmet.

With ``--json`` a command prints exactly one JSON document on stdout; logs and progress go
to stderr.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_NO_ROUTE = 3
EXIT_INFEASIBLE = 4
EXIT_NOT_COMPLETED = 5


def build_parser() -> argparse.ArgumentParser:
    from ssti_plan.cli import commands

    parser = argparse.ArgumentParser(
        prog="ssti-plan",
        description="Urban motion planner after SwRI's SSTI system (RNDF/MDF maps).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    mods = [
        importlib.import_module(f"ssti_plan.cli.commands.{info.name}")
        for info in pkgutil.iter_modules(commands.__path__)
        if not info.name.startswith("_")
    ]
    for mod in sorted(mods, key=lambda m: m.NAME):
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.register(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
