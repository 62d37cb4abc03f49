"""``ssti-plan commonroad solve|export``: CommonRoad scenarios in and out (the ``interop``
extra, docs/interop.md).

* ``solve FILE.xml -o SOLUTION.xml``: the first planning problem of a CommonRoad scenario run
  closed loop with its recorded traffic, written as a CommonRoad solution (KS model, VW
  Vanagon); prints the outcome, collisions and road violations (exit 5 when not completed).
* ``export SCENARIO -o FILE.xml``: one of our scenarios (YAML or built-in name) as a CommonRoad
  scenario with a planning problem, so other planners can be run on it.
"""

from __future__ import annotations

import argparse
import json
import sys

from ssti_plan.cli import EXIT_NOT_COMPLETED, EXIT_OK
from ssti_plan.cli.checks import MAX_MAP_BYTES, output_file, read_input, writing
from ssti_plan.cli.errors import CliError

NAME = "commonroad"
HELP = "run a CommonRoad scenario and write its solution; export a scenario to CommonRoad"


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="commonroad_command", metavar="ACTION")
    sub.required = True
    solve = sub.add_parser("solve", help="run a CommonRoad scenario closed loop, write the "
                                         "solution")
    solve.add_argument("file", metavar="FILE.xml")
    solve.add_argument("-o", "--output", required=True, metavar="SOLUTION.xml")
    solve.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    solve.set_defaults(func=_solve)
    export = sub.add_parser("export", help="write one of our scenarios as a CommonRoad XML")
    export.add_argument("scenario", metavar="SCENARIO", help="scenario YAML or built-in name")
    export.add_argument("-o", "--output", required=True, metavar="FILE.xml")
    export.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    export.set_defaults(func=_export)


def _missing(exc: Exception, name: str, field: str) -> CliError:
    return CliError(f"{name}: {exc}", type="missing_dependency", file=name, field=field)


def _solve(args: argparse.Namespace) -> int:
    from ssti_plan.config import default_config
    from ssti_plan.interop import MissingExtraError
    from ssti_plan.interop.commonroad_export import ego_trajectory, solution, write_solution
    from ssti_plan.interop.commonroad_map import read_commonroad
    from ssti_plan.interop.commonroad_scenario import load_commonroad_scenario
    from ssti_plan.sim.simulator import Simulation

    out = output_file(args.output, "--output")
    read_input(args.file, "CommonRoad scenario", MAX_MAP_BYTES, "FILE", keep=False)
    try:
        imp = load_commonroad_scenario(args.file)
        cfg = default_config()
        result = Simulation(imp.scenario, cfg).run()
        cr, problems = read_commonroad(args.file)
        st = imp.scenario.start
        t0 = problems.planning_problem_dict[imp.problem_id].initial_state.time_step
        ego = ego_trajectory(result, cr.dt, (st.x_m, st.y_m, st.yaw_rad, st.v_mps), t0,
                             cfg.vehicle.wheelbase_m)
        sol = solution(ego, cr.scenario_id, imp.problem_id)
        with writing(out, "--output"):
            write_solution(sol, out)
    except MissingExtraError as exc:
        raise _missing(exc, args.file, "FILE") from None
    doc = {"file": args.file, "solution": str(out), "planning_problem": imp.problem_id,
           "outcome": result.outcome, "collisions": result.collisions,
           "road_violations": result.road_violations, "sim_time_s": round(result.sim_time_s, 3),
           "states": len(ego.time_step), "notes": list(imp.notes)}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"{args.file}: planning problem {imp.problem_id}: {result.outcome}, "
              f"{result.collisions} collision(s), {result.road_violations} road violation(s), "
              f"{result.sim_time_s:.1f} s; wrote {out} ({len(ego.time_step)} states)")
        for n in imp.notes:
            print(f"  note: {n}", file=sys.stderr)
    return EXIT_OK if result.completed else EXIT_NOT_COMPLETED


def _export(args: argparse.Namespace) -> int:
    from ssti_plan.cli.commands.run import _scenario
    from ssti_plan.config import default_config
    from ssti_plan.interop import MissingExtraError
    from ssti_plan.interop.commonroad_write import (
        commonroad_scenario_of,
        write_commonroad_scenario,
    )

    out = output_file(args.output, "--output")
    scenario, base = _scenario(args)
    try:
        written = commonroad_scenario_of(scenario, default_config(), base)
        with writing(out, "--output"):
            write_commonroad_scenario(written, out)
    except MissingExtraError as exc:
        raise _missing(exc, args.scenario, "SCENARIO") from None
    sc = written.scenario
    doc = {"scenario": args.scenario, "output": str(out),
           "lanelets": len(sc.lanelet_network.lanelets), "connectors": written.connectors,
           "dynamic_obstacles": len(sc.dynamic_obstacles),
           "static_obstacles": len(sc.static_obstacles)}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"wrote {out}: {doc['lanelets']} lanelets ({written.connectors} connectors), "
              f"{doc['dynamic_obstacles']} dynamic and {doc['static_obstacles']} static "
              "obstacles, 1 planning problem")
    return EXIT_OK
