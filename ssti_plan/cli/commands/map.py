"""``ssti-plan map info|check|plot|export``: inspect, validate, draw and export RNDF/MDF maps.

FILE may be a path or the name of a built-in map (``rndf.builtin_names()``: darpa_sample,
darpa_sample_mdf, ucfe, ucfe_mdf_1..3). Parse errors exit 2 with ``FILE:LINE: message`` on
stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ssti_plan.cli import EXIT_BAD_INPUT, EXIT_OK

NAME = "map"
HELP = "inspect, check, plot and export RNDF/MDF maps"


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
    plot.add_argument("--lane-width", type=float, default=None, metavar="M",
                      help="default lane width [m] where the file gives none")
    plot.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    plot.set_defaults(func=_plot)

    export = sub.add_parser("export", help="export the map as GeoJSON")
    export.add_argument("file", metavar="FILE")
    export.add_argument("-o", "--output", required=True, metavar="OUT.geojson")
    export.add_argument("--frame", choices=("wgs84", "local"), default="wgs84",
                        help="WGS84 lon/lat (default, as GeoJSON requires) or local metres")
    export.add_argument("--lane-width", type=float, default=None, metavar="M",
                        help="default lane width [m] where the file gives none")
    export.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    export.set_defaults(func=_export)


# ---------------------------------------------------------------------------- helpers


def _default_lane_width(args: argparse.Namespace) -> float:
    if getattr(args, "lane_width", None) is not None:
        if not args.lane_width > 0:
            raise ValueError(f"--lane-width must be > 0, got {args.lane_width}")
        return float(args.lane_width)
    from ssti_plan.config import default_config

    return float(default_config().map.default_lane_width_m)


def _strict(args: argparse.Namespace) -> bool:
    """``--strict``, or the config's ``map.strict``."""
    from ssti_plan.config import default_config

    return bool(args.strict) or bool(default_config().map.strict)


def _load(name: str, strict: bool):
    """A path, else a built-in map name; ParseError otherwise."""
    import rndf

    path = Path(name)
    if path.exists():
        return rndf.load(path, strict=strict)
    if name in rndf.builtin_names():
        return rndf.load_builtin(name, strict=strict)
    raise rndf.ParseError(
        "no such file or built-in map", file=name, line=0, text=name,
        expected="a file path or one of " + ", ".join(rndf.builtin_names()), code="io_error",
    )


def _warnings_json(ws) -> list[dict[str, Any]]:
    return [w.to_json() for w in ws]


def info_record(obj) -> dict[str, Any]:
    """The ``map info`` JSON object of a parsed RNDF or MDF (without the ``file`` key)."""
    import rndf

    if isinstance(obj, rndf.RoadNetwork):
        c = obj.counts()
        return {
            "name": obj.name,
            "segments": c.segments,
            "lanes": c.lanes,
            "waypoints": c.waypoints,
            "zones": c.zones,
            "spots": c.spots,
            "perimeter_points": c.perimeter_points,
            "exits": c.exits,
            "stops": c.stops,
            "checkpoints": c.checkpoints,
            "lanes_with_width": c.lanes_with_width,
            "warnings": _warnings_json(obj.warnings),
        }
    return {
        "name": obj.name,
        "rndf": obj.rndf_name,
        "checkpoints": list(obj.checkpoints),
        "speed_limits": [
            {"id": s.id, "min_mph": s.min_mph, "max_mph": s.max_mph} for s in obj.speed_limits
        ],
        "warnings": _warnings_json(obj.warnings),
    }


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
    import rndf

    results: list[dict[str, Any]] = []
    status = EXIT_OK
    strict = _strict(args)
    for f in args.files:
        try:
            obj = _load(f, strict)
        except rndf.ParseError as e:
            print(str(e), file=sys.stderr)
            results.append({"file": f, "error": str(e)})
            status = EXIT_BAD_INPUT
            continue
        rec = info_record(obj)
        if not args.json:
            _print_text(f, obj, rec)
        results.append({"file": f, **rec})
    if args.json:
        if len(args.files) == 1:
            doc: Any = results[0]
            if "error" not in doc:
                doc = {k: v for k, v in doc.items() if k != "file"}
        else:
            doc = results
        print(json.dumps(doc, indent=2))
    return status


def _check(args: argparse.Namespace) -> int:
    import rndf

    try:
        strict = _strict(args)
        net = _load(args.rndf, strict)
        mission = _load(args.mdf, strict)
        if not isinstance(net, rndf.RoadNetwork):
            raise rndf.ParseError("expected an RNDF as the first argument, got an MDF",
                                  file=args.rndf, line=0, expected="an RNDF")
        if not isinstance(mission, rndf.Mission):
            raise rndf.ParseError("expected an MDF as the second argument, got an RNDF",
                                  file=args.mdf, line=0, expected="an MDF")
        result = rndf.check_mission(net, mission, strict=strict)
    except rndf.ParseError as e:
        print(str(e), file=sys.stderr)
        if args.json:
            print(json.dumps({"rndf": args.rndf, "mdf": args.mdf, "ok": False,
                              "error": str(e)}, indent=2))
        return EXIT_BAD_INPUT
    for p in result.errors:
        print(f"{args.mdf}:{p.line}: error[{p.code}]: {p.message}", file=sys.stderr)
    for p in result.warnings:
        print(f"{args.mdf}:{p.line}: warning[{p.code}]: {p.message}", file=sys.stderr)
    if args.json:
        print(json.dumps({
            "rndf": args.rndf, "mdf": args.mdf, "ok": result.ok,
            "checkpoints": len(mission.checkpoints),
            "errors": _warnings_json(result.errors),
            "warnings": _warnings_json(result.warnings),
        }, indent=2))
    else:
        verdict = "ok" if result.ok else f"{len(result.errors)} error(s)"
        print(f"{args.mdf} against {args.rndf}: {verdict}, {len(result.warnings)} warning(s)")
    return EXIT_OK if result.ok else EXIT_BAD_INPUT


def _network(args: argparse.Namespace):
    import rndf

    obj = _load(args.file, False)
    if not isinstance(obj, rndf.RoadNetwork):
        raise rndf.ParseError("this is an MDF; plot/export need an RNDF", file=args.file,
                              line=0, expected="an RNDF")
    return obj


def _plot(args: argparse.Namespace) -> int:
    import rndf

    try:
        width = _default_lane_width(args)
        net = _network(args)
    except (rndf.ParseError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return EXIT_BAD_INPUT
    from ssti_plan.plotting.map import plot_network

    path = plot_network(net, args.output, default_lane_width_m=width)
    print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print(json.dumps({"file": args.file, "output": str(path)}))
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    import rndf
    from rndf.geojson import to_geojson

    try:
        width = _default_lane_width(args)
        net = _network(args)
        doc = to_geojson(net, frame=args.frame, default_lane_width_m=width)
    except (rndf.ParseError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return EXIT_BAD_INPUT
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc) + "\n", encoding="utf-8")
    print(f"wrote {out} ({len(doc['features'])} features, frame {args.frame})", file=sys.stderr)
    if args.json:
        print(json.dumps({"file": args.file, "output": str(out), "frame": args.frame,
                          "features": len(doc["features"])}))
    return EXIT_OK
