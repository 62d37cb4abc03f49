"""The ego on the Multi-Lane Route: which MLR lane the car is in and its station there, the
CIM's one locator (the closed loop's Navigator calls it every deliberative tick, the
perception benchmark and tests too).

The car is looked for in the MLR group it was last in and the next two (inside a lane, not
taken into a later group by its opposing lane), then up to ``LOCATE_GROUPS_AHEAD`` groups
ahead heading along the lane; during a turnaround, a reroute or a back-up in its last group
wherever it is; while a blockage is handled within ``BLOCKED_LOCATE_LANES`` lane widths of a
same-direction lane; a few metres before the stretch of a route planned from its pose. While
a blockage found by the stopped-lead timeout is handled, on the group of that blockage's
lane. None: the car is in no lane of the groups around it (an intersection).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers import wrap_angle_rad
from ssti_plan.cim.params import DEFAULT_PARAMS
from ssti_plan.cim.types import CimEgo, CimMode, CimState
from ssti_plan.mlr import MultiLaneRoute

#: the car this far before the start of a route planned from its pose is on its first lane [m]
ROUTE_START_SLACK_M = 10.0
#: while a blockage is handled, the car this many lane widths off a same-direction lane's
#: centreline (inside its stretch) is on it (the filleted path cuts a bend's corner: UCFE
#: 22.1 turns 72 degrees at 22.1.2 and the car stood 6.8 m inside the corner, in no lane,
#: stopping for ever, campaign seed 3195)
BLOCKED_LOCATE_LANES = 2.0
#: how many MLR groups ahead of its last one the car is looked for when it is in none of the
#: next two
LOCATE_GROUPS_AHEAD = 10


@dataclass(frozen=True)
class Located:
    """The ego on the MLR and the group it is in now (the caller's next hint)."""

    ego: CimEgo
    group: int


def lane_yaw(mlr: MultiLaneRoute, index: int, s_m: float) -> float:
    """The direction of travel of MLR lane ``index`` at station ``s_m`` [rad]."""
    ml = mlr[index]
    poly = ml.polyline
    s0, s1 = (s_m, s_m + 1.0) if s_m + 1.0 <= poly.length_m else (s_m - 1.0, s_m)
    (x0, y0), (x1, y1) = poly.point_at(s0), poly.point_at(s1)
    yaw = math.atan2(y1 - y0, x1 - x0)
    return yaw if ml.heading_sign > 0 else wrap_angle_rad(yaw + math.pi)


def station_before(mlr: MultiLaneRoute, i: int, x_m: float, y_m: float) -> float:
    """The station of the point on MLR lane ``i``; before the lane's first point (the car
    stands in the intersection before it) continued backwards along the lane, so that what
    stands at the lane's start is ahead of the car, not abreast it (a closure at the start of
    Stanford's 5.1 was seen "abreast" and the lane ahead clear for ever, campaign seed
    3195)."""
    poly = mlr[i].polyline
    pr = poly.project(x_m, y_m)
    if pr.clamped and pr.s_m <= 1e-6 and mlr[i].heading_sign > 0:
        x0, y0 = poly.point_at(0.0)
        return -math.hypot(x_m - float(x0), y_m - float(y0))
    return pr.s_m


def locate_in(mlr: MultiLaneRoute, x_m: float, y_m: float, v_mps: float, t_s: float,
              group: int, state: CimState) -> CimEgo:
    """The ego on the nearest same-direction lane of ``group`` (even when outside it; an
    opposing lane only during a turnaround or a reroute)."""
    loc = mlr.locate(x_m, y_m, group=group)
    i = loc.index
    if mlr[i].role == "opposing" and state.mode is not CimMode.TURNAROUND \
            and state.mode is not CimMode.REROUTE:
        i = mlr.route_lane(i)
    return CimEgo(i, station_before(mlr, i, x_m, y_m), v_mps, t_s)


def locate_ego(mlr: MultiLaneRoute, x_m: float, y_m: float, yaw_rad: float, v_mps: float,
               t_s: float, group: int = 0, state: CimState | None = None,
               stall_group: int | None = None,
               max_space_behind_m: float = DEFAULT_PARAMS.max_space_behind_m
               ) -> Located | None:
    """The ego at ``x_m, y_m`` heading ``yaw_rad`` on the MLR, near ``group`` (its last
    group), given the CIM's ``state``; ``stall_group``: the group of a blockage found by the
    stopped-lead timeout, being handled; ``max_space_behind_m``: the CIM's room for a
    back-up (beyond a route's start the car may stand that much further back). None: in no
    lane of the groups around it."""
    st = state if state is not None else CimState()
    if stall_group is not None:
        return Located(locate_in(mlr, x_m, y_m, v_mps, t_s, stall_group, st), group)
    groups = sorted({ml.group for ml in mlr.lanes})
    for g in (group, group + 1, group + 2):
        if g not in groups:
            continue
        loc = mlr.locate(x_m, y_m, group=g)
        # (not into a later group by its opposing lane: backing up along the lane the route
        # turned into, the car stood in that lane's part the route drives the other way
        # later, and the CIM took it for the route's opposing lane there)
        if loc.inside and (g == group or mlr[loc.index].role != "opposing"):
            return Located(CimEgo(loc.index, loc.s_m, v_mps, t_s), g)
    for g in groups:
        # the car passed more than two groups while in none of them (short lane-change
        # stretches, then a turn): the next group ahead it is inside, heading along it
        # (Victorville: the CIM stayed on group 1 while the car drove on to group 7 and stood
        # behind a barrier for 480 s); at most LOCATE_GROUPS_AHEAD ahead (this runs every
        # tick the car is in no lane: a long mission has hundreds of groups)
        if g <= group + 2 or g > group + LOCATE_GROUPS_AHEAD:
            continue
        loc = mlr.locate(x_m, y_m, group=g)
        ml = mlr[loc.index]
        if loc.inside and ml.role != "opposing" \
                and abs(wrap_angle_rad(yaw_rad - lane_yaw(mlr, loc.index, loc.s_m))) \
                < math.pi / 3:
            return Located(CimEgo(loc.index, loc.s_m, v_mps, t_s), g)
    if st.mode in (CimMode.TURNAROUND, CimMode.REROUTE, CimMode.BACK_UP):
        loc = mlr.locate(x_m, y_m, group=group)
        return Located(CimEgo(loc.index, loc.s_m, v_mps, t_s), group)
    if st.blocked_lane is not None:
        # stopping for (or handling) a blockage: the car drives the corner-filleted path,
        # which cuts a bend's inner corner beyond the raw lane's half width (NQE Carolina
        # Ave: 2.5 m off 11.1's polyline, so the car was in no lane and kept stopping for
        # ever); within BLOCKED_LOCATE_LANES lane widths of a same-direction lane of its
        # group, inside that lane's stretch, it is on that lane
        for g in (group, group + 1, group + 2):
            if g not in groups:
                continue
            loc = mlr.locate(x_m, y_m, group=g)
            ml = mlr[loc.index]
            lo, hi = sorted((ml.s_start_m, ml.s_end_m))
            if ml.role != "opposing" and lo <= loc.s_m <= hi \
                    and abs(loc.lateral_m) <= BLOCKED_LOCATE_LANES * ml.width_m:
                return Located(CimEgo(loc.index, loc.s_m, v_mps, t_s), g)
    if group in groups:
        # a route planned from the car's pose starts at the lane point ahead of it, and a
        # back-up after a turn into the middle of a lane ends on the part of the lane before
        # the route's stretch (UT Austin 4.2 entered at 4.2.8: the car stood 540 s after
        # backing up, in no stretch, the CIM blind, seed 3073): the car, in that lane a few
        # metres before its stretch, is on it
        slack = ROUTE_START_SLACK_M if group == 0 else ROUTE_START_SLACK_M + max_space_behind_m
        loc = mlr.locate(x_m, y_m, group=group)
        ml = mlr[loc.index]
        lo = min(ml.s_start_m, ml.s_end_m) if ml.heading_sign > 0 else \
            max(ml.s_start_m, ml.s_end_m)
        before_m = ml.heading_sign * (lo - loc.s_m)
        if ml.role != "opposing" and abs(loc.lateral_m) <= 0.5 * ml.width_m \
                and 0.0 <= before_m <= slack and (group == 0 or st.backed_up
                                                  or st.mode is CimMode.BACK_UP):
            return Located(CimEgo(loc.index, loc.s_m, v_mps, t_s), group)
    return None
