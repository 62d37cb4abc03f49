"""The reroute (decision 7): a new route from the ego's pose to the same destination with the
blocked points excluded, its MLR and its drive plan."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rndf import LaneId, WaypointId
from ssti_plan.cim import RerouteRequest
from ssti_plan.drive_plan import DrivePlan, DrivePlanner, PlanError
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.routing import Exclusion, NoRoute, Pose, Route, RoutePlanner
from ssti_plan.routing.locate import LocateError


@dataclass(frozen=True, eq=False)
class Reroute:
    """The outcome of a reroute: ``success``; the new ``route``, ``mlr`` and ``plan`` (None on
    failure); ``exclusion`` used; ``message``; ``query_s`` the routing time [s];
    ``no_route``: the routing's answer when it placed the pose on a lane and found no route
    through the graph with the exclusions (the goal cannot be reached from here: end the
    mission); a pose that could not be placed is a failure without ``no_route``."""

    success: bool
    route: Route | None
    mlr: MultiLaneRoute | None
    plan: DrivePlan | None
    exclusion: Exclusion
    message: str = ""
    query_s: float = 0.0
    no_route: NoRoute | None = None

    @property
    def unreachable(self) -> bool:
        return self.no_route is not None


def reroute(routes: RoutePlanner, paths: DrivePlanner, checkpoints: Sequence[int],
            first_checkpoint: int, pose: Pose, request: RerouteRequest,
            previous: Exclusion | None = None, blockage: Any = None,
            clearance_m: float = 1.3) -> Reroute:
    """Route from ``pose`` through ``checkpoints[first_checkpoint:]`` avoiding the request's
    waypoints (and those excluded before, ``previous``). ``blockage``: the blockage's shape
    (shapely, map frame); a new route whose path comes within ``clearance_m`` of it (half the
    car and a margin) has the step it passes there cut too, and is planned again, at most
    ``MAX_CUTS`` times (a closure standing in an intersection also blocks the turns through
    it)."""
    out = _reroute(routes, paths, checkpoints, first_checkpoint, pose, request, previous)
    for _ in range(MAX_CUTS if blockage is not None else 0):
        if not out.success or out.plan is None or out.route is None:
            break
        step = _step_through(routes, out, blockage, clearance_m)
        if step is None:
            break
        out = _reroute(routes, paths, checkpoints, first_checkpoint, pose, request,
                       out.exclusion | Exclusion(edges=frozenset({step})))
        if not out.success:
            break
    return out


#: how many steps through the blockage a reroute cuts before giving up on a route
MAX_CUTS = 3
#: the first metres of a new plan (where the car stands) are not checked against the
#: blockage [m]
START_SKIP_M = 6.0


def _step_through(routes: RoutePlanner, out: Reroute, blockage: Any, clearance_m: float
                  ) -> tuple[WaypointId, WaypointId] | None:
    """The route step nearest where the new plan's path passes within ``clearance_m`` of the
    blockage (None: it stays clear)."""
    import shapely

    assert out.plan is not None and out.route is not None
    zone = shapely.buffer(blockage, clearance_m)
    shapely.prepare(zone)
    hit = None
    for k, run in enumerate(out.plan.runs):
        pts = shapely.points(np.column_stack([run.path.x_m, run.path.y_m]))
        inside = np.flatnonzero(shapely.contains(zone, pts))
        if k == 0:  # where the car stands now is not a step it could still avoid
            inside = inside[np.asarray(run.path.s_m)[inside] > START_SKIP_M]
        if len(inside):
            hit = (float(run.path.x_m[inside[0]]), float(run.path.y_m[inside[0]]))
            break
    if hit is None:
        return None
    net = routes.network
    best, best_d = None, np.inf
    for leg in out.route.legs:
        for a, b in zip(leg.nodes, leg.nodes[1:], strict=False):
            pa, pb = net.waypoint(a), net.waypoint(b)
            d = shapely.LineString([(pa.x_m, pa.y_m), (pb.x_m, pb.y_m)]).distance(
                shapely.Point(hit))
            if d < best_d:
                best, best_d = (a, b), d
    return best


def _reroute(routes: RoutePlanner, paths: DrivePlanner, checkpoints: Sequence[int],
             first_checkpoint: int, pose: Pose, request: RerouteRequest,
             previous: Exclusion | None = None) -> Reroute:
    excl = Exclusion.of(*request.waypoints)
    if previous is not None:
        excl = excl | previous
    try:
        routes.locator.locate(pose.x_m, pose.y_m, pose.yaw_rad)
    except LocateError as exc:
        return Reroute(False, None, None, None, excl, f"the car's pose is on no lane: {exc}")
    try:
        route = routes.mission(list(checkpoints), start=pose, exclude=excl,
                               first_checkpoint=first_checkpoint)
    except NoRoute as exc:
        # excluding the first waypoint past the blockage also closes the entries into it from
        # other roads (a closure just before an intersection): cut only the lane's step
        # across the blockage instead, the intersections on both sides staying usable
        alt = _cut_instead(routes, request, previous)
        try:
            if alt is None:
                raise exc
            route = routes.mission(list(checkpoints), start=pose, exclude=alt,
                                   first_checkpoint=first_checkpoint)
            excl = alt
        except NoRoute:
            return Reroute(False, None, None, None, excl,
                           f"no route around the blockage: {exc}", no_route=exc)
        except (LocateError, ValueError) as exc2:
            return Reroute(False, None, None, None, excl,
                           f"no route around the blockage: {exc2}")
    except (LocateError, ValueError) as exc:
        return Reroute(False, None, None, None, excl, f"no route around the blockage: {exc}")
    try:
        # the plan starts where the car is (beside the lane or at an angle after a turn)
        plan = paths.plan(route, start_xy_yaw=(pose.x_m, pose.y_m, pose.yaw_rad))
    except PlanError as exc:
        return Reroute(False, route, None, None, excl, f"the new route cannot be driven: {exc}")
    mlr = MultiLaneRoute.build(routes.graph, route, start_xy=(pose.x_m, pose.y_m))
    return Reroute(True, route, mlr, plan, excl,
                   f"new route {route.length_m:.0f} m excluding {', '.join(excl.names())}",
                   route.query_s)


def _cut_instead(routes: RoutePlanner, request: RerouteRequest,
                 previous: Exclusion | None) -> Exclusion | None:
    """The request with, on each blocked lane, its first excluded waypoint (the one just past
    the blockage) kept usable and the step into it from the waypoint before cut instead;
    None when no lane has a waypoint before it."""
    by_lane: dict[tuple[int, int], list[WaypointId]] = {}
    for w in request.waypoints:
        by_lane.setdefault((w.a, w.b), []).append(w)
    keep: list[WaypointId] = []
    edges: set[tuple[WaypointId, WaypointId]] = set()
    for (a, b), wps in by_lane.items():
        try:
            poly = routes.graph.lanes.polyline(LaneId(a, b))
            first = min(wps, key=poly.index_of)
            i = poly.index_of(first)
        except KeyError:
            keep.extend(wps)
            continue
        if i == 0:
            keep.extend(wps)
            continue
        edges.add((poly.ids[i - 1], first))
        keep.extend(w for w in wps if w != first)
    if not edges:
        return None
    excl = Exclusion(frozenset(keep), (), frozenset(edges))
    return excl if previous is None else excl | previous
