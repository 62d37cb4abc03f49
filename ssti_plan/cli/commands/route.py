"""``ssti-plan route RNDF [MDF] [--from ID | --from-pose X,Y,YAW] [--to ID] [--exclude ID ...]``

The shortest route on a map: one leg (``--to``) or a whole MDF mission (its checkpoints in order;
without ``--from`` it starts at the first checkpoint). RNDF/MDF are paths or built-in names.
``--exclude`` takes waypoint ids (``1.2.3``) or lane stretches (``1.2.3-1.2.7``). ``--from-pose``
is x, y [m] in the map's local frame and yaw [rad] counter-clockwise from east (finite,
|x|, |y| <= 1e7 m, |yaw| <= 1000 rad).

JSON (``--json``): the service's route answer, ``ssti_plan.schemas.RouteOut`` (``ok``,
``nodes``, ``legs`` with ``index`` from 0, ``from_id``, ``to_id``, ``nodes``, ``checkpoint``, ...;
``segments``: lane ids of the RNDF Segments; ``excluded``; ``query_s``), plus ``plot`` with
``--plot``. No route: exit 3 with the leg and the reason on stderr (and, with ``--json``, the
answer with ``ok`` false, ``no_route`` naming the leg, its ends, its checkpoint and the
excluded points, and the ``error`` object).
"""

from __future__ import annotations

import argparse
import json

from ssti_plan.cli import EXIT_NO_ROUTE, EXIT_OK, progress
from ssti_plan.cli.checks import (
    PLOT_FORMATS,
    check_config_file,
    load_map,
    number,
    output_file,
    writing,
)
from ssti_plan.cli.errors import CliError, as_cli_error

NAME = "route"
HELP = "shortest route (a leg or a whole MDF mission) with exclusions; JSON and a plot"


POSE_LIMITS = (1e7, 1e7, 1e3)
"""``--from-pose`` bounds: |x|, |y| [m] (a local frame spans far less) and |yaw| [rad]."""


def _bad(exc: Exception, field: str | None) -> CliError:
    text = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
    return CliError(str(text), field=field)


def register(p: argparse.ArgumentParser) -> None:
    p.add_argument("rndf", metavar="RNDF", help="RNDF path or built-in name (e.g. darpa_sample)")
    p.add_argument("mdf", metavar="MDF", nargs="?", help="MDF path or built-in name")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--from", dest="from_id", metavar="ID", help="start waypoint, e.g. 1.1.1")
    src.add_argument("--from-pose", metavar="X,Y,YAW", type=_pose,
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
    progress.add_flags(p)
    p.set_defaults(func=_run)


def _no_route(args: argparse.Namespace, exc, exclude, mission, start,
              names: dict) -> CliError:
    """The exit-3 error: the leg and why on stderr; with ``--json`` the not-ok route answer
    (the leg, its checkpoint, the points excluded) with the ``error`` object."""
    from ssti_plan import schemas as S

    cp = None
    if args.to_id is None and mission is not None:  # a mission: the leg's checkpoint
        i = exc.leg if start is not None else exc.leg + 1
        cp = mission.checkpoints[i] if 0 <= i < len(mission.checkpoints) else None
    nr = S.NoRouteOut(leg=exc.leg, from_id=None if exc.from_id is None else str(exc.from_id),
                      to_id=None if exc.to_id is None else str(exc.to_id), checkpoint=cp,
                      excluded=sorted(str(w) for w in exclude.node_ids()), reason=exc.reason)
    doc = S.no_route_answer(nr, **names).model_dump(mode="json")
    # main prints the message on stderr and, with --json, the answer with the error object
    return CliError(str(exc), code=EXIT_NO_ROUTE, type="no_route",
                    details=nr.model_dump(mode="json", exclude={"t_s"}), context=doc)


def _pose(text: str) -> tuple[float, float, float]:
    """``--from-pose X,Y,YAW``: finite, |x|, |y| <= 1e7 m, |yaw| <= 1000 rad."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,YAW (three numbers), got {text!r}")
    values = []
    for name, part, limit in zip(("X", "Y", "YAW"), parts, POSE_LIMITS, strict=True):
        try:
            values.append(number(-limit, limit)(part))
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(f"{name} {exc}") from None
    x, y, yaw = values
    return x, y, yaw


def _run(args: argparse.Namespace) -> int:
    import rndf
    from ssti_plan import schemas as S
    from ssti_plan.mlr import MultiLaneRoute
    from ssti_plan.routing import Exclusion, NoRoute, Pose, RndfSegments, RoutePlanner

    plot = output_file(args.plot, "--plot", PLOT_FORMATS) if args.plot else None
    check_config_file(args.config)
    net = load_map(args.rndf, field="RNDF")
    if not isinstance(net, rndf.RoadNetwork):
        raise CliError(f"{args.rndf}: is an MDF, expected an RNDF first", type="bad_file",
                       file=args.rndf, field="RNDF")
    mission = load_map(args.mdf, field="MDF") if args.mdf else None
    if mission is not None and not isinstance(mission, rndf.Mission):
        raise CliError(f"{args.mdf}: is an RNDF, expected an MDF", type="bad_file",
                       file=args.mdf, field="MDF")
    if mission is None and args.to_id is None:
        raise CliError("give an MDF (a mission) or --to ID (a single leg)", field="--to")
    if args.to_id is None and args.from_id is None and args.from_pose is None and not (
        mission is not None and mission.checkpoints
    ):
        raise CliError("the MDF has no checkpoints", type="bad_file", file=args.mdf)
    from ssti_plan.config import load_config
    from ssti_plan.config.adapters import routing_params

    cfg = load_config(args.config).config  # package defaults when no file is given
    try:
        exclude = Exclusion.of(*args.exclude)
    except (KeyError, ValueError) as exc:
        raise _bad(exc, "--exclude") from None
    start = Pose(*args.from_pose) if args.from_pose else args.from_id
    try:
        # a bar while the lane graph is built and the legs are routed (a big map's mission)
        with progress.bar(progress.wanted(args), None, "lane graph", unit="leg") as b:
            planner = RoutePlanner(net, routing_params(cfg), mission=mission,
                                   engine=args.engine or cfg.routing.engine)
            b.set_description_str("routing")

            def on_leg(done: int, total: int) -> None:
                b.total = total
                b.update(done - b.n)

            if args.to_id is not None:
                if start is None:
                    if mission is None:
                        raise CliError("--to needs --from or --from-pose (or an MDF to start "
                                       "at its first checkpoint)", field="--from")
                    start = net.checkpoint(mission.checkpoints[0])
                route = planner.route(start, args.to_id, exclude)
            else:
                route = planner.mission(mission, start=start, exclude=exclude, on_leg=on_leg)
    except NoRoute as exc:
        raise _no_route(args, exc, exclude, mission, start, names={
            "map_name": net.name, "mission_name": None if mission is None else mission.name,
            "engine": planner.engine}) from None
    except (KeyError, ValueError) as exc:  # unknown ids, a waypoint id that does not parse
        if as_cli_error(exc) is not None:
            raise
        raise _bad(exc, None) from None
    out = S.route_out(planner.graph, route, map_name=net.name, engine=planner.engine,
                      mission_name=None if mission is None else mission.name)
    doc = out.model_dump(mode="json")
    if plot is not None:
        from ssti_plan.plotting.route import plot_route

        segments = RndfSegments.from_route(planner.graph, route)
        mlr = MultiLaneRoute.build(planner.graph, route, segments)
        with writing(plot, "--plot"):
            doc["plot"] = str(plot_route(planner.graph, route, plot, mlr))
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
