"""The reroute (decision 7): a new route from the ego's pose to the same destination with the
blocked points excluded, its MLR and its drive plan."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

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
            previous: Exclusion | None = None) -> Reroute:
    """Route from ``pose`` through ``checkpoints[first_checkpoint:]`` avoiding the request's
    waypoints (and those excluded before, ``previous``)."""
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
        plan = paths.plan(route)
    except PlanError as exc:
        return Reroute(False, route, None, None, excl, f"the new route cannot be driven: {exc}")
    mlr = MultiLaneRoute.build(routes.graph, route)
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
