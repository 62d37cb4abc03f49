"""The ``ssti-plan`` command line.

Each sub-command is a module in :mod:`ssti_plan.cli.commands` defining::

    NAME = "map"                 # the sub-command word
    HELP = "one line of help"
    def register(parser: argparse.ArgumentParser) -> None: ...   # adds its arguments
                                                                  # and sets defaults(func=...)

``func(args) -> int`` returns the exit code, or raises
:class:`~ssti_plan.cli.errors.CliError` (or a typed project error: ParseError, ConfigError,
NoRoute, ...). Exit codes (documented in docs/cli.md): 0 success, 1 unexpected internal error,
2 bad input (parse error, bad arguments), 3 no route, 4 infeasible maneuver / no turnaround,
5 mission not completed / expectations unmet, 130 interrupted.

With ``--json`` a command prints exactly one JSON document on stdout, on error too
(``{"error": {"code", "type", "message", "field"/"file"/"line"}}``); logs, progress and the
human error message go to stderr. No input makes a traceback: an unexpected exception is exit 1
with a "please report" line (``SSTI_PLAN_DEBUG=1`` adds the traceback).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import os
import pkgutil
import re
import sys
import traceback
from typing import NoReturn

from ssti_plan import __version__
from ssti_plan.cli.errors import (
    EXIT_BAD_INPUT,
    EXIT_INFEASIBLE,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_NO_ROUTE,
    EXIT_NOT_COMPLETED,
    EXIT_OK,
    CliError,
    as_cli_error,
    internal_error,
)

__all__ = ["EXIT_BAD_INPUT", "EXIT_INFEASIBLE", "EXIT_INTERNAL", "EXIT_INTERRUPTED",
           "EXIT_NOT_COMPLETED", "EXIT_NO_ROUTE", "EXIT_OK", "CliError", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """argparse that raises a usage :class:`CliError` instead of exiting (sub-parsers are of
    the same class), so ``main`` reports it like every other error."""

    def error(self, message: str) -> NoReturn:
        m = re.match(r"argument ([^:]+): ", message)
        field = None
        if m:
            names = m.group(1).split("/")
            field = next((n for n in names if n.startswith("--")), names[0])
        err = CliError(message, type="usage", field=field, usage=self.format_usage())
        err.prog = self.prog
        raise err

    def _formatted(self, fmt):
        """``fmt()`` with the aliased required options marked required (as during parsing they
        are not: see :meth:`parse_known_args`)."""
        aliased = getattr(self, "required_options", ())
        was = [a.required for a in aliased]
        for a in aliased:
            a.required = True
        try:
            return fmt()
        finally:
            for a, r in zip(aliased, was, strict=True):
                a.required = r

    def format_usage(self) -> str:
        return self._formatted(super().format_usage)

    def format_help(self) -> str:
        return self._formatted(super().format_help)

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        """argparse's, then the required options that have a deprecated alias (``checks.option``:
        argparse cannot know that either spelling satisfies them)."""
        aliased = getattr(self, "required_options", ())
        for action in aliased:
            action.required = False
        try:
            ns, extras = super().parse_known_args(args, namespace)
        finally:
            for action in aliased:
                action.required = True
        missing = [a.option_strings[0] for a in aliased if getattr(ns, a.dest, None) is None]
        if missing:
            self.error(f"the following arguments are required: {', '.join(missing)}")
        return ns, extras


def build_parser() -> argparse.ArgumentParser:
    from ssti_plan.cli import commands

    parser = _Parser(
        prog="ssti-plan",
        description="Urban motion planner after SwRI's SSTI system (RNDF/MDF maps).",
    )
    parser.add_argument("--version", action="version", version=f"ssti-plan {__version__}",
                        help="print the installed version (the package metadata) and exit")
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


def _wants_json(argv: list[str]) -> bool:
    """``--json`` among the options (before a ``--``), for errors found while parsing."""
    return "--json" in (argv[:argv.index("--")] if "--" in argv else argv)


def _report(err: CliError, prog: str, want_json: bool) -> int:
    prog = getattr(err, "prog", prog)
    if err.usage:
        sys.stderr.write(err.usage)
    if err.type == "usage":
        print(f"{prog}: error: {err.message}", file=sys.stderr)
    else:
        print(err.message if err.plain else f"{prog}: {err.message}", file=sys.stderr)
    if err.hint:
        print(f"{prog}: {err.hint}", file=sys.stderr)
    if want_json:
        print(json.dumps(err.document()))
    return err.code


def _closed_stdout() -> int:
    """The reader went away (``| head``): not an error; silence the flush at exit."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Run ``ssti-plan`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
    except CliError as err:
        return _report(err, "ssti-plan", _wants_json(argv))
    want_json = bool(getattr(args, "json", False))
    prog = f"ssti-plan {args.command}"
    # with --json the command's stdout is held back: an error replaces it with one document
    held = io.StringIO() if want_json else None
    try:
        with contextlib.redirect_stdout(held) if held is not None else contextlib.nullcontext():
            code = int(args.func(args))
    except KeyboardInterrupt:
        return _report(CliError("interrupted", code=EXIT_INTERRUPTED, type="interrupted"),
                       prog, want_json)
    except BrokenPipeError:
        return _closed_stdout()
    except Exception as exc:  # every failure is reported, a bug as exit 1 without a traceback
        err = as_cli_error(exc)
        if err is None:
            err = internal_error(exc)
            if os.environ.get("SSTI_PLAN_DEBUG"):
                traceback.print_exc()
        return _report(err, prog, want_json)
    if held is not None:
        try:
            sys.stdout.write(held.getvalue())
            sys.stdout.flush()
        except BrokenPipeError:
            return _closed_stdout()
    return code


if __name__ == "__main__":
    sys.exit(main())
