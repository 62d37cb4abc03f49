"""``ssti-plan config show|check``: the effective configuration and file validation."""

from __future__ import annotations

import argparse
import json

from ssti_plan.cli import EXIT_OK
from ssti_plan.cli.checks import check_config_file
from ssti_plan.cli.errors import as_cli_error

NAME = "config"
HELP = "show the effective configuration (with the source of each value) or check a file"


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="config_command", metavar="ACTION")
    sub.required = True
    show = sub.add_parser("show", help="print the effective config and where each value came from")
    show.add_argument("--config", metavar="FILE", help="user YAML file (partial)")
    show.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                      help="explicit override, e.g. vehicle.length_m=5.0 (repeatable)")
    show.add_argument("--json", action="store_true", help="one JSON document on stdout")
    show.set_defaults(func=_show)
    check = sub.add_parser("check", help="validate a config file; exit 2 with the key on error")
    check.add_argument("file", metavar="FILE")
    check.add_argument("--json", action="store_true")
    check.set_defaults(func=_check)


def _flat(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    out: list[tuple[str, object]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            out.extend(_flat(v, f"{prefix}{k}."))
        else:
            out.append((f"{prefix}{k}", v))
    return out


def _show(args: argparse.Namespace) -> int:
    from ssti_plan.config import load_config

    check_config_file(args.config)
    lc = load_config(args.config, args.set)
    values = lc.config.model_dump(mode="json")
    if args.json:
        rows = [{"key": k, "value": v, "source": lc.sources.get(k, "default")}
                for k, v in _flat(values)]
        print(json.dumps({"config": values, "sources": rows}, indent=2))
        return EXIT_OK
    width = max(len(k) for k, _ in _flat(values))
    for k, v in _flat(values):
        print(f"{k:<{width}}  {json.dumps(v):<12}  # {lc.sources.get(k, 'default')}")
    return EXIT_OK


def _check(args: argparse.Namespace) -> int:
    from ssti_plan.config import load_config

    try:
        check_config_file(args.file, "FILE")
        load_config(args.file)
    except Exception as exc:
        err = as_cli_error(exc)
        if err is None:
            raise
        # the document of a failed check keeps its keys (file, valid, key) next to the error
        err.context.update(file=args.file, valid=False,
                           key=err.field if err.type == "config_error" else None)
        raise err from None
    if args.json:
        print(json.dumps({"file": args.file, "valid": True}))
    else:
        print(f"{args.file}: ok")
    return EXIT_OK
