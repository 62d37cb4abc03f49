"""``ssti-plan serve [--host 127.0.0.1] [--port 8080] [--workers N] [--config FILE]``: the HTTP
service (FastAPI under uvicorn) and the web map at ``/``. Loopback by default; host, port and
workers default to the config's ``service`` section. See docs/api.md. Before uvicorn starts,
the address is checked (an IP address or host name that resolves, a socket binds to it) and
``--state-dir`` is made and proven writable: exit 2 naming the option otherwise."""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile

from ssti_plan.cli import EXIT_INTERNAL, EXIT_OK
from ssti_plan.cli.checks import check_config_file, check_listen, host, number, output_dir, writing
from ssti_plan.cli.errors import CliError

NAME = "serve"
HELP = "run the HTTP planner service and the web map (loopback by default)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", type=host, default=None,
                   help="bind address: an IP address or host name (default service.host, "
                        "127.0.0.1)")
    p.add_argument("--port", type=number(0, 65535, integer=True), default=None,
                   help="TCP port, 0 for any free one (default service.port, 8080)")
    p.add_argument("--workers", type=number(1, 64, integer=True), default=None, metavar="N",
                   help="worker processes, each with its own solvers (default service.workers; "
                        "1 to 64)")
    p.add_argument("--config", metavar="FILE", default=None, help="user YAML config (partial)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="config override, e.g. service.max_body_bytes=1000000 (repeatable)")
    p.add_argument("--state-dir", metavar="DIR", default=None,
                   help="shared state directory of the workers (default: a fresh temp dir)")
    p.add_argument("--log-level", default="warning",
                   choices=("critical", "error", "warning", "info", "debug"))
    p.set_defaults(func=_serve)


def _state_dir(name: str | None) -> str:
    """The workers' state directory, made and proven writable (a file is created in it)."""
    if name is None:
        return tempfile.mkdtemp(prefix="ssti-plan-serve-")
    with writing(name, "--state-dir", folder=True):
        with tempfile.NamedTemporaryFile(dir=name, prefix=".probe-"):
            pass
    return name


def _serve(args: argparse.Namespace) -> int:
    from ssti_plan.config import load_config

    overrides = list(args.set)
    for key, val in (("host", args.host), ("port", args.port), ("workers", args.workers)):
        if val is not None:
            overrides.append(f"service.{key}={json.dumps(val)}")
    check_config_file(args.config)
    if args.state_dir is not None:
        output_dir(args.state_dir, "--state-dir")  # before binding: no side effects yet
    cfg = load_config(args.config, overrides).config
    s = cfg.service
    host_field = "--host" if args.host is not None else "service.host"
    try:
        host(s.host)
    except argparse.ArgumentTypeError as exc:
        raise CliError(f"{host_field}: {exc}", field=host_field) from None
    check_listen(s.host, s.port, host_field, "--port" if args.port is not None else "service.port")
    try:
        import uvicorn
    except ImportError:
        raise CliError("needs the 'service' extra (pip install -e '.[service]')") from None
    from ssti_plan.service.app import CONFIG_ENV, STATE_DIR_ENV

    state_dir = _state_dir(args.state_dir)
    os.environ[STATE_DIR_ENV] = state_dir
    # the workers rebuild the same effective config: write it to the state directory
    import yaml

    cfg_path = os.path.join(state_dir, "config.yaml")
    with writing(cfg_path, "--state-dir"), open(cfg_path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(cfg.model_dump(mode="json"), fh)
    os.environ[CONFIG_ENV] = cfg_path
    print(f"ssti-plan serve: http://{s.host}:{s.port}/ ({s.workers} worker(s), state "
          f"{state_dir})", file=sys.stderr)
    try:
        from ssti_plan.service.protocol import HTTP_PROTOCOL

        # HTTP_PROTOCOL: uvicorn's own 400s (bad header, bad Content-Length) as the JSON error
        uvicorn.run("ssti_plan.service.app:app_factory", factory=True, host=s.host, port=s.port,
                    workers=s.workers, log_level=args.log_level, access_log=False,
                    http=HTTP_PROTOCOL)
    except SystemExit as exc:  # uvicorn exits 3 when the app or the socket fails to start
        if exc.code in (None, 0):
            return EXIT_OK
        raise CliError(f"the server failed to start on {s.host}:{s.port} (uvicorn exit "
                       f"{exc.code}; its log is above)", code=EXIT_INTERNAL,
                       type="internal") from None
    return EXIT_OK
