"""``ssti-plan serve [--host 127.0.0.1] [--port 8080] [--workers N] [--config FILE]``: the HTTP
service (FastAPI under uvicorn) and the web map at ``/``. Loopback by default; host, port and
workers default to the config's ``service`` section. See docs/api.md."""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_OK

NAME = "serve"
HELP = "run the HTTP planner service and the web map (loopback by default)"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=None, help="bind address (default service.host, 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="TCP port (default service.port, 8080)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes, each with its own solvers (default service.workers)")
    p.add_argument("--config", metavar="FILE", default=None, help="user YAML config (partial)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="config override, e.g. service.max_body_bytes=1000000 (repeatable)")
    p.add_argument("--state-dir", metavar="DIR", default=None,
                   help="shared state directory of the workers (default: a fresh temp dir)")
    p.add_argument("--log-level", default="warning",
                   choices=("critical", "error", "warning", "info", "debug"))
    p.set_defaults(func=_serve)


def _serve(args: argparse.Namespace) -> int:
    from ssti_plan.config import ConfigError, load_config

    overrides = list(args.set)
    for key, val in (("host", args.host), ("port", args.port), ("workers", args.workers)):
        if val is not None:
            overrides.append(f"service.{key}={val}")
    try:
        cfg = load_config(args.config, overrides).config
    except ConfigError as exc:
        print(f"ssti-plan serve: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        import uvicorn
    except ImportError:
        print("ssti-plan serve: needs the 'service' extra (pip install -e '.[service]')",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    from ssti_plan.service.app import CONFIG_ENV, STATE_DIR_ENV

    state_dir = args.state_dir or tempfile.mkdtemp(prefix="ssti-plan-serve-")
    os.makedirs(state_dir, exist_ok=True)
    os.environ[STATE_DIR_ENV] = state_dir
    # the workers rebuild the same effective config: write it to the state directory
    import yaml

    cfg_path = os.path.join(state_dir, "config.yaml")
    with open(cfg_path, "w", encoding="utf-8") as fh:
        yaml.safe_dump(cfg.model_dump(mode="json"), fh)
    os.environ[CONFIG_ENV] = cfg_path
    s = cfg.service
    print(f"ssti-plan serve: http://{s.host}:{s.port}/ ({s.workers} worker(s), state "
          f"{state_dir})", file=sys.stderr)
    uvicorn.run("ssti_plan.service.app:app_factory", factory=True, host=s.host, port=s.port,
                workers=s.workers, log_level=args.log_level, access_log=False)
    return EXIT_OK
