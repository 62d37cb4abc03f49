"""``ssti-plan map info|check|plot|export``: inspect, validate, draw and export RNDF/MDF maps
(and Lanelet2 ``.osm`` / CommonRoad ``.xml`` maps, read through :mod:`ssti_plan.interop`).

FILE may be a path or the name of a built-in map (``rndf.builtin_names()``: darpa_sample,
darpa_sample_mdf, ucfe, ucfe_mdf_1..3). Parse errors exit 2 with ``FILE:LINE: message`` on
stderr. A FILE path must be a regular file of at most 64 MiB (``MAX_MAP_BYTES``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_OK
from ssti_plan.cli.checks import (
    MAX_MAP_BYTES,
    PLOT_FORMATS,
    kind_of,
    load_map,
    number,
    option,
    output_file,
    read_input,
    writing,
)
from ssti_plan.cli.errors import CliError, as_cli_error

NAME = "map"
HELP = "inspect, check, plot and export RNDF/MDF maps"


LANE_WIDTH = number(1.5, 10.0, lo_open=True)
"""``--lane-width-m``: the range of the config's ``map.default_lane_width_m``."""


def register(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="map_command", metavar="ACTION")
    sub.required = True

    info = sub.add_parser("info", help="element counts and warnings of RNDF/MDF files")
    info.add_argument("files", nargs="+", metavar="FILE", help="RNDF/MDF path or built-in name")
    info.add_argument("--strict", action="store_true", help="treat tolerated deviations as errors")
    info.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    info.set_defaults(func=_info)

    check = sub.add_parser("check", help="validate a mission (MDF) against its map (RNDF)")
    check.add_argument("rndf", metavar="RNDF")
    check.add_argument("mdf", metavar="MDF")
    check.add_argument("--strict", action="store_true", help="parse strictly; warnings fail")
    check.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    check.set_defaults(func=_check)

    plot = sub.add_parser("plot", help="draw the map to an image")
    plot.add_argument("file", metavar="FILE")
    plot.add_argument("-o", "--output", required=True, metavar="OUT.png")
    option(plot, "--lane-width-m", old="--lane-width", type=LANE_WIDTH, default=None,
           metavar="M", help="default lane width [m] where the file gives none")
    plot.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    plot.set_defaults(func=_plot)

    export = sub.add_parser("export", help="export the map as GeoJSON")
    export.add_argument("file", metavar="FILE")
    export.add_argument("-o", "--output", required=True, metavar="OUT.geojson")
    export.add_argument("--frame", choices=("wgs84", "local"), default="wgs84",
                        help="WGS84 lon/lat (default, as GeoJSON requires) or local metres")
    option(export, "--lane-width-m", old="--lane-width", type=LANE_WIDTH, default=None,
           metavar="M", help="default lane width [m] where the file gives none")
    export.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    export.set_defaults(func=_export)


# ---------------------------------------------------------------------------- helpers


def _default_lane_width(args: argparse.Namespace) -> float:
    if getattr(args, "lane_width_m", None) is not None:
        return float(args.lane_width_m)
    from ssti_plan.config import default_config

    return float(default_config().map.default_lane_width_m)


def _strict(args: argparse.Namespace) -> bool:
    """``--strict``, or the config's ``map.strict``."""
    from ssti_plan.config import default_config

    return bool(args.strict) or bool(default_config().map.strict)


def _warnings_json(ws) -> list[dict[str, Any]]:
    return [w.to_json() for w in ws]


def info_record(obj) -> dict[str, Any]:
    """The ``map info`` JSON object of a parsed RNDF (``ssti_plan.schemas.MapInfoOut``, as the
    service's ``GET /api/maps/{id}`` without the id) or MDF (without the ``file`` key)."""
    import rndf

    if isinstance(obj, rndf.RoadNetwork):  # the service's map answer (without the id)
        from ssti_plan.schemas import map_info_out

        return map_info_out(obj).model_dump(mode="json")
    return {
        "name": obj.name,
        "rndf": obj.rndf_name,
        "checkpoints": list(obj.checkpoints),
        "speed_limits": [
            {"id": s.id, "min_mph": s.min_mph, "max_mph": s.max_mph} for s in obj.speed_limits
        ],
        "warnings": _warnings_json(obj.warnings),
    }


def imported_record(file: str) -> dict[str, Any] | None:
    """The ``map info`` JSON object of a Lanelet2 or CommonRoad file (None for another file):
    the RNDF counts plus the lanes with their neighbours, stops and speed limits."""
    from ssti_plan.interop import MissingExtraError, map_format
    from ssti_plan.interop.summary import summary

    if not Path(file).is_file() or map_format(file) is None:
        return None
    read_input(file, "map file", MAX_MAP_BYTES, "FILE", keep=False)
    try:
        rec = summary(file)
    except MissingExtraError as exc:
        raise CliError(f"{file}: {exc}", type="missing_dependency", file=file,
                       field="FILE") from None
    # one vocabulary: wall times in seconds (interop.summary reports milliseconds)
    return {(k if k != "load_ms" else "load_s"): (v if k != "load_ms" else round(v / 1e3, 6))
            for k, v in rec.items()}


def _print_imported(file: str, rec: dict[str, Any]) -> None:
    print(f"{file}: {rec['format']} map {rec['name']!r} ({rec['projection']})")
    for key in ("lanelets", "lanes", "segments", "exits", "lane_changes", "opposing_pairs",
                "stops", "zones", "checkpoints", "load_s"):
        print(f"  {key:17s} {rec[key]}")
    print(f"  {'stops_by_reason':17s} " + (", ".join(
        f"{k} {v}" for k, v in sorted(rec["stops_by_reason"].items())) or "none"))
    print(f"  {'speed_limits_mps':17s} " + (", ".join(
        f"{v:g}" for v in rec["speed_limits_distinct_mps"]) or "none"))
    print("  lanes (lane = lanelet: left / right neighbours, * = lane change allowed; "
          "opposing; stops):")
    for la in rec["lane_list"]:
        def nb(side: str, la: dict[str, Any] = la) -> str:
            n = la[side]
            return "-" if n is None else n["lane"] + ("*" if n["change"] else "")
        opp = ",".join(la["opposing"]) or "-"
        stops = ",".join(f"{s['waypoint']}:{s['reason']}" for s in la["stops"]) or "-"
        print(f"    {la['lane']:>7s} = {la['lanelet']:<21s} L {nb('left'):<8s} "
              f"R {nb('right'):<8s} opp {opp:<14s} stops {stops}")
    print(f"  warnings          {len(rec['warnings'])}")


def _print_text(file: str, obj, rec: dict[str, Any]) -> None:
    import rndf

    if isinstance(obj, rndf.RoadNetwork):
        print(f"{file}: RNDF {rec['name']!r} ({obj.frame.describe()})")
        for key in ("segments", "lanes", "waypoints", "zones", "spots", "perimeter_points",
                    "exits", "stops", "checkpoints", "lanes_with_width"):
            print(f"  {key:17s} {rec[key]}")
    else:
        print(f"{file}: MDF {rec['name']!r} for RNDF {rec['rndf']!r}")
        print(f"  checkpoints       {len(rec['checkpoints'])} "
              f"({len(set(rec['checkpoints']))} distinct): "
              + " ".join(str(c) for c in rec["checkpoints"]))
        print(f"  speed_limits      {len(rec['speed_limits'])}")
    print(f"  warnings          {len(rec['warnings'])}")
    for w in obj.warnings:
        print(w.format(file), file=sys.stderr)


# ---------------------------------------------------------------------------- commands


def _info(args: argparse.Namespace) -> int:
    results: list[dict[str, Any]] = []
    status = EXIT_OK
    strict = _strict(args)
    for f in args.files:
        try:
            imp = imported_record(f)
            if imp is not None:
                if not args.json:
                    _print_imported(f, imp)
                results.append({"file": f, **imp})
                continue
            obj = load_map(f, strict=strict, field="FILE")
        except Exception as exc:
            err = as_cli_error(exc)
            if err is None or len(args.files) == 1:
                raise  # one file: main reports it (a bug stays a bug)
            print(err.message if err.plain else f"ssti-plan map: {err.message}", file=sys.stderr)
            results.append({"file": f, "error": err.to_json()})
            status = EXIT_BAD_INPUT
            continue
        rec = info_record(obj)
        if not args.json:
            _print_text(f, obj, rec)
        results.append({"file": f, **rec})
    if args.json:
        doc: Any = results if len(args.files) > 1 else {
            k: v for k, v in results[0].items() if k != "file"}
        print(json.dumps(doc, indent=2))
    return status


def _typed(obj, want: type, name: str, field: str):
    """``obj`` when it is a ``want`` (RNDF or MDF), else a bad-file error naming it."""
    import rndf

    if not isinstance(obj, want):
        expected = "an RNDF" if want is rndf.RoadNetwork else "an MDF"
        raise CliError(f"{name}: is {kind_of(obj)}, expected {expected} as {field}",
                       type="bad_file", file=name, field=field)
    return obj


def _check(args: argparse.Namespace) -> int:
    import rndf

    strict = _strict(args)
    context = {"rndf": args.rndf, "mdf": args.mdf, "ok": False}
    try:
        net = _typed(load_map(args.rndf, strict=strict, field="RNDF"), rndf.RoadNetwork,
                     args.rndf, "RNDF")
        mission = _typed(load_map(args.mdf, strict=strict, field="MDF"), rndf.Mission,
                         args.mdf, "MDF")
        result = rndf.check_mission(net, mission, strict=strict)
    except Exception as exc:
        err = as_cli_error(exc)
        if err is None:
            raise
        err.context.update(context)
        raise err from None
    for p in result.errors:
        print(f"{args.mdf}:{p.line}: error[{p.code}]: {p.message}", file=sys.stderr)
    for p in result.warnings:
        print(f"{args.mdf}:{p.line}: warning[{p.code}]: {p.message}", file=sys.stderr)
    if args.json:
        doc: dict[str, Any] = {
            **context, "ok": result.ok,
            "checkpoints": len(mission.checkpoints),
            "errors": _warnings_json(result.errors),
            "warnings": _warnings_json(result.warnings),
        }
        if not result.ok:
            first = result.errors[0]
            doc["error"] = CliError(
                f"{len(result.errors)} error(s) in the mission, first: {first.message}",
                type="mission_check", file=args.mdf, line=first.line or None).to_json()
        print(json.dumps(doc, indent=2))
    else:
        verdict = "ok" if result.ok else f"{len(result.errors)} error(s)"
        print(f"{args.mdf} against {args.rndf}: {verdict}, {len(result.warnings)} warning(s)")
    return EXIT_OK if result.ok else EXIT_BAD_INPUT


def _network(args: argparse.Namespace):
    import rndf

    return _typed(load_map(args.file, field="FILE"), rndf.RoadNetwork, args.file, "FILE")


def _plot(args: argparse.Namespace) -> int:
    out = output_file(args.output, "--output", PLOT_FORMATS)
    width = _default_lane_width(args)
    net = _network(args)
    from ssti_plan.plotting.map import plot_network

    with writing(out, "--output"):
        path = plot_network(net, out, default_lane_width_m=width)
    print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print(json.dumps({"file": args.file, "output": str(path)}))
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    from rndf.geojson import to_geojson

    out = output_file(args.output, "--output")
    width = _default_lane_width(args)
    net = _network(args)
    try:
        doc = to_geojson(net, frame=args.frame, default_lane_width_m=width)
    except ValueError as exc:  # a local-metre map asked for WGS84
        if "frame" not in str(exc):
            raise
        raise CliError(str(exc), field="--frame") from None
    with writing(out, "--output"):
        out.write_text(json.dumps(doc) + "\n", encoding="utf-8")
    print(f"wrote {out} ({len(doc['features'])} features, frame {args.frame})", file=sys.stderr)
    if args.json:
        print(json.dumps({"file": args.file, "output": str(out), "frame": args.frame,
                          "features": len(doc["features"])}))
    return EXIT_OK
