"""``ssti-plan run [SCENARIO] [--config FILE] [--out DIR] [--json] [--gif]``: a closed-loop
mission in simulation (the embedded default: DARPA's sample mission on the sample map)."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_NO_ROUTE, EXIT_NOT_COMPLETED, EXIT_OK

NAME = "run"
HELP = "drive a mission in closed-loop simulation and write run.json, traces and figures"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="scenario YAML file or built-in scenario name (default: the DARPA "
                        "sample mission)")
    p.add_argument("--config", metavar="FILE", help="config YAML (partial)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="config override, e.g. vehicle.min_turn_radius_m=7 (repeatable)")
    p.add_argument("--out", metavar="DIR", default="out", help="output folder (default out/)")
    p.add_argument("--json", action="store_true", help="print run.json on stdout")
    p.add_argument("--gif", action="store_true", help="also write run.gif")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios")
    p.set_defaults(func=_run)


def builtin_scenarios() -> dict[str, str]:
    """{name: YAML text} of the scenarios shipped with the package."""
    folder = resources.files("ssti_plan.scenarios")
    return {f.name.removesuffix(".yaml"): f.read_text("utf-8")
            for f in folder.iterdir() if f.name.endswith(".yaml")}


def _run(args: argparse.Namespace) -> int:
    from rndf import ParseError
    from ssti_plan.config import ConfigError, load_config
    from ssti_plan.routing import NoRoute
    from ssti_plan.sim.record import timeline, write_outputs
    from ssti_plan.sim.scenario import load_scenario, parse_scenario
    from ssti_plan.sim.simulator import ScenarioError, Simulation
    from ssti_plan.sim.traffic import TrafficError

    if args.list:
        for name, text in sorted(builtin_scenarios().items()):
            first = next((ln for ln in text.splitlines() if ln.startswith("name:")), name)
            print(f"{name}\t{first.split(':', 1)[1].strip()}")
        return EXIT_OK
    try:
        builtins = builtin_scenarios()
        name = args.scenario or "default"
        if name in builtins and not Path(name).exists():
            scenario, base = parse_scenario(builtins[name], f"<builtin {name}>"), None
        else:
            scenario, base = load_scenario(name)
        overrides = dict(scenario.config)
        loaded = load_config(args.config, overrides or None)
        if args.set:
            loaded = load_config(args.config, [f"{k}={json.dumps(v)}" for k, v in
                                               overrides.items()] + list(args.set))
        sim = Simulation(scenario, loaded.config, base)
    except (ConfigError, ParseError, ScenarioError, TrafficError, KeyError, OSError) as exc:
        print(f"ssti-plan run: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except NoRoute as exc:
        print(f"ssti-plan run: {exc}", file=sys.stderr)
        return EXIT_NO_ROUTE
    print(f"ssti-plan run: {scenario.name}: {len(sim.plan.runs)} runs, "
          f"{sim.plan.length_m:.0f} m planned; simulating ...", file=sys.stderr)
    result = sim.run()
    out = Path(args.out)
    write_outputs(result, out, gif=args.gif)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    else:
        print(timeline(result))
        print(f"outputs in {out}/: run.json run.png traces.png trace.csv obstacles.csv "
              f"map.geojson{' run.gif' if args.gif else ''}")
    ok = result.completed if result.expectations_met is None else result.expectations_met
    return EXIT_OK if ok else EXIT_NOT_COMPLETED
