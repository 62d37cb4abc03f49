"""``ssti-plan maneuver turnaround|lane-change``: solve one maneuver and report it.

The vehicle, the NMPC settings (``lane_change`` / ``turnaround`` sections) and the defaults of
the vehicle options come from the config (``--config FILE``, ``--set KEY=VALUE``; package
defaults without them); the vehicle options given override it. Old option spellings without
units (``--speed``, ``--radius``, ...) still work, with a warning (docs/cli.md).

With ``--json`` stdout holds one JSON document, the service's maneuver answer
(``ssti_plan.schemas.LaneChangeOut`` / ``TurnaroundOut``, docs/maneuvers.md); exit 0 when
feasible, 4 when no maneuver exists (the reason on stderr and in the JSON, which then has an
``error`` object too), 2 on bad input (the options' ranges are in their help and docs/cli.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ssti_plan.cli import EXIT_INFEASIBLE, EXIT_OK
from ssti_plan.cli.checks import (
    PLOT_FORMATS,
    check_config_file,
    number,
    option,
    output_file,
    writing,
)
from ssti_plan.cli.errors import CliError

NAME = "maneuver"
HELP = "plan a turnaround (U-turn / K-point turn) or a lane change with the CasADi NMPC"


# option bounds: the config's vehicle section where it has one (docs/cli.md)
LENGTH = number(1.0, 20.0, lo_open=True)
WIDTH = number(0.5, 4.0, lo_open=True)
WHEELBASE = number(0.5, 10.0, lo_open=True)
OVERHANG = number(0.0, 5.0, lo_open=True)
RADIUS = number(1.0, 50.0, lo_open=True)
ROAD_WIDTH = number(0.0, 100.0, lo_open=True)
LANES = number(1, 8, integer=True)
SPACE = number(0.0, 1000.0, lo_open=True)
SPEED = number(0.0, 70.0, lo_open=True)
LANE_WIDTH = number(1.5, 10.0, lo_open=True)
OBSTACLE_S = number(0.0, 1000.0, lo_open=True)


TURN_OPTIONS = (  # option, old spelling, type, metavar, default (None: required), help
    ("--road-width-m", "--road-width", ROAD_WIDTH, "W", None, "kerb to kerb [m]"),
    ("--lanes-each-way", None, LANES, "N", None, "lanes in each direction"),
    ("--min-turn-radius-m", "--radius", RADIUS, "R", "vehicle", "minimum turn radius [m]"),
    ("--vehicle-length-m", "--vehicle-length", LENGTH, "L", "vehicle", "[m]"),
    ("--vehicle-width-m", "--vehicle-width", WIDTH, "B", "vehicle", "[m]"),
    ("--wheelbase-m", "--wheelbase", WHEELBASE, "WB", "vehicle", "[m]"),
    ("--rear-overhang-m", "--rear-overhang", OVERHANG, "O", "vehicle", "[m]"),
    ("--space-ahead-m", None, SPACE, "A", 30.0, "free road ahead of the rear axle [m]"),
    ("--space-behind-m", None, SPACE, "B", 10.0, "free road behind the rear axle [m]"),
)
"""The turnaround's numeric options; "vehicle": the config's ``vehicle`` section."""

LANE_CHANGE_OPTIONS = (
    ("--speed-mps", "--speed", SPEED, "V", None, "[m/s], at most --max-speed-mps"),
    ("--lane-width-m", "--lane-width", LANE_WIDTH, "W", None, "[m]"),
)
LANE_CHANGE_LIMITS = (
    ("--max-speed-mps", None, SPEED, "V", "vehicle", "the vehicle's speed limit [m/s]"),
)

VEHICLE_FIELDS = {"min_turn_radius_m": "min_turn_radius_m", "vehicle_length_m": "length_m",
                  "vehicle_width_m": "width_m", "wheelbase_m": "wheelbase_m",
                  "rear_overhang_m": "rear_overhang_m", "max_speed_mps": "max_speed_mps"}
"""Vehicle options (their ``args`` names) -> the ``VehicleParams`` fields they override."""


def _add_numbers(p: argparse.ArgumentParser, options: tuple) -> None:
    for new, old, kind, metavar, default, text in options:
        shown = "required" if default is None else (
            "default: the config's vehicle" if default == "vehicle" else f"default {default:g}")
        option(p, new, old=old, type=kind, metavar=metavar, required=default is None,
               default=None if default == "vehicle" else default,
               help=f"{text} ({kind.range_text}; {shown})")


def _add_config(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="config YAML (partial): the vehicle and the lane_change / turnaround "
                        "sections")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="config override, e.g. vehicle.max_speed_mps=25 (repeatable)")


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="maneuver_command", metavar="KIND")
    sub.required = True
    t = sub.add_parser("turnaround", help="U-turn or multi-point turn on a straight road")
    _add_numbers(t, TURN_OPTIONS)
    _add_config(t)
    t.add_argument("--json", action="store_true", help="one JSON document on stdout")
    t.add_argument("--plot", metavar="OUT.png", help="write a figure of the maneuver")
    t.set_defaults(func=_turnaround)
    lc = sub.add_parser("lane-change", help="lane change to the adjacent lane on a straight road")
    _add_numbers(lc, LANE_CHANGE_OPTIONS)
    lc.add_argument("--direction", choices=("left", "right"), required=True)
    option(lc, "--obstacle-s-m", old="--obstacle-s", type=OBSTACLE_S, default=None, metavar="S",
           help=f"a parked car in the current lane, S metres ahead "
                f"({OBSTACLE_S.range_text}; default none)")
    _add_numbers(lc, LANE_CHANGE_LIMITS)
    _add_config(lc)
    lc.add_argument("--solver", choices=("ipopt", "fatrop"), default=None,
                    help="NLP solver (default: lane_change.solver of the config, ipopt)")
    lc.add_argument("--json", action="store_true", help="one JSON document on stdout")
    lc.add_argument("--plot", metavar="OUT.png", help="write a figure of the maneuver")
    lc.set_defaults(func=_lane_change)


def _err(msg: str) -> None:
    print(f"ssti-plan maneuver: {msg}", file=sys.stderr)


def _plot_path(args: argparse.Namespace):
    return output_file(args.plot, "--plot", PLOT_FORMATS) if args.plot else None


def _infeasible(doc: dict[str, Any], message: str) -> int:
    """Exit 4: the reason on stderr; the JSON document gets the ``error`` object."""
    _err(message)
    doc["error"] = CliError(message, code=EXIT_INFEASIBLE, type="infeasible").to_json()
    return EXIT_INFEASIBLE


def _config(args: argparse.Namespace):
    """The effective config of ``--config`` and ``--set``."""
    from ssti_plan.config import load_config

    check_config_file(args.config)
    return load_config(args.config, args.set or None).config


def _vehicle(args: argparse.Namespace, cfg):
    """The config's vehicle with the vehicle options given on the command line."""
    from dataclasses import replace

    from ssti_plan.config.adapters import vehicle_params

    given = {field: getattr(args, name) for name, field in VEHICLE_FIELDS.items()
             if getattr(args, name, None) is not None}
    return replace(vehicle_params(cfg), **given)


def _turnaround(args: argparse.Namespace) -> int:
    from maneuvers import Road, plan_turnaround
    from ssti_plan.config.adapters import turnaround_config
    from ssti_plan.schemas import turnaround_out

    plot = _plot_path(args)
    cfg = _config(args)
    try:
        vehicle = _vehicle(args, cfg)
        road = Road(args.road_width_m, args.lanes_each_way, args.space_ahead_m,
                    args.space_behind_m)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    res = plan_turnaround(road, vehicle, turnaround_config(cfg))
    tr = res.trajectory
    doc: dict[str, Any] = turnaround_out(res, vehicle).model_dump(mode="json")
    if plot is not None:
        from ssti_plan.plotting.maneuver import plot_turnaround

        with writing(plot, "--plot"):
            plot_turnaround(res, road, vehicle, plot)
    code = EXIT_OK if res.feasible else _infeasible(doc, f"no turnaround: {res.reason}")
    if args.json:
        print(json.dumps(doc))
    elif res.feasible:
        print(f"{res.kind.value}: {res.cusps} cusps (lower bound {res.moves_lower_bound} moves), "
              f"{doc['length_m']:.2f} m, {tr.duration_s:.1f} s, solved in {res.solve_time_s:.3f} s")
    return code


def _lane_change(args: argparse.Namespace) -> int:
    from maneuvers import plan_lane_change
    from ssti_plan.config.adapters import lane_change_config
    from ssti_plan.schemas import lane_change_out

    plot = _plot_path(args)
    cfg = _config(args)
    try:
        vehicle = _vehicle(args, cfg)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc), field="--max-speed-mps") from None
    if args.speed_mps > vehicle.max_speed_mps:
        raise CliError(f"--speed-mps {args.speed_mps:g} exceeds the vehicle's max speed "
                       f"{vehicle.max_speed_mps:g} m/s (--max-speed-mps or "
                       "vehicle.max_speed_mps)", field="--speed-mps")
    plan = plan_lane_change(args.speed_mps, args.lane_width_m, args.direction,
                            obstacle_s_m=args.obstacle_s_m, vehicle=vehicle,
                            config=lane_change_config(cfg), solver=args.solver)
    res = plan.result
    doc: dict[str, Any] = lane_change_out(plan).model_dump(mode="json")
    if plot is not None:
        from ssti_plan.plotting.maneuver import plot_lane_change

        with writing(plot, "--plot"):
            plot_lane_change(plan, vehicle, plot)
    code = EXIT_OK if plan.feasible else _infeasible(
        doc, f"no lane change: {res.status.value}: {res.message}")
    if args.json:
        print(json.dumps(doc))
    elif plan.feasible:
        print(f"lane change {args.direction}: {plan.length_m:.1f} m in {plan.duration_s:.1f} s, "
              f"max lat accel {plan.max_lat_accel_mps2:.2f} m/s^2, max lat jerk "
              f"{plan.max_lat_jerk_mps3:.2f} m/s^3, solved in {res.solve_time_s * 1e3:.1f} ms")
    return code
