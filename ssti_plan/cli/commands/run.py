"""``ssti-plan run [SCENARIO] [--config FILE] [--out DIR] [--json] [--gif]``: a closed-loop
mission in simulation (the embedded default: DARPA's sample mission on the sample map).

``--json`` prints the run summary (``ssti_plan.schemas.RunSummaryOut``, what the service's
``GET /api/simulations/{id}`` holds as ``result``); the run.json file keeps the simulator's
names (``ssti_plan.sim.result``: events' ``t``, ``unreachable.from`` / ``to`` / ``t``)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from ssti_plan.cli import EXIT_INFEASIBLE, EXIT_NO_ROUTE, EXIT_NOT_COMPLETED, EXIT_OK, progress
from ssti_plan.cli.checks import (
    MAX_MAP_BYTES,
    check_config_file,
    finite_numbers,
    kind_of,
    load_map,
    output_dir,
    path_text,
    read_input,
    read_text,
    writing,
)
from ssti_plan.cli.errors import CliError

NAME = "run"
HELP = "drive a mission in closed-loop simulation and write run.json, traces and figures"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", metavar="SCENARIO",
                   help="scenario YAML file, CommonRoad scenario XML (its planning problem and "
                        "recorded traffic) or built-in scenario name (default: the DARPA "
                        "sample mission)")
    p.add_argument("--config", metavar="FILE", help="config YAML (partial)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="config override, e.g. vehicle.min_turn_radius_m=7 (repeatable)")
    p.add_argument("--out", metavar="DIR", default="out", help="output folder (default out/)")
    p.add_argument("--json", action="store_true", help="print run.json on stdout")
    p.add_argument("--gif", action="store_true", help="also write run.gif")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios")
    progress.add_flags(p)
    p.set_defaults(func=_run)


def builtin_scenarios() -> dict[str, str]:
    """{name: YAML text} of the scenarios shipped with the package."""
    folder = resources.files("ssti_plan.scenarios")
    return {f.name.removesuffix(".yaml"): f.read_text("utf-8")
            for f in folder.iterdir() if f.name.endswith(".yaml")}


def _scenario(args: argparse.Namespace):
    """The scenario (built-in name or a bounded UTF-8 YAML file) and its folder."""
    from ssti_plan.sim.scenario import parse_scenario

    builtins = builtin_scenarios()
    name = "default" if args.scenario is None else path_text(args.scenario, "SCENARIO")
    # a file named like a built-in overrides it when named; no argument is always the
    # built-in default (a folder called "default" in the working directory made the README's
    # first command fail: "default: is a directory")
    if name in builtins and (args.scenario is None or not os.path.lexists(name)):
        return parse_scenario(builtins[name], f"<builtin {name}>"), None
    if not os.path.lexists(name):
        raise CliError(f"{name}: no such scenario file or built-in scenario (see --list)",
                       type="bad_file", file=name, field="SCENARIO")
    from ssti_plan.interop import MissingExtraError, map_format

    if map_format(name) == "commonroad":   # a CommonRoad scenario: its planning problem
        from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario

        read_input(name, "CommonRoad scenario", MAX_MAP_BYTES, "SCENARIO", keep=False)
        try:
            return load_commonroad_scenario(name).scenario, Path(name).parent
        except MissingExtraError as exc:
            raise CliError(f"{name}: {exc}", type="missing_dependency", file=name,
                           field="SCENARIO") from None
    scenario = parse_scenario(read_text(name, "scenario file", "SCENARIO"), name)
    return scenario, Path(name).parent


def _check_scenario(scenario, base: Path | None, source: str) -> None:
    """What the simulator would trip over: non-finite numbers, a map that is an MDF, a
    mission that is an RNDF, map files that are not bounded regular files."""
    import rndf

    bad = finite_numbers(scenario.model_dump(mode="python"))
    if bad is not None:
        raise CliError(f"{source}: {bad}: must be a finite number", type="config_error",
                       file=None if base is None else source, field=bad)
    for key, spec, want, label in (("map", scenario.map, rndf.RoadNetwork, "an RNDF"),
                                   ("mission", scenario.mission, rndf.Mission, "an MDF")):
        if not isinstance(spec, str):
            continue  # a mission given as a list of checkpoint ids
        obj = load_map(spec, base=base, field=key, builtin_first=True)
        if not isinstance(obj, want):
            raise CliError(f"{source}: {key}: {spec!r} is {kind_of(obj)}, expected {label}",
                           type="config_error", file=None if base is None else source,
                           field=key)


@dataclass(frozen=True)
class _Ev:
    t_s: float
    kind: str
    where: str
    detail: str = ""


@dataclass
class _StartResult:
    """What check_expectations reads of a run that ended before the car moved."""

    events: list[_Ev] = field(default_factory=list)
    completed: bool = False
    outcome: str = "unreachable"
    checkpoints_reached: list[str] = field(default_factory=list)
    collisions: int = 0
    road_violations: int = 0


def _say(text: str) -> None:
    """A line on stderr that does not tear a progress bar drawn there."""
    from tqdm import tqdm

    tqdm.write(text, file=sys.stderr)


def _unreachable_at_start(scenario, base: Path | None, exc, out: Path, as_json: bool) -> int:
    """No route exists before the car moves: the run ends at t = 0 with outcome
    ``unreachable`` (exit 3). run.json is written as for any run (nothing was driven, so there
    are no traces or figures), the leg and its checkpoint named in it and on stderr."""
    from ssti_plan.sim.expect import check_expectations
    from ssti_plan.sim.simulator import load_mission

    mission = load_mission(scenario.mission, base)
    cps = list(getattr(mission, "checkpoints", mission))
    idx = exc.leg if scenario.start is not None else exc.leg + 1
    cp = cps[idx] if 0 <= idx < len(cps) else None
    u = {"leg": exc.leg, "from": "the start" if exc.from_id is None else str(exc.from_id),
         "to": None if exc.to_id is None else str(exc.to_id), "checkpoint": cp,
         "excluded": [], "reason": exc.reason, "t": 0.0}

    start = u["from"]
    res = _StartResult([_Ev(0.0, "start", start), _Ev(0.0, "unreachable", start, str(exc)),
                   _Ev(0.0, "end", start, "unreachable")])
    fails = check_expectations(scenario.expect, res) if scenario.expect is not None else None
    what = (f"unreachable: no route for leg {u['leg']} ({u['from']} -> checkpoint {cp} "
            f"{u['to']}) before the car moved: {u['reason']}")
    doc = {"outcome": "unreachable", "completed": False, "checkpoints_reached": [],
           "events": [{"t": e.t_s, "kind": e.kind, "where": e.where, "detail": e.detail}
                      for e in res.events],
           "collisions": 0, "road_violations": 0, "sim_time_s": 0.0, "unreachable": u,
           "expectations_met": None if fails is None else not fails,
           "expectation_failures": fails or [],
           "note": "no route at the start: nothing was driven (no traces or figures)"}
    with writing(out, "--out", folder=True):
        out.mkdir(parents=True, exist_ok=True)
        (out / "run.json").write_text(json.dumps(doc, indent=2) + "\n", "utf-8")
    _say(f"ssti-plan run: {scenario.name}: {what}")
    doc = _summary(doc)
    doc["error"] = CliError(what, code=EXIT_NO_ROUTE, type="no_route",
                            details=doc["unreachable"]).to_json()
    if as_json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"outputs in {out}/: run.json")
    return EXIT_NO_ROUTE


def _summary(run_json: dict) -> dict:
    """run.json (the simulator's names) as the run summary of ``--json`` and the service
    (``ssti_plan.schemas.RunSummaryOut``: events' ``t_s``, ``unreachable.from_id``, ...)."""
    from ssti_plan.schemas import run_summary_out

    return run_summary_out(run_json).model_dump(mode="json")


def _run(args: argparse.Namespace) -> int:
    if args.list:
        rows = []
        for name, text in sorted(builtin_scenarios().items()):
            first = next((ln for ln in text.splitlines() if ln.startswith("name:")), name)
            rows.append({"name": name, "title": first.split(":", 1)[-1].strip()})
        if args.json:
            print(json.dumps(rows))
        for row in rows if not args.json else ():
            print(f"{row['name']}\t{row['title']}")
        return EXIT_OK
    # the bar is drawn before the heavy imports: progress shows within a second of starting
    with progress.bar(progress.wanted(args), None, "loading", unit="s") as b:
        return _drive(args, progress.SimBar(b))


def _drive(args: argparse.Namespace, bar: progress.SimBar) -> int:
    from ssti_plan.config import load_config
    from ssti_plan.sim.record import timeline, write_outputs
    from ssti_plan.sim.simulator import Simulation

    out = output_dir(args.out, "--out")
    check_config_file(args.config)
    scenario, base = _scenario(args)
    _check_scenario(scenario, base, args.scenario or "<builtin default>")
    overrides = dict(scenario.config)
    loaded = load_config(args.config, overrides or None)
    if args.set:
        loaded = load_config(args.config, [f"{k}={json.dumps(v)}" for k, v in
                                           overrides.items()] + list(args.set))
    from ssti_plan.drive_plan import PlanError
    from ssti_plan.routing.types import NoRoute

    bar.stage("planning")
    try:
        sim = Simulation(scenario, loaded.config, base)
    except KeyError as exc:  # an unknown waypoint or lane id in the scenario
        raise CliError(f"{scenario.name}: {exc.args[0] if exc.args else exc}",
                       type="config_error") from None
    except NoRoute as exc:  # the goal is cut off before the car moves
        bar.close()
        return _unreachable_at_start(scenario, base, exc, out, args.json)
    except PlanError as exc:  # a route whose geometry cannot be made a drivable path
        raise CliError(f"{scenario.name}: the mission's route cannot be driven: {exc}",
                       code=EXIT_INFEASIBLE, type="infeasible") from None
    _say(f"ssti-plan run: {scenario.name}: {len(sim.plan.runs)} runs, "
         f"{sim.plan.length_m:.0f} m planned; simulating ...")
    result = sim.run(progress=bar)
    bar.stage(f"simulated {result.sim_time_s:.0f} s; writing outputs")
    with writing(out, "--out", folder=True):
        write_outputs(result, out, gif=args.gif, title=scenario.name)
    bar.stage(f"simulated {result.sim_time_s:.0f} s; outputs written")
    bar.close()
    ok = result.completed if result.expectations_met is None else result.expectations_met
    doc = _summary(result.to_json())
    code = EXIT_OK if ok else EXIT_NOT_COMPLETED
    if result.outcome == "unreachable" and result.unreachable is not None:
        # the goal cannot be reached around the blockage: exit 3 (no route), whatever the
        # expectations (they say whether this was the expected end)
        u = result.unreachable
        what = (f"unreachable: no route for leg {u['leg']} ({u['from']} -> checkpoint "
                f"{u['checkpoint']} {u['to']}) excluding {', '.join(u['excluded']) or 'nothing'}"
                f": {u['reason']} (at t = {u['t']:.1f} s)")
        _say(f"ssti-plan run: {scenario.name}: {what}")
        doc["error"] = CliError(what, code=EXIT_NO_ROUTE, type="no_route",
                                details=doc["unreachable"]).to_json()
        code = EXIT_NO_ROUTE
    elif not ok:
        what = ("expectations not met: " + "; ".join(result.expectation_failures)
                if result.expectations_met is False else "mission not completed")
        _say(f"ssti-plan run: {scenario.name}: {what}")
        doc["error"] = CliError(what, code=EXIT_NOT_COMPLETED, type="not_completed").to_json()
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(timeline(result))
        print(f"outputs in {out}/: run.json run.png traces.png trace.csv obstacles.csv "
              f"map.geojson{' run.gif' if args.gif else ''} (each figure with its .json "
              "sidecar of what it shows)")
    return code
