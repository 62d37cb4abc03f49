"""From the tracked objects (world frame) to the CIM's view: each object placed on the MLR
lanes of the ego's group in route coordinates (see :mod:`ssti_plan.cim.types`).

This is the project's one placement of objects on lanes; the closed loop calls it every
deliberative tick (``behaviors.navigator.Navigator.tick``). Per lane of the ego's group, all
object centres are projected onto the lane's centreline (``LanePolyline.project_many``, the
routing polyline through the RNDF waypoints) in one vectorised call. An object is in a lane
when its box, seen across the lane, overlaps the lane's width less ``lateral_slack_m``; its
ends are its centre's station plus and minus its half extent along the lane, measured from
the ego's rear axle abreast on that lane and signed in the route's direction of travel (so an
opposing lane's objects ahead of the ego have positive stations too, and one coming towards
the ego has a negative speed: what ``decide`` reads as *approaching*).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimEgo, CimWorld, SeenObject
from ssti_plan.mlr import MlrLane, MultiLaneRoute
from ssti_plan.perception.types import BoxLike

#: what the CIM needs from a tracked object (``TrackedObject`` or ``ObstacleBox``)
TrackLike = BoxLike

#: an object whose rear is further than this past the point where the route leaves the road
#: (abreast on each lane) is not on the way [m]
EXIT_SLACK_M = 1.0
#: how far after the entry of the road the route turns into objects are seen [m]
ENTRY_VIEW_M = 30.0

#: one object on one lane: its centre's station from the reference in the route direction
#: [m], half its extent along the lane [m], its speed along the route direction [m/s], and
#: whether it is a mover; None where it is not in the lane
_Placed = tuple[float, float, float, bool] | None


def observe(mlr: MultiLaneRoute, ego: CimEgo, tracks: Iterable[TrackLike],
            params: CimParams, desired_speed_mps: float, maneuver_done: bool = False,
            moving_mps: float = 0.5, range_m: float = 120.0, lateral_slack_m: float = 0.3
            ) -> CimWorld:
    """Place every track on the lanes of the ego's group: an object is in a lane when its box,
    seen across the lane, overlaps the lane (its half width plus ``lateral_slack_m`` around
    the centreline). Stations are route coordinates from the ego's rear axle projected on
    each lane; objects further than ``range_m`` are dropped. ``moving_mps``: a track at least
    this fast is a mover (when the track has no ``is_moving`` of its own). On a same-direction
    lane an object whose rear lies more than ``EXIT_SLACK_M`` past where the route leaves the
    road is dropped (it is not on the way). The result lists the objects track by track, each
    on its lanes in the group's order."""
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
    placed = {j: _place(mlr[j], tracks, ego_s[j], lateral_slack_m, moving_mps) for j in lanes}
    out: list[SeenObject] = []
    for i, tr in enumerate(tracks):
        for j in lanes:
            ml = mlr[j]
            seen = placed[j][i]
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


def _place(ml: MlrLane, tracks: Sequence[TrackLike], s_ref_m: float, lateral_slack_m: float,
           moving_mps: float) -> list[_Placed]:
    """Every track on MLR lane ``ml`` (see ``_Placed``), stations from ``s_ref_m``: the
    centres projected onto the lane in one call, then each box's extents across and along
    the lane at its foot point's heading."""
    if not tracks:
        return []
    xy = np.array([(tr.x_m, tr.y_m) for tr in tracks], dtype=float)
    s_all, lat_all, *_ = ml.polyline.project_many(xy)
    sign = ml.heading_sign
    half_lane = 0.5 * ml.width_m - lateral_slack_m
    out: list[_Placed] = []
    for tr, s_c, lat_c in zip(tracks, s_all.tolist(), lat_all.tolist(), strict=True):
        h = ml.heading_at(s_c)
        dyaw = tr.yaw_rad - h
        c, s = math.cos(dyaw), math.sin(dyaw)
        half_len = 0.5 * (abs(tr.length_m * c) + abs(tr.width_m * s))
        half_wid = 0.5 * (abs(tr.length_m * s) + abs(tr.width_m * c))
        if abs(lat_c) - half_wid > half_lane:
            out.append(None)
            continue
        v_along = sign * (tr.vx_mps * math.cos(h) + tr.vy_mps * math.sin(h))
        moving = bool(getattr(tr, "is_moving", math.hypot(tr.vx_mps, tr.vy_mps) >= moving_mps))
        out.append((sign * (s_c - s_ref_m), half_len, v_along, moving))
    return out


def _next_entry(mlr: MultiLaneRoute, ego: CimEgo, tracks: list[TrackLike],
                lateral_slack_m: float, moving_mps: float) -> tuple[SeenObject, ...]:
    """Objects on the same-direction lanes of the route's next group, stations from each
    lane's entry, within ``ENTRY_VIEW_M`` after it."""
    try:
        route = mlr.route_lane(ego.lane)
    except StopIteration:
        return ()
    nxt = mlr[route].next
    if nxt is None or mlr[nxt].group == mlr[route].group or mlr[nxt].lane is None \
            or mlr[nxt].visit == mlr[route].visit:
        # the next group of the same road (a lane split where the lanes beside it change, a
        # route lane change) is no road after an exit: what stands there is on the ego's
        # lanes already
        return ()
    out = []
    for j in mlr.same_direction(nxt):
        ml = mlr[j]
        for tr, seen in zip(tracks, _place(ml, tracks, ml.s_start_m, lateral_slack_m,
                                           moving_mps), strict=True):
            if seen is None:
                continue
            along, half_len, v_along, moving = seen
            if -half_len - 2.0 <= along <= ENTRY_VIEW_M + half_len:
                out.append(SeenObject(str(tr.id), j, along - half_len, along + half_len,
                                      v_along, moving))
    return tuple(out)
