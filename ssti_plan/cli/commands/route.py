"""``ssti-plan route RNDF [MDF] [--from ID | --from-pose X,Y,YAW] [--to ID] [--exclude ID ...]``

The shortest route on a map: one leg (``--to``) or a whole MDF mission (its checkpoints in order;
without ``--from`` it starts at the first checkpoint). RNDF/MDF are paths or built-in names.
``--exclude`` takes waypoint ids (``1.2.3``) or lane stretches (``1.2.3-1.2.7``). ``--from-pose``
is x, y [m] in the map's local frame and yaw [rad] counter-clockwise from east.

JSON (``--json``): ``legs`` (each ``from``, ``to``, ``length_m``, ``path`` node ids in order,
``lane_changes``, ``travel_time_s``, ``checkpoint``), ``length_m``, ``travel_time_s``,
``segments`` (lane ids of the RNDF Segments: route, passing, opposing), ``query_ms``,
``excluded``, ``engine``. No route: exit 3 with the leg and the reason on stderr (and, with
``--json``, an ``error`` document on stdout).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_NO_ROUTE, EXIT_OK

NAME = "route"
HELP = "shortest route (a leg or a whole MDF mission) with exclusions; JSON and a plot"


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("rndf", metavar="RNDF", help="RNDF path or built-in name (e.g. darpa_sample)")
    p.add_argument("mdf", metavar="MDF", nargs="?", help="MDF path or built-in name")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--from", dest="from_id", metavar="ID", help="start waypoint, e.g. 1.1.1")
    src.add_argument("--from-pose", metavar="X,Y,YAW",
                     help="start pose: x, y [m] local frame, yaw [rad] from east")
    p.add_argument("--to", dest="to_id", metavar="ID", help="goal waypoint (a single leg)")
    p.add_argument("--exclude", nargs="+", action="extend", default=[], metavar="ID",
                   help="waypoints (1.2.3) or lane stretches (1.2.3-1.2.7) never to pass")
    p.add_argument("--engine", choices=("scipy", "networkx", "astar"), default=None,
                   help="shortest-path engine (default: routing.engine of the config)")
    p.add_argument("--config", metavar="FILE",
                   help="config YAML (the routing section, vehicle.min_turn_radius_m)")
    p.add_argument("--plot", metavar="OUT.png", help="draw the map, route and MLR lanes")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.set_defaults(func=_run)


def _load(name: str):
    import rndf

    path = Path(name)
    if path.exists():
        return rndf.load(path)
    if name in rndf.builtin_names():
        return rndf.load_builtin(name)
    raise rndf.ParseError(
        "no such file or built-in map", file=name, line=0, text=name,
        expected="a file path or one of " + ", ".join(rndf.builtin_names()), code="io_error",
    )


def _pose(text: str):
    from ssti_plan.routing import Pose

    parts = text.split(",")
    if len(parts) != 3:
        raise ValueError(f"--from-pose {text!r}: expected X,Y,YAW (three numbers)")
    try:
        x, y, yaw = (float(v) for v in parts)
    except ValueError:
        raise ValueError(f"--from-pose {text!r}: X, Y and YAW must be numbers") from None
    return Pose(x, y, yaw)


def _fail(args: argparse.Namespace, code: int, message: str, **extra: object) -> int:
    print(f"ssti-plan route: {message}", file=sys.stderr)
    if args.json:
        print(json.dumps({"error": message, **extra}))
    return code


def _run(args: argparse.Namespace) -> int:
    import rndf
    from ssti_plan.mlr import MultiLaneRoute
    from ssti_plan.routing import Exclusion, NoRoute, RndfSegments, RoutePlanner

    try:
        net = _load(args.rndf)
        if not isinstance(net, rndf.RoadNetwork):
            raise ValueError(f"{args.rndf}: is an MDF, expected an RNDF first")
        mission = _load(args.mdf) if args.mdf else None
        if mission is not None and not isinstance(mission, rndf.Mission):
            raise ValueError(f"{args.mdf}: is an RNDF, expected an MDF")
        if mission is None and args.to_id is None:
            raise ValueError("give an MDF (a mission) or --to ID (a single leg)")
        if args.to_id is None and args.from_id is None and args.from_pose is None and not (
            mission is not None and mission.checkpoints
        ):
            raise ValueError("the MDF has no checkpoints")
        exclude = Exclusion.of(*args.exclude)
        start = _pose(args.from_pose) if args.from_pose else args.from_id
        from ssti_plan.config import load_config
        from ssti_plan.config.adapters import routing_params

        cfg = load_config(args.config).config  # package defaults when no file is given
        engine = args.engine or cfg.routing.engine
        planner = RoutePlanner(net, routing_params(cfg), mission=mission, engine=engine)
    except (rndf.ParseError, ValueError, KeyError, OSError) as exc:
        return _fail(args, EXIT_BAD_INPUT, str(exc.args[0] if isinstance(exc, KeyError) else exc))
    except Exception as exc:  # config errors and the like are bad input too
        if type(exc).__name__ == "ConfigError":
            return _fail(args, EXIT_BAD_INPUT, str(exc))
        raise
    try:
        if args.to_id is not None:
            if start is None:
                if mission is None:
                    raise ValueError("--to needs --from or --from-pose (or an MDF to start at "
                                     "its first checkpoint)")
                start = net.checkpoint(mission.checkpoints[0])
            route = planner.route(start, args.to_id, exclude)
        else:
            route = planner.mission(mission, start=start, exclude=exclude)
    except NoRoute as exc:
        return _fail(args, EXIT_NO_ROUTE, str(exc), leg=exc.leg,
                     **{"from": None if exc.from_id is None else str(exc.from_id),
                        "to": None if exc.to_id is None else str(exc.to_id)},
                     reason=exc.reason)
    except (KeyError, ValueError) as exc:
        return _fail(args, EXIT_BAD_INPUT, str(exc.args[0] if isinstance(exc, KeyError) else exc))
    segments = RndfSegments.from_route(planner.graph, route)
    doc = {
        "rndf": net.name,
        "mdf": None if mission is None else mission.name,
        "engine": planner.engine,
        "legs": [leg.to_json() for leg in route.legs],
        "length_m": round(route.length_m, 3),
        "travel_time_s": round(route.travel_time_s, 3),
        "lane_changes": len(route.lane_changes),
        "segments": segments.to_json(),
        "excluded": sorted(str(w) for w in exclude.node_ids()),
        "query_ms": round(route.query_s * 1e3, 4),
    }
    if args.plot:
        from ssti_plan.plotting.route import plot_route

        mlr = MultiLaneRoute.build(planner.graph, route, segments)
        doc["plot"] = str(plot_route(planner.graph, route, args.plot, mlr))
    if args.json:
        print(json.dumps(doc))
        return EXIT_OK
    print(f"{net.name}: {len(route.legs)} leg(s), {route.length_m:.1f} m, "
          f"{route.travel_time_s:.1f} s expected, {len(route.lane_changes)} lane change(s), "
          f"query {route.query_s * 1e3:.2f} ms ({planner.engine})")
    for leg in route.legs:
        cp = f" (checkpoint {leg.checkpoint})" if leg.checkpoint is not None else ""
        print(f"  leg {leg.index}: {leg.from_id} -> {leg.to_id}{cp}: {leg.length_m:.1f} m, "
              f"{len(leg.nodes)} nodes, {len(leg.lane_changes)} lane change(s)")
    print(f"  RNDF Segments: {', '.join(doc['segments'])}")
    if args.plot:
        print(f"  plot: {doc['plot']}")
    return EXIT_OK
