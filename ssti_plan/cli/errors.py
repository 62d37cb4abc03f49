"""Exit codes and the one error type of the command line.

Every failure a sub-command detects becomes a :class:`CliError` (or one of the project's typed
errors, mapped by :func:`as_cli_error`); :func:`ssti_plan.cli.main` prints it on stderr and,
with ``--json``, as one JSON document on stdout::

    {"error": {"code": 2, "type": "bad_file", "message": "...", "file": "...", "field": "..."}}

Nothing here imports the heavy packages: an exception's module is already imported when the
exception exists, so the mapping looks types up in :data:`sys.modules`.
"""

from __future__ import annotations

import re
import sys
from typing import Any

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_NO_ROUTE = 3
EXIT_INFEASIBLE = 4
EXIT_NOT_COMPLETED = 5
EXIT_INTERRUPTED = 130

ERROR_TYPES = {
    "usage": "the arguments do not parse (argparse: unknown option, missing or malformed value)",
    "bad_value": "an option's value is out of range or inconsistent with another",
    "bad_file": "an input file is missing, not a regular file, too large, not text or the "
                "wrong kind of file",
    "parse_error": "an RNDF/MDF file is malformed (file and line)",
    "config_error": "a config or scenario file or override is invalid (file, line, key)",
    "bad_output": "an output path is a directory, not writable or of an unknown format",
    "no_route": "no route exists for a leg",
    "infeasible": "no maneuver exists for the geometry",
    "not_completed": "the mission was not completed or the expectations were not met",
    "mission_check": "the mission does not fit the map",
    "missing_dependency": "reading the file needs an optional package that is not installed "
                          "(the message names the extra)",
    "interrupted": "interrupted (Ctrl-C)",
    "internal": "an unexpected internal error: a bug, please report it",
}
"""The ``error.type`` values (docs/cli.md)."""


class CliError(Exception):
    """A failure with its exit code, a stable ``type`` and where it is (option, file, line).

    ``context`` holds top-level keys of the JSON document next to ``error`` (kept for
    documents that had them before, e.g. ``route``'s ``leg``); ``plain`` prints the message on
    stderr without the ``ssti-plan COMMAND:`` prefix (parse errors are ``FILE:LINE: message``).
    """

    def __init__(self, message: str, *, code: int = EXIT_BAD_INPUT, type: str = "bad_value",
                 field: str | None = None, file: str | None = None, line: int | None = None,
                 details: dict[str, Any] | None = None, context: dict[str, Any] | None = None,
                 plain: bool = False, usage: str = "", hint: str = "") -> None:
        super().__init__(message)
        assert type in ERROR_TYPES, type
        self.message = message
        self.code = code
        self.type = type
        self.field = field
        self.file = file
        self.line = line
        self.details = dict(details or {})
        self.context = dict(context or {})
        self.plain = plain
        self.usage = usage
        self.hint = hint

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"code": self.code, "type": self.type, "message": self.message}
        for key in ("field", "file", "line"):
            value = getattr(self, key)
            if value is not None:
                doc[key] = value
        doc.update(self.details)
        return doc

    def document(self) -> dict[str, Any]:
        """The whole JSON document printed with ``--json``."""
        return {**self.context, "error": self.to_json()}


def _loaded(module: str, name: str) -> type | None:
    mod = sys.modules.get(module)
    return getattr(mod, name, None) if mod is not None else None


def _config_error(exc: Any) -> CliError:
    source = exc.source or None
    line = None
    if source:
        m = re.match(re.escape(source) + r":(\d+):", str(exc))
        line = int(m.group(1)) if m else None
    if source in ("override", "default") or (source or "").startswith("<"):
        source = None
    return CliError(str(exc), type="config_error", file=source, line=line, field=exc.key or None)


def as_cli_error(exc: BaseException) -> CliError | None:
    """The :class:`CliError` of a typed project error; None for anything else (a bug)."""
    if isinstance(exc, CliError):
        return exc
    parse_error = _loaded("rndf.errors", "ParseError")
    if parse_error is not None and isinstance(exc, parse_error):
        return CliError(str(exc), type="parse_error", file=exc.file, line=exc.line or None,
                        plain=True)
    config_error = _loaded("ssti_plan.config.loader", "ConfigError")
    if config_error is not None and isinstance(exc, config_error):
        return _config_error(exc)
    for module, name in (("ssti_plan.sim.simulator", "ScenarioError"),
                         ("ssti_plan.sim.traffic", "TrafficError")):
        cls = _loaded(module, name)
        if cls is not None and isinstance(exc, cls):
            return CliError(str(exc), type="config_error")
    no_route = _loaded("ssti_plan.routing.types", "NoRoute")
    if no_route is not None and isinstance(exc, no_route):
        where = {"leg": exc.leg,
                 "from_id": None if exc.from_id is None else str(exc.from_id),
                 "to_id": None if exc.to_id is None else str(exc.to_id), "reason": exc.reason}
        return CliError(str(exc), code=EXIT_NO_ROUTE, type="no_route", details=where,
                        context=where)
    return None


def internal_error(exc: BaseException) -> CliError:
    """A bug: the exception's type and message, and where to report it."""
    return CliError(f"internal error: {type(exc).__name__}: {exc}", code=EXIT_INTERNAL,
                    type="internal",
                    hint="this is a bug in ssti-plan: please report it with the command line "
                         "(SSTI_PLAN_DEBUG=1 prints the traceback)")
