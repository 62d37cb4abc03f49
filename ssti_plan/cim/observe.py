"""From the tracked objects (world frame) to the CIM's view: each object placed on the MLR
lanes of the ego's group in route coordinates (see :mod:`ssti_plan.cim.types`)."""

from __future__ import annotations

import math
from collections.abc import Iterable

from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimWorld, SeenObject
from ssti_plan.mlr import MultiLaneRoute
from ssti_plan.perception.fusion import BoxLike

# what the CIM needs from a tracked object (``TrackedObject`` or ``ObstacleBox``): the same
# protocol as the map fusion's
TrackLike = BoxLike


def locate_ego(mlr: MultiLaneRoute, x_m: float, y_m: float, v_mps: float, t_s: float,
               group_hint: int | None = None) -> CimEgo:
    """The ego on the MLR: in the hinted group (and the next one) when it is inside one of
    their lanes, else anywhere (the nearest lane)."""
    if group_hint is not None:
        for g in (group_hint, group_hint + 1):
            if g in {ml.group for ml in mlr.lanes}:
                loc = mlr.locate(x_m, y_m, group=g)
                if loc.inside and mlr[loc.index].role != "opposing":
                    return CimEgo(loc.index, loc.s_m, v_mps, t_s)
    loc = mlr.locate(x_m, y_m)
    return CimEgo(loc.index, loc.s_m, v_mps, t_s)


def observe(mlr: MultiLaneRoute, ego: CimEgo, tracks: Iterable[TrackLike],
            params: CimParams, desired_speed_mps: float, maneuver_done: bool = False,
            moving_mps: float = 0.5, range_m: float = 120.0, lateral_slack_m: float = 0.3
            ) -> CimWorld:
    """Place every track on the lanes of the ego's group: an object is in a lane when its box,
    seen across the lane, overlaps the lane (its half width plus ``lateral_slack_m`` around
    the centreline). Stations are route coordinates from the ego's rear axle projected on
    each lane; objects further than ``range_m`` are dropped. ``moving_mps``: a track at least
    this fast is a mover (when the track has no ``is_moving`` of its own)."""
    poly0 = mlr[ego.lane].polyline
    s0 = min(max(ego.s_m, 0.0), poly0.length_m)
    x0, y0 = poly0.point_at(s0)
    lanes = mlr.group(ego.lane)
    # an ego placed before its lane's first point (standing in the intersection before it)
    # keeps that distance on every lane: what stands at the lane's start is ahead of it
    extra = ego.s_m - s0 if mlr[ego.lane].heading_sign > 0 else 0.0
    ego_s = {j: mlr[j].polyline.project(x0, y0).s_m + extra * mlr[j].heading_sign
             for j in lanes}
    tracks = list(tracks)
    out: list[SeenObject] = []
    for tr in tracks:
        for j in lanes:
            ml = mlr[j]
            seen = _on_lane(ml, tr, ego_s[j], lateral_slack_m, moving_mps)
            if seen is None or abs(seen[0]) > range_m:
                continue
            along, half_len, v_along, moving = seen
            if ml.role != "opposing" and ml.heading_sign * (ego_s[j] - ml.exit_s_m) < 0.0 \
                    and along - half_len > ml.heading_sign * (ml.exit_s_m - ego_s[j]) \
                    + EXIT_SLACK_M:
                continue  # past where the route leaves this road: not on the way
            out.append(SeenObject(str(tr.id), j, along - half_len, along + half_len, v_along,
                                  moving))
    return CimWorld(tuple(out), desired_speed_mps, maneuver_done,
                    next_entry=_next_entry(mlr, ego, tracks, lateral_slack_m, moving_mps))


#: an object whose rear is further than this past the point where the route leaves the road
#: (abreast on each lane) is not on the way [m]
EXIT_SLACK_M = 1.0
#: how far after the entry of the road the route turns into objects are seen [m]
ENTRY_VIEW_M = 30.0


def _on_lane(ml, tr: TrackLike, s_ref_m: float, lateral_slack_m: float, moving_mps: float
             ) -> tuple[float, float, float, bool] | None:
    """A track on MLR lane ``ml`` (None: not in it): its centre's station from ``s_ref_m`` in
    the lane's driving direction, half its length along the lane, its speed along the lane,
    and whether it is a mover."""
    pr = ml.polyline.project(tr.x_m, tr.y_m)
    sign = ml.heading_sign
    h = ml.heading_at(pr.s_m)
    dyaw = tr.yaw_rad - h
    half_len = 0.5 * (abs(tr.length_m * math.cos(dyaw)) + abs(tr.width_m * math.sin(dyaw)))
    half_wid = 0.5 * (abs(tr.length_m * math.sin(dyaw)) + abs(tr.width_m * math.cos(dyaw)))
    if abs(pr.lateral_m) - half_wid > 0.5 * ml.width_m - lateral_slack_m:
        return None
    v_along = sign * (tr.vx_mps * math.cos(h) + tr.vy_mps * math.sin(h))
    moving = bool(getattr(tr, "is_moving", math.hypot(tr.vx_mps, tr.vy_mps) >= moving_mps))
    return sign * (pr.s_m - s_ref_m), half_len, v_along, moving


def _next_entry(mlr: MultiLaneRoute, ego: CimEgo, tracks: list[TrackLike],
                lateral_slack_m: float, moving_mps: float) -> tuple[SeenObject, ...]:
    """Objects on the same-direction lanes of the route's next group, stations from each
    lane's entry, within ``ENTRY_VIEW_M`` after it."""
    try:
        route = mlr.route_lane(ego.lane)
    except StopIteration:
        return ()
    nxt = mlr[route].next
    if nxt is None or mlr[nxt].group == mlr[route].group or mlr[nxt].lane is None:
        return ()
    out = []
    for j in mlr.same_direction(nxt):
        ml = mlr[j]
        for tr in tracks:
            seen = _on_lane(ml, tr, ml.s_start_m, lateral_slack_m, moving_mps)
            if seen is None:
                continue
            along, half_len, v_along, moving = seen
            if -half_len - 2.0 <= along <= ENTRY_VIEW_M + half_len:
                out.append(SeenObject(str(tr.id), j, along - half_len, along + half_len,
                                      v_along, moving))
    return tuple(out)
