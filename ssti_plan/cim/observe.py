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
    x0, y0 = mlr[ego.lane].polyline.point_at(ego.s_m)
    lanes = mlr.group(ego.lane)
    ego_s = {j: mlr[j].polyline.project(x0, y0).s_m for j in lanes}
    out: list[SeenObject] = []
    for tr in tracks:
        for j in lanes:
            ml = mlr[j]
            pr = ml.polyline.project(tr.x_m, tr.y_m)
            sign = ml.heading_sign
            along = sign * (pr.s_m - ego_s[j])
            if abs(along) > range_m:
                continue
            h = ml.heading_at(pr.s_m)
            dyaw = tr.yaw_rad - h
            half_len = 0.5 * (abs(tr.length_m * math.cos(dyaw)) + abs(tr.width_m * math.sin(dyaw)))
            half_wid = 0.5 * (abs(tr.length_m * math.sin(dyaw)) + abs(tr.width_m * math.cos(dyaw)))
            if abs(pr.lateral_m) - half_wid > 0.5 * ml.width_m - lateral_slack_m:
                continue
            v_along = sign * (tr.vx_mps * math.cos(h) + tr.vy_mps * math.sin(h))
            moving = bool(getattr(tr, "is_moving", math.hypot(tr.vx_mps, tr.vy_mps) >= moving_mps))
            out.append(SeenObject(str(tr.id), j, along - half_len, along + half_len, v_along,
                                  moving))
    return CimWorld(tuple(out), desired_speed_mps, maneuver_done)
