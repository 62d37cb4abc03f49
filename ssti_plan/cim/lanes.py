"""The MLR geometry the CIM's decisions read: stations abreast on another lane, the room
along a lane before the exit or its end, the lane behind the car (and the room behind it
before a checkpoint on an opposing lane), which side a lane lies on, whether two entries are
one RNDF lane, and the blocked points of a reroute (decision 7)."""

from __future__ import annotations

import math

from ssti_plan.cim.types import CimEgo, CimState, RerouteRequest, Side
from ssti_plan.messages import TurnSignal
from ssti_plan.mlr import MultiLaneRoute


def station_on(mlr: MultiLaneRoute, lane_a: int, s_a_m: float, lane_b: int) -> float:
    """The station on lane ``lane_b`` abreast station ``s_a_m`` of lane ``lane_a`` [m]."""
    if lane_a == lane_b or mlr[lane_a].lane == mlr[lane_b].lane:
        return s_a_m
    x, y = mlr[lane_a].polyline.point_at(s_a_m)
    return mlr[lane_b].polyline.project(x, y).s_m



def _stretch_end_m(mlr: MultiLaneRoute, lane: int) -> float:
    """Station where the lane's availability ends along the route in this road segment: the
    end of its stretch, extended through later groups of the same visit holding the same
    lane [m]."""
    ml = mlr[lane]
    end = ml.s_end_m
    r: int | None = mlr.route_lane(lane)
    while r is not None:
        nxt = mlr[r].next
        if nxt is None or mlr[nxt].visit != ml.visit:
            break
        same = [j for j in mlr.group(nxt) if mlr[j].lane == ml.lane]
        if not same:
            break
        end = max(end, mlr[same[0]].s_end_m)
        r = nxt
    return end



def lane_room_m(mlr: MultiLaneRoute, lane: int, s_m: float) -> float:
    """Free distance [m] along same-direction lane ``lane`` from station ``s_m`` before the
    route's exit from the road segment or the lane's end, whichever comes first (>= 0)."""
    end = _stretch_end_m(mlr, lane) - s_m
    return max(min(end, mlr.remaining_distance_m(lane, s_m)), 0.0)



def room_to_exit(mlr: MultiLaneRoute, lane: int, s_m: float) -> float:
    """Distance [m] from station ``s_m`` on ``lane`` to abreast the exit (>= 0)."""
    return mlr.remaining_distance_m(lane, s_m)



def same_lane(mlr: MultiLaneRoute, a: int, b: int) -> bool:
    """Whether two MLR entries are the same RNDF lane (possibly in different groups)."""
    return a == b or (mlr[a].lane is not None and mlr[a].lane == mlr[b].lane)



def home_entry(mlr: MultiLaneRoute, ego: CimEgo, home: int) -> int | None:
    """The home lane's MLR entry in the ego's current group (groups change along the road)."""
    want = mlr[home].lane
    return next((j for j in mlr.same_direction(ego.lane) if mlr[j].lane == want), None)



def lane_behind_m(mlr: MultiLaneRoute, ego: CimEgo) -> float:
    """The ego's RNDF lane behind its rear axle, back to the lane's first waypoint [m]: a
    back-up stays on it. Just after a turn the lane begins at the intersection; backing
    further reversed straight across it, off the road (a generated exit blockage on the
    DARPA sample: 13 m back from 4.1.1)."""
    ml = mlr[ego.lane]
    if ml.heading_sign > 0:
        return max(ego.s_m, 0.0)
    return max(ml.polyline.length_m - ego.s_m, 0.0)



#: a back-up or a turnaround stops this far short of the checkpoint behind the car [m]
CHECKPOINT_ROOM_MARGIN_M = 1.0


def checkpoint_room_behind_m(mlr: MultiLaneRoute, ego: CimEgo, xy_m: tuple[float, float],
                             rear_m: float) -> float:
    """How far behind the ego's rear bumper the CIM may move the car (a back-up, a
    turnaround's moves) before it passes the point ``xy_m`` (the mission's next checkpoint)
    when that lies on one of the ego lane's opposing lanes, behind the car: turned around
    there, the car must still reach it. NQE 1.1.5 lies on the opposing lane 18 m before a
    closure at the corner; the car backed up 11 m past it, turned around beyond it and the
    mission ended unreachable (campaign seed 3146). Unbounded otherwise [m]."""
    ml = mlr[ego.lane]
    on_opposing = False
    for j in ml.opposing:
        o = mlr[j]
        pr = o.polyline.project(*xy_m)
        lo, hi = sorted((o.s_start_m, o.s_end_m))
        if not pr.clamped and lo - 1e-6 <= pr.s_m <= hi + 1e-6 \
                and abs(pr.lateral_m) <= o.width_m / 2.0:
            on_opposing = True
            break
    if not on_opposing:
        return math.inf
    behind = ml.heading_sign * (ego.s_m - ml.polyline.project(*xy_m).s_m) - rear_m
    return max(behind - CHECKPOINT_ROOM_MARGIN_M, 0.0) if behind > -rear_m else math.inf


def side_of(mlr: MultiLaneRoute, a: int, b: int) -> Side:
    same = mlr.same_direction(a)
    return "right" if same.index(b) > same.index(a) else "left"



def reroute_request(mlr: MultiLaneRoute, st: CimState, beyond_m: float = 0.0) -> RerouteRequest:
    """The blocked points (decision 7): on every same-direction lane of the blocked stretch
    (those in ``st.blocked_lanes`` when it is given), the first waypoint at or past the
    blockage (no route can then drive through it: the
    stretch from the waypoint before it is cut, while a route may still join the lane later
    through an exit) and any within ``beyond_m`` [m] after the blockage."""
    if st.blocked_lane is None or st.blocked_s_m is None:
        return RerouteRequest((), ())
    lane0 = mlr[st.blocked_lane]
    x, y = lane0.polyline.point_at(st.blocked_s_m)
    wps = []
    lanes = []
    for j in mlr.same_direction(st.blocked_lane):
        if st.blocked_lanes and j not in st.blocked_lanes:
            continue  # free where the blockage is (only unusable from where the car stands)
        poly = mlr[j].polyline
        s = poly.project(x, y).s_m
        ids = [w for w, sw in zip(poly.ids, poly.stations, strict=True)
               if s - 1e-6 <= sw <= s + beyond_m]
        if not ids:
            after = [w for w, sw in zip(poly.ids, poly.stations, strict=True) if sw >= s]
            ids = after[:1]
        wps.extend(ids)
        if mlr[j].lane is not None:
            lanes.append(mlr[j].lane)
    return RerouteRequest(tuple(dict.fromkeys(wps)), tuple(lanes))


def turn_signal(side: Side) -> TurnSignal:
    """The turn signal toward ``side``."""
    return TurnSignal.LEFT if side == "left" else TurnSignal.RIGHT
