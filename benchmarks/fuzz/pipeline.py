"""One input through the whole map pipeline (parse, tolerant and strict, and the writer round
trip; the Planner's map, mission, routes and MLR; the drive plan) and the classifier of its
outcome (accepted, parse, typed, FAILURE)."""

from __future__ import annotations

import dataclasses
import hashlib
import random
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.fuzz.inputs import MAX_DRIVE_LEGS, REPO, FuzzInput


# ---- the pipeline and the classifier --------------------------------------------------------
def typed_errors() -> tuple[type[BaseException], ...]:
    """The errors a caller of the Planner API may see for bad input: a rejection with one of
    these is not a failure.

    The campaign drives the pipeline through the Planner, whose contract is one boundary error:
    ``ssti_plan.PlannerError`` (a bad map, mission, route or drive request, naming the field)
    and ``ConfigError``; "no route" is an answer (``RouteOutcome.ok`` False), counted as
    typed:NoRoute. ``rndf.ParseError`` is its own outcome class. Anything else escaping the
    Planner (the routing ``NoRoute`` or ``LocateError``, ``PlanError``, ``PathError``, ...)
    would be a 500 in the service and a traceback in the CLI, so it is a FAILURE here.
    """
    from ssti_plan.api import PlannerError
    from ssti_plan.config.loader import ConfigError

    return (PlannerError, ConfigError)


class Probe:
    """What a stage function tells the classifier: the stage it is in, and notes. The stage
    is mirrored into the worker's shared buffer, so a HANG names the stage it hung in."""

    def __init__(self, buf: Any = None) -> None:
        self._buf = buf
        self.notes: dict[str, Any] = {}
        self.stage = "start"

    @property
    def stage(self) -> str:
        return self._stage

    @stage.setter
    def stage(self, value: str) -> None:
        self._stage = value
        if self._buf is not None:
            self._buf.value = value.encode()[:63]


class Violation(Exception):  # noqa: N818 - a broken contract, counted as a FAILURE
    """A pipeline contract that does not hold (no exception of the code itself)."""


_WORKER_CACHE: dict[str, Any] = {}


def _planner() -> Any:
    from ssti_plan import Planner

    if "planner" not in _WORKER_CACHE:
        _WORKER_CACHE["planner"] = Planner()
    return _WORKER_CACHE["planner"]


def check_parse_error(exc: Exception, filename: str) -> None:
    line = getattr(exc, "line", None)
    if not (str(exc).startswith(f"{filename}:") and isinstance(line, int) and line >= 1
            and str(exc).startswith(f"{filename}:{line}:")):
        raise Violation(f"ParseError without FILE:LINE: {str(exc)[:200]!r}") from exc


def _parse_both(kind: str, text: str, filename: str, probe: Probe) -> Any:
    """Tolerant and strict parse; the tolerant result (ParseError propagates)."""
    import rndf

    fn = rndf.parse_rndf if kind == "rndf" else rndf.parse_mdf
    probe.stage = f"parse_{kind}_strict"
    try:
        strict = fn(text, filename=filename, strict=True)
    except rndf.ParseError as exc:
        check_parse_error(exc, filename)
        strict = None
    else:
        if strict.warnings:
            raise Violation(f"strict parse accepted with warnings: {strict.warnings[:2]}")
    probe.stage = f"parse_{kind}"
    try:
        obj = fn(text, filename=filename)
    except rndf.ParseError as exc:
        check_parse_error(exc, filename)
        if strict is not None:
            raise Violation("tolerant parse rejects what strict parse accepts") from exc
        raise
    probe.stage = f"write_{kind}"
    again = (rndf.parse_rndf(rndf.write_rndf(obj)) if kind == "rndf"
             else rndf.parse_mdf(rndf.write_mdf(obj)))
    if again != obj:
        raise Violation("parse(write(parse(f))) != parse(f)")
    return obj


def pipeline(inp: FuzzInput, probe: Probe) -> str:
    """parse -> Planner (map, mission, routes, MLR, pose route) -> drive plan -> one step.

    Returns "accepted", or "typed:NoRoute" when the route query finds no route. Raises
    whatever the code raises.
    """
    import rndf
    from ssti_plan.api import WorldState
    from ssti_plan.routing import Pose

    rng = random.Random(f"{inp.id}:{inp.seed}")
    if inp.target == "mdf":
        key = "net:" + hashlib.sha1((inp.rndf or "").encode()).hexdigest()
        if key not in _WORKER_CACHE:
            _WORKER_CACHE.clear()
            _WORKER_CACHE[key] = rndf.parse_rndf(inp.rndf or "", filename="base.rndf")
        net = _WORKER_CACHE[key]
        mission = _parse_both("mdf", inp.mdf or "", inp.filename, probe)
    else:
        net = _parse_both("rndf", inp.rndf or "", inp.filename, probe)
        mission = None
        if inp.mdf is not None:
            probe.stage = "parse_mdf"
            mission = rndf.parse_mdf(inp.mdf, filename=f"{inp.id}.mdf")
    p = _planner()
    probe.stage = "load_map"
    p.load_map(net)
    probe.stage = "load_mission"
    if mission is not None:
        p.load_mission(mission)
    else:
        cps = sorted({int(c.checkpoint_id) for c in net.checkpoints()})
        if cps:
            p.load_mission([rng.choice(cps) for _ in range(min(4, len(cps) + 1))])
    probe.stage = "route_planner"
    graph = p.routes.graph
    probe.stage = "route"
    if p.checkpoints:
        out = p.mission()
    else:
        if not graph.ids:
            probe.notes["empty_graph"] = True
            return "accepted"
        a, b = rng.choice(graph.ids), rng.choice(graph.ids)
        out = p.route(str(b), start=str(a))
    if not out.ok:
        probe.notes["no_route"] = out.reason
        return "typed:NoRoute"
    route = out.route
    probe.stage = "mlr"
    p.mlr(route)
    probe.stage = "drive_plan"
    short = dataclasses.replace(route, legs=route.legs[:MAX_DRIVE_LEGS])
    p.start_drive(short)
    probe.stage = "start_pose"
    x, y, yaw = p.start_pose()
    probe.stage = "step"
    p.step(WorldState(0.0, x, y, yaw, 0.0))
    probe.stage = "pose_route"
    goal = route.legs[0].nodes[-1]
    out2 = p.route(str(goal), start=Pose(x + 0.3, y - 0.2, yaw))
    if not out2.ok:
        probe.notes["pose_no_route"] = out2.reason
    return "accepted"


def _project_frame(tb: list[traceback.FrameSummary]) -> traceback.FrameSummary | None:
    """The innermost frame in the project's own code (rndf, ssti_plan, maneuvers,
    controllers), not in the campaign or a library."""
    for fr in reversed(tb):
        rel = rel_path(fr.filename)
        if rel.split("/")[0] in ("rndf", "ssti_plan", "maneuvers", "controllers"):
            return fr
    return None


def rel_path(path: str) -> str:
    try:
        return Path(path).resolve().relative_to(REPO).as_posix()
    except ValueError:
        return path


def _where(fr: traceback.FrameSummary | None) -> str:
    return "-" if fr is None else f"{rel_path(fr.filename)}:{fr.name}:{fr.lineno}"


def classify(stage: Callable[[FuzzInput, Probe], str], inp: FuzzInput,
             buf: Any = None) -> dict[str, Any]:
    """Run ``stage`` on ``inp`` and classify the outcome (see the module docstring)."""
    import rndf

    typed = typed_errors()
    probe = Probe(buf)
    t0 = time.perf_counter()
    res: dict[str, Any] = {"id": inp.id}
    try:
        result = stage(inp, probe)
        if isinstance(result, str) and result.startswith("typed:"):
            res.update(outcome="typed", error=result.split(":", 1)[1])
        else:
            res.update(outcome="accepted")
    except rndf.ParseError as exc:
        res.update(outcome="parse", error="ParseError", message=str(exc)[:300])
    except typed as exc:
        res.update(outcome="typed", error=type(exc).__name__, message=str(exc)[:300])
    except RecursionError as exc:
        res.update(_failure(exc))
    except BaseException as exc:  # noqa: BLE001 - everything else is the finding
        if isinstance(exc, KeyboardInterrupt):
            raise
        res.update(_failure(exc))
    res["stage"] = probe.stage
    res["elapsed_s"] = time.perf_counter() - t0
    if probe.notes:
        res["notes"] = {k: str(v)[:200] for k, v in probe.notes.items()}
    return res


def _failure(exc: BaseException) -> dict[str, Any]:
    tb = traceback.extract_tb(exc.__traceback__)
    cause = exc.__cause__ if isinstance(exc, Violation) else None
    name = type(exc).__name__
    if cause is not None:
        tb = traceback.extract_tb(cause.__traceback__) or tb
    last = tb[-1] if tb else None
    proj = _project_frame(tb)
    return {"outcome": "FAILURE", "error": name, "message": str(exc)[:300],
            "last_frame": _where(last), "where": _where(proj or last),
            "traceback": "".join(traceback.format_list(tb[-6:]))[-3000:]}
