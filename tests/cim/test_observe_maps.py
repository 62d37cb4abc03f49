"""The one placement of objects on lanes (``cim.observe``) on real MLRs of the DARPA sample
map: an object at each waypoint of every lane of a group lies on that lane with the station
the RNDF gives (the waypoints' cumulative distances), and the road the route turns into is
seen from its entry."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rndf
from ssti_plan.cim import CimEgo, CimParams, observe
from ssti_plan.perception import ObstacleBox

P = CimParams()
ROUTES = [("1.1.1", "13.1.5"), ("4.1.1", "6.2.13")]


def _stations_m(net: rndf.RoadNetwork, lane: rndf.LaneId) -> np.ndarray:
    """Each waypoint's distance along its lane through the waypoints before it [m]."""
    xy = np.array([(w.x_m, w.y_m) for w in net.lane(lane).waypoints])
    return np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))))


@pytest.mark.parametrize(("a", "b"), ROUTES)
def test_an_object_at_every_waypoint_is_on_its_lane_at_the_rndf_station(darpa_mlr, a, b):
    net = rndf.load_builtin("darpa_sample")
    mlr = darpa_mlr(a, b)
    checked = 0
    for g in sorted({ml.group for ml in mlr.lanes}):
        route = mlr.route_lane(next(ml.index for ml in mlr.lanes if ml.group == g))
        if mlr[route].lane is None or mlr[route].s_end_m <= mlr[route].s_start_m:
            continue  # a zone crossing or a zero-length stretch
        ego = CimEgo(route, mlr[route].s_start_m, 0.0)
        boxes, where = [], []
        for j in mlr.group(route):
            ml = mlr[j]
            st = _stations_m(net, ml.lane)
            for k, w in enumerate(net.lane(ml.lane).waypoints):
                if ml.role != "opposing" and st[k] > ml.exit_s_m:
                    continue  # past the exit: not on the way (tested on the straight road)
                h = ml.polyline.heading_out(k)
                boxes.append(ObstacleBox(f"{w.id}", w.x_m, w.y_m, h, 0.5, 0.5))
                where.append((j, float(st[k]) * ml.heading_sign))
        w = observe(mlr, ego, boxes, P, 10.0, range_m=1e4)
        centre = {(o.id, o.lane): 0.5 * (o.s_back_m + o.s_front_m) for o in w.objects}
        by_lane: dict[int, list[tuple[float, float]]] = {}
        for box, (j, s_wp) in zip(boxes, where, strict=True):
            assert (box.id, j) in centre, f"{a}->{b} group {g}: {box.id} not on MLR lane {j}"
            by_lane.setdefault(j, []).append((s_wp, centre[(box.id, j)]))
            checked += 1
        for j, pairs in by_lane.items():
            s_wp, got = np.array(pairs).T
            if j == route:  # from the ego's own station on its own lane
                assert got == pytest.approx(s_wp - ego.s_m, abs=1e-6)
            else:  # from where the ego stands abreast: the differences are the RNDF's
                assert np.diff(got) == pytest.approx(np.diff(s_wp), abs=1e-6)
    assert checked > 60


def test_the_road_the_route_turns_into_is_seen_from_its_entry(darpa_mlr):
    # 10.2 (group 0) exits into 4.2 (group 1, from its first waypoint): a car 10 m into 4.2
    # is seen before the turn, one 40 m in is not, and neither is on group 0's lanes
    mlr = darpa_mlr("10.2.3", "4.2.3")
    nxt = mlr[0].next
    assert nxt is not None and mlr[nxt].lane == rndf.LaneId(4, 2)
    poly = mlr[nxt].polyline
    cars = []
    for name, s in (("near", 10.0), ("far", 40.0)):
        x, y = poly.point_at(s)
        h = poly.heading_at(s)
        cars.append(ObstacleBox(name, x, y, h, 4.5, 1.8, 3.0 * math.cos(h), 3.0 * math.sin(h)))
    w = observe(mlr, CimEgo(0, 200.0, 5.0), cars, P, 10.0)
    (o,) = w.next_entry
    assert (o.id, o.lane) == ("near", nxt)
    assert (o.s_back_m, o.s_front_m) == pytest.approx((7.75, 12.25), abs=1e-6)
    assert o.speed_mps == pytest.approx(3.0) and o.moving
    assert w.objects == ()


def test_the_next_stretch_of_the_same_road_is_no_road_after_an_exit(darpa_mlr):
    # 6.2.5 -> 6.1.6 is a route lane change inside segment 6: the next group (6.1 from the
    # change on) is the same visit of the same road. Debris at its start stands on the ego's
    # lanes, not at the entry of a road the route turns into (taken for that, it made the
    # car stop "before the exit" and wait, surprise seed 9012)
    mlr = darpa_mlr("6.2.1", "6.1.7")
    first = mlr.route_order[0]
    nxt = mlr[first].next
    assert nxt is not None and mlr[nxt].visit == mlr[first].visit
    poly = mlr[nxt].polyline
    x, y = poly.point_at(mlr[nxt].s_start_m + 3.0)
    debris = ObstacleBox("debris", x, y, poly.heading_at(mlr[nxt].s_start_m + 3.0), 1.0, 1.5)
    w = observe(mlr, CimEgo(first, mlr[first].s_start_m + 5.0, 5.0), [debris], P, 10.0,
                range_m=1e4)
    assert w.next_entry == ()
    assert any(o.id == "debris" for o in w.objects)
