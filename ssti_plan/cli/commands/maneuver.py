"""``ssti-plan maneuver turnaround|lane-change``: solve one maneuver and report it.

With ``--json`` stdout holds one JSON document (the keys of docs/maneuvers.md); exit 0 when
feasible, 4 when no maneuver exists (the reason on stderr and in the JSON), 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_OK

NAME = "maneuver"
HELP = "plan a turnaround (U-turn / K-point turn) or a lane change with the CasADi NMPC"


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="maneuver_command", metavar="KIND")
    sub.required = True
    t = sub.add_parser("turnaround", help="U-turn or multi-point turn on a straight road")
    t.add_argument("--road-width", type=float, required=True, metavar="W", help="kerb to kerb [m]")
    t.add_argument("--lanes-each-way", type=int, required=True, metavar="N")
    t.add_argument("--radius", type=float, required=True, metavar="R", help="minimum turn radius [m]")
    t.add_argument("--vehicle-length", type=float, default=None, metavar="L", help="[m]")
    t.add_argument("--vehicle-width", type=float, default=None, metavar="B", help="[m]")
    t.add_argument("--wheelbase", type=float, default=None, metavar="WB", help="[m]")
    t.add_argument("--rear-overhang", type=float, default=None, metavar="O", help="[m]")
    t.add_argument("--space-ahead-m", type=float, default=30.0, metavar="A",
                   help="free road ahead of the rear axle [m] (default 30)")
    t.add_argument("--space-behind-m", type=float, default=10.0, metavar="B",
                   help="free road behind the rear axle [m] (default 10)")
    t.add_argument("--json", action="store_true", help="one JSON document on stdout")
    t.add_argument("--plot", metavar="OUT.png", help="write a figure of the maneuver")
    t.set_defaults(func=_turnaround)
    lc = sub.add_parser("lane-change", help="lane change to the adjacent lane on a straight road")
    lc.add_argument("--speed", type=float, required=True, metavar="V", help="[m/s]")
    lc.add_argument("--lane-width", type=float, required=True, metavar="W", help="[m]")
    lc.add_argument("--direction", choices=("left", "right"), required=True)
    lc.add_argument("--obstacle-s", type=float, default=None, metavar="S",
                    help="a parked car in the current lane, S metres ahead")
    lc.add_argument("--max-speed-mps", type=float, default=35.0,
                    help="the vehicle's speed limit [m/s] (default 35)")
    lc.add_argument("--solver", choices=("ipopt", "fatrop"), default="ipopt")
    lc.add_argument("--json", action="store_true", help="one JSON document on stdout")
    lc.add_argument("--plot", metavar="OUT.png", help="write a figure of the maneuver")
    lc.set_defaults(func=_lane_change)


def _num(x: float) -> float | None:
    """JSON-safe float (NaN/inf -> null)."""
    return float(x) if math.isfinite(float(x)) else None


def _err(msg: str) -> None:
    print(f"ssti-plan maneuver: {msg}", file=sys.stderr)


def _turnaround(args: argparse.Namespace) -> int:
    from maneuvers import Road, VehicleParams, plan_turnaround

    overrides = {
        "length_m": args.vehicle_length, "width_m": args.vehicle_width,
        "wheelbase_m": args.wheelbase, "rear_overhang_m": args.rear_overhang,
        "min_turn_radius_m": args.radius,
    }
    try:
        vehicle = VehicleParams(**{k: v for k, v in overrides.items() if v is not None})
        road = Road(args.road_width, args.lanes_each_way, args.space_ahead_m, args.space_behind_m)
    except (TypeError, ValueError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    res = plan_turnaround(road, vehicle)
    tr = res.trajectory
    doc: dict[str, Any] = {
        "kind": res.kind.value,
        "feasible": res.feasible,
        "cusps": res.cusps,
        "moves_lower_bound": res.moves_lower_bound,
        "length_m": _num(tr.length_m) if tr is not None else None,
        "solve_time_s": res.solve_time_s,
        "vehicle": vehicle.summary(),
        "trajectory": tr.to_list() if tr is not None else [],
        "status": res.result.status.value,
        "u_turn_tried": res.u_turn_tried,
        "opposing_distance_m": res.opposing_distance_m,
        "phases_tried": [a.n_phases for a in res.attempts],
        "reason": res.reason,
    }
    if args.plot:
        from ssti_plan.plotting.maneuver import plot_turnaround

        plot_turnaround(res, road, vehicle, args.plot)
    if args.json:
        print(json.dumps(doc))
    elif res.feasible:
        print(f"{res.kind.value}: {res.cusps} cusps (lower bound {res.moves_lower_bound} moves), "
              f"{doc['length_m']:.2f} m, {tr.duration_s:.1f} s, solved in {res.solve_time_s:.3f} s")
    if not res.feasible:
        _err(f"no turnaround: {res.reason}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _lane_change(args: argparse.Namespace) -> int:
    from maneuvers import VehicleParams, plan_lane_change

    try:
        vehicle = VehicleParams(max_speed_mps=args.max_speed_mps)
    except (TypeError, ValueError) as exc:
        _err(str(exc))
        return EXIT_BAD_INPUT
    bad = [n for n in ("speed", "lane_width") if not (math.isfinite(getattr(args, n))
                                                      and getattr(args, n) > 0)]
    if bad:
        _err(f"--{bad[0].replace('_', '-')} must be finite and > 0")
        return EXIT_BAD_INPUT
    if args.speed > vehicle.max_speed_mps:
        _err(f"--speed {args.speed} exceeds --max-speed-mps {vehicle.max_speed_mps}")
        return EXIT_BAD_INPUT
    plan = plan_lane_change(args.speed, args.lane_width, args.direction,
                            obstacle_s_m=args.obstacle_s, vehicle=vehicle, solver=args.solver)
    res = plan.result
    doc: dict[str, Any] = {
        "feasible": plan.feasible,
        "length_m": _num(plan.length_m),
        "duration_s": _num(plan.duration_s),
        "max_lat_accel_mps2": _num(plan.max_lat_accel_mps2),
        "max_lat_jerk_mps3": _num(plan.max_lat_jerk_mps3),
        "solve_time_s": res.solve_time_s,
        "trajectory": res.trajectory.to_list() if res.trajectory is not None else [],
        "status": res.status.value,
        "iterations": res.iterations,
        "comfortable_length_m": _num(plan.lengths.comfortable_m) if plan.lengths else None,
        "minimal_length_m": _num(plan.lengths.minimal_m) if plan.lengths else None,
        "target_offset_m": plan.target_offset_m,
        "message": res.message,
    }
    if args.plot:
        from ssti_plan.plotting.maneuver import plot_lane_change

        plot_lane_change(plan, vehicle, args.plot)
    if args.json:
        print(json.dumps(doc))
    elif plan.feasible:
        print(f"lane change {args.direction}: {plan.length_m:.1f} m in {plan.duration_s:.1f} s, "
              f"max lat accel {plan.max_lat_accel_mps2:.2f} m/s^2, max lat jerk "
              f"{plan.max_lat_jerk_mps3:.2f} m/s^3, solved in {res.solve_time_s * 1e3:.1f} ms")
    if not plan.feasible:
        _err(f"no lane change: {res.status.value}: {res.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK
