"""A drive: a start and a goal on a map (waypoint ids or map points) turned into a scenario
the closed-loop simulator runs, and the replay of a finished run.

Points snap to the nearest lane waypoint (the start) or the nearest lane waypoint or
checkpoint (the goal) within :data:`~ssti_plan.service.limits.MAX_SNAP_M`; every refusal is a
:class:`PlannerError` naming the field (``start``, ``goal``, ``time_limit_s``), answered 422.
The simulator drives missions of checkpoints, so a goal that is no checkpoint gets one: the
run's map is the map with one more checkpoint there (:func:`with_checkpoint`, written into the
run's folder); the geometry, and so the local frame, are the map's own.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

import rndf
from rndf import Checkpoint, RoadNetwork, WaypointId
from ssti_plan.api import Planner, PlannerError, RouteOutcome
from ssti_plan.schemas import events_out
from ssti_plan.service import limits as L
from ssti_plan.service import models as M


@dataclass(frozen=True)
class Snapped:
    """Where a start or goal landed: the waypoint, its position, how far it is from the point
    asked for (0 for an id), and its checkpoint number (None: not a checkpoint)."""

    id: WaypointId
    x_m: float
    y_m: float
    snap_m: float
    checkpoint: int | None

    def out(self) -> M.SnappedOut:
        return M.SnappedOut(id=str(self.id), x_m=round(self.x_m, 3), y_m=round(self.y_m, 3),
                            snap_m=round(self.snap_m, 3), checkpoint=self.checkpoint)


def _checkpoints(net: RoadNetwork) -> dict[WaypointId, int]:
    out: dict[WaypointId, int] = {}
    for c in net.checkpoints():
        out.setdefault(c.waypoint_id, int(c.checkpoint_id))
    return out


def _lane_waypoints(net: RoadNetwork) -> list[WaypointId]:
    return [w.id for lane in net.lanes() for w in lane.waypoints]


def snap(net: RoadNetwork, where: str | M.PointIn, field: str) -> Snapped:
    """The start (``field == "start"``) or goal of a drive: a waypoint id checked against the
    map, or a map point snapped to the nearest allowed waypoint."""
    cps = _checkpoints(net)
    allowed = _lane_waypoints(net)
    what = "lane waypoint"
    if field == "goal":  # and the parking spots' checkpoints
        on_lanes = set(allowed)
        allowed += [w for w in cps if w not in on_lanes]
        what = "lane waypoint or checkpoint"
    if isinstance(where, str):
        try:
            wid = WaypointId.parse(where)
            w = net.waypoint(wid)
        except (KeyError, ValueError):
            raise PlannerError(f"{field}: no waypoint {where} in the map", field) from None
        if wid not in set(allowed):
            kind = ("a zone perimeter point" if wid.is_perimeter else "a parking-spot waypoint")
            raise PlannerError(f"{field}: {where} is {kind}; a drive's {field} is a {what}",
                               field)
        return Snapped(wid, w.x_m, w.y_m, 0.0, cps.get(wid))
    if not allowed:
        raise PlannerError(f"{field}: the map has no lane waypoints", field)
    xy = np.array([(net.waypoint(w).x_m, net.waypoint(w).y_m) for w in allowed])
    d = np.hypot(xy[:, 0] - where.x_m, xy[:, 1] - where.y_m)
    k = _best_of_ties(net, allowed, d, field)
    if d[k] > L.MAX_SNAP_M:
        raise PlannerError(
            f"{field}: the point ({where.x_m:.1f}, {where.y_m:.1f}) m is {d[k]:.1f} m from the "
            f"nearest {what} ({allowed[k]}); a point must be within {L.MAX_SNAP_M:g} m of one "
            "(off the map?)", field)
    wid = allowed[k]
    return Snapped(wid, float(xy[k, 0]), float(xy[k, 1]), float(d[k]), cps.get(wid))


TIE_M = 1e-3
"""Waypoints this close to the nearest one are as near [m] (lanelet maps join lanes at one
point: a lane's last waypoint is its successor's first)."""


def _best_of_ties(net: RoadNetwork, ids: list[WaypointId], d: np.ndarray, field: str) -> int:
    """The index of the nearest waypoint; among waypoints at the same place, for a start one
    that is not its lane's last (a drive starts where a lane goes on), for a goal one that is
    not its lane's first (it arrives along a lane)."""
    end = -1 if field == "start" else 0

    def at_end(i: int) -> bool | None:  # None: not a lane waypoint
        wid = ids[i]
        if not net.has_lane(wid.lane_id):
            return None
        return net.lane(wid.lane_id).waypoints[end].id == wid

    k = int(np.argmin(d))
    if at_end(k) is not True:
        return k
    for i in np.flatnonzero(d <= d[k] + TIE_M).tolist():
        if at_end(i) is False:
            return int(i)
    return k


def with_checkpoint(net: RoadNetwork, wid: WaypointId) -> tuple[RoadNetwork, int]:
    """The map with a new checkpoint (the next free number) at lane waypoint ``wid``."""
    number = max(_checkpoints(net).values(), default=0) + 1
    lane_id = wid.lane_id
    segments = tuple(
        replace(seg, lanes=tuple(
            replace(lane, checkpoints=(*lane.checkpoints, Checkpoint(number, wid)))
            if lane.id == lane_id else lane for lane in seg.lanes))
        for seg in net.segments)
    return replace(net, segments=segments), number


@dataclass(frozen=True)
class Drive:
    """A checked drive: where it starts and ends, its route, the scenario to simulate and, when
    the goal is no checkpoint of the map, the RNDF text of the run's map (and for a Lanelet2 or
    CommonRoad map the MDF text of the mission, which carries the map's speed limits)."""

    start: Snapped
    goal: Snapped
    outcome: RouteOutcome
    time_limit_s: float
    scenario: dict[str, Any]
    rndf_text: str | None
    mdf_text: str | None = None


def plan_drive(planner: Planner, map_ref: str, body: M.DriveIn, imported: Any = None) -> Drive:
    """Check a drive request on the map loaded in ``planner`` (call under its lock):
    ``map_ref`` is what the scenario names as its map when the goal is a checkpoint;
    ``imported``: the Lanelet2 / CommonRoad map the network came from (None for an RNDF)."""
    net = planner.network
    assert net is not None
    start = snap(net, body.start, "start")
    goal = snap(net, body.goal, "goal")
    if start.id == goal.id:
        raise PlannerError(f"goal: {goal.id} is the start; give a goal elsewhere", "goal")
    out = planner.route(str(goal.id), str(start.id))
    if not out.ok or out.route is None:
        raise NoRoute(f"goal: no route from {start.id} to {goal.id}: {out.reason}")
    route = out.route
    if route.length_m > L.MAX_DRIVE_ROUTE_M:
        raise PlannerError(f"goal: the route is {route.length_m / 1000:.1f} km long; a drive "
                           f"is at most {L.MAX_DRIVE_ROUTE_M / 1000:g} km", "goal")
    if body.time_limit_s is not None:
        limit_s = float(body.time_limit_s)
    else:  # twice the router's travel time and a minute to start, stop and turn
        limit_s = min(2.0 * float(route.travel_time_s) + 60.0, L.MAX_DRIVE_TIME_S)
    text = mdf = None
    number = goal.checkpoint
    map_name = map_ref
    mission: Any = [number]
    if number is None:
        derived, number = with_checkpoint(net, goal.id)
        text = rndf.write_rndf(derived)
        map_name = "map.rndf"
        goal = replace(goal, checkpoint=number)
        mission = [number]
        if imported is not None:  # the map's own speed limits, as an MDF would give them
            mdf = rndf.write_mdf(imported.mission((number,), name="drive"))
            mission = "mission.mdf"
    scenario = {"name": f"drive {start.id} to {goal.id}",
                "description": "a start and a goal from the web map or POST .../drives",
                "map": map_name, "mission": mission, "start": {"waypoint": str(start.id)},
                "end": {"time_limit_s": round(limit_s, 3)}}
    return Drive(start, goal, out, limit_s, scenario, text, mdf)


class NoRoute(PlannerError):
    """The goal cannot be reached from the start (422, type ``no_route``)."""

    def __init__(self, msg: str) -> None:
        super().__init__(msg, "goal")


# ---- replay --------------------------------------------------------------------------------
def replay_doc(result: Any, max_frames: int = L.MAX_REPLAY_FRAMES) -> dict[str, Any]:
    """A finished run as frames for the web map's time slider: the car's rear-axle pose, speed,
    gear and behaviour, and the obstacle boxes there at each frame (at most ``max_frames``,
    evenly spaced in the recorded trace)."""
    tr = np.asarray(result.trace, dtype=float)
    if len(tr) == 0:
        idx = np.zeros(0, dtype=int)
    else:
        idx = np.unique(np.linspace(0, len(tr) - 1, min(len(tr), max_frames)).round().astype(int))
    rows = tr[idx] if len(tr) else np.zeros((0, 10))
    t = rows[:, 0]
    obs = list(result.obstacles)
    ids = sorted({o[1] for o in obs})
    index = {k: i for i, k in enumerate(ids)}
    frames: list[list[list[float]]] = [[] for _ in range(len(t))]
    if obs and len(t):
        times = np.array([o[0] for o in obs])
        order = np.argsort(times, kind="stable")
        times = times[order]
        uniq = np.unique(times)
        # each frame shows the boxes of the last deliberative tick at or before it
        at = np.searchsorted(uniq, t, side="right") - 1
        starts = np.searchsorted(times, uniq, side="left")
        ends = np.searchsorted(times, uniq, side="right")
        for f, u in enumerate(at):
            if u < 0:
                continue
            for j in order[starts[u]:ends[u]]:
                _, oid, x, y, yaw, length, width = obs[j]
                frames[f].append([index[oid], round(x, 3), round(y, 3), round(yaw, 4),
                                  round(length, 3), round(width, 3)])
    behaviors = list(result.behaviors)
    veh = result.vehicle
    return {
        "vehicle": {k: veh[k] for k in ("length_m", "width_m", "rear_overhang_m")},
        "t_s": [round(x, 3) for x in t.tolist()],
        "pose": [[round(r[1], 3), round(r[2], 3), round(r[3], 4), round(r[4], 3)]
                 for r in rows.tolist()],
        "gear": [int(g) for g in rows[:, 7].tolist()],
        "behavior": [behaviors[int(b)] if 0 <= int(b) < len(behaviors) else ""
                     for b in rows[:, 8].tolist()],
        "obstacle_ids": ids,
        "obstacles": frames,
        "events": [e.model_dump() for e in events_out(result.events)],
    }
