"""The drive plan's paths in zones (:mod:`ssti_plan.drive_plan`): Dubins curves at the zone
turn radius between perimeter points and spot waypoints, the shortest whose swept footprint
stays in the zone; an exit's link between a perimeter point and a lane kept on the ground
there; a parking spot entered forward and left in reverse (a reverse run out of the spot and a
backward arc that turns the car toward its next target); and the mark of a turn back through
a zone too cramped for it, which the Navigator makes a turnaround on the road.

:class:`ZoneSteps` is a part of :class:`~ssti_plan.drive_plan.DrivePlanner`: it uses the
planner's map queries (:class:`~ssti_plan.drive_plan_map.PlanMap`) and vehicle.
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from controllers import wrap_angle_rad
from rndf import WaypointId
from ssti_plan.drive_plan_build import _Point, _RunBuilder
from ssti_plan.drive_plan_map import FloatArray, PlanMap
from ssti_plan.dubins import DubinsPath, dubins_paths
from ssti_plan.messages import Gear
from ssti_plan.path import hermite_turn, max_curvature

#: a zone exit's or entry's path may leave the zone's polygon and the lanes by this much
#: [m2] (the footprint's corner over the perimeter line where the car crosses it)
LINK_TOLERANCE_M2 = 0.5
#: a zone link that the zone radius can only make as a loop may use this x R_min
LINK_TIGHT_FACTOR = 1.02
#: points this close along about the same heading are joined straight [m], [rad]
SHORT_HOP_M = 2.0
SHORT_HOP_RAD = math.radians(15.0)
#: a turn back through a zone with a mission checkpoint on the exit's lane before where a
#: turnaround on the road would land, plus this [m], is driven through the zone
ZONE_CHECKPOINT_SLACK_M = 5.0


def _short_hop(p0: tuple[float, float], h0: float, p1: tuple[float, float], h1: float
               ) -> bool:
    """Two points closer than ``SHORT_HOP_M`` along about the same heading (both headings
    and the chord within ``SHORT_HOP_RAD``): joined by the straight line. A Dubins word at
    the zone radius cannot turn the few degrees in a metre and loops round instead (UCFE
    61.0.3 -> 35.1.1, 1.1 m apart: a 50 m loop over the kerb)."""
    chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
    if chord >= SHORT_HOP_M:
        return False
    if chord < 1e-6:
        return abs(wrap_angle_rad(h1 - h0)) < SHORT_HOP_RAD
    c = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
    return all(abs(wrap_angle_rad(h - c)) < SHORT_HOP_RAD for h in (h0, h1))


class ZoneSteps(PlanMap):
    """The zone steps of the drive planner (its state: ``_zones``, each zone's polygon
    cached; ``_end_yaw``, the car's heading at the end of the last reverse-out)."""

    _zones: dict[int, shapely.Geometry | None]
    _end_yaw: float

    def _dubins(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                h1: float, zone: int | None = None) -> FloatArray:
        """The shortest Dubins path at the zone turn radius; inside a zone, the shortest word
        whose swept width (the car's half width) stays inside the zone's perimeter."""
        r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if _short_hop(p0, h0, p1, h1):
            return np.array([p0, p1])
        region = self._zone_region(zone) if zone is not None else None
        cands = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1, r)
        if cands[0].length_m > 1.5 * chord + 2.0 and abs(wrap_angle_rad(h1 - h0)) < math.pi / 3:
            # a short hop with a small heading change: the Dubins answer is a loop around;
            # a gentle Hermite curve is the sensible path when its curvature is small enough
            pts = hermite_turn(p0, h0, p1, h1, n=max(int(chord / self.params.ds_m), 6))
            if max_curvature(pts) * self.vehicle.min_turn_radius_m <= 0.9:
                return pts
        if region is None:
            return cands[0].sample(self.params.ds_m)[:, :2]
        for cand in cands:
            pts = cand.sample(self.params.ds_m)
            if region.contains(self._swept(pts[:, 0], pts[:, 1], pts[:, 2])):
                return pts[:, :2]
        return cands[0].sample(self.params.ds_m)[:, :2]

    def _zone_reversal(self, run: _RunBuilder, nodes: tuple[WaypointId, ...], i: int,
                       v: WaypointId, leg_ends: dict[int, str] | None = None) -> None:
        """Mark a turn back through a zone (``zone_u_turn``, value: the swept area off the
        ground [m2]): the route left lane L for the zone and comes out of it at ``v`` on
        another lane of L's segment, heading the other way, with no checkpoint in the zone,
        and the path through the zone leaves the ground (the zone's polygon and the two
        lanes' strips) by more than 0.01 m2. The Navigator makes such a reversal a
        turnaround on the road (behaviors/route_turn.py): UT Austin's zone 7 is entered and
        left by the same perimeter point, too cramped for any one-move turn."""
        k = i
        while k >= 0 and not self.is_lane_waypoint(nodes[k]):
            k -= 1
        if k < 0:
            return
        w = nodes[k]
        if w.lane_id.segment != v.lane_id.segment or w.lane_id == v.lane_id \
                or any(nodes[j] in self.checkpoint_of for j in range(k + 1, i + 1)):
            return
        # a mission checkpoint on the exit's lane before where a turnaround on the road would
        # land (abreast the car, which stops before w) stays a drive through the zone: the
        # turnaround would pass it by (UT Austin 1.1.14 -> 7.0.7 -> 1.2.2, checkpoint 16:
        # the car turned and turned again between the two zone reversals for ever)
        if leg_ends:
            pw0, sw0 = self.waypoint_station(w)
            front = self.vehicle.length_m - self.vehicle.rear_overhang_m
            xl, yl, _, _ = pw0.sample(sw0 - front)
            pv0, _ = self.waypoint_station(v)
            s_land = pv0.project(xl, yl).s_m
            for j in range(i + 1, len(nodes)):
                if not self.is_lane_waypoint(nodes[j]) or nodes[j].lane_id != v.lane_id:
                    break
                if j in leg_ends and self.waypoint_station(nodes[j])[1] \
                        < s_land + ZONE_CHECKPOINT_SLACK_M:
                    return
        idx = next((q for n, q in reversed(run.node_idx) if n == w), None)
        if idx is None or run.last - idx < 2:
            return
        pw, sw = self.waypoint_station(w)
        pv, sv = self.waypoint_station(v)
        if abs(wrap_angle_rad(pv.sample(sv)[2] - pw.sample(sw)[2])) < 2.0 * math.pi / 3.0:
            return
        xy = np.array([(p.x, p.y) for p in run.pts[idx:]])
        d = np.diff(xy, axis=0)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        yaw = np.r_[yaw, yaw[-1]]
        ground = []
        try:
            zpts = [(q.x_m, q.y_m) for q in self.net.zone(nodes[i].a).perimeter.points]
            if len(zpts) >= 3:
                ground.append(shapely.make_valid(shapely.Polygon(zpts)))
        except KeyError:
            pass
        for lid in (w.lane_id, v.lane_id):
            width = self.net.lane(lid).width_m or self.default_lane_width_m
            ground.append(shapely.LineString(self.lane_path(lid)[0].xy)
                          .buffer(0.5 * width, cap_style="flat"))
        out = float(shapely.area(shapely.difference(
            self._swept(xy[:, 0], xy[:, 1], yaw), shapely.union_all(ground))))
        if out > 0.01:
            run.marks.append((idx, "zone_u_turn", f"{w}->{v}", run.last, "left", out))

    def _zone_link(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                   h1: float, perimeter: WaypointId, other: WaypointId) -> FloatArray:
        """The path of an exit between a zone's perimeter point and a lane (or a spot): of
        the Dubins words at the zone turn radius, the shortest whose swept footprint stays on
        the ground there (the zone's polygon, the lane's strip, the strip between the two
        points); when none does (a turn back out of the zone by the point it entered at),
        the same through a point deep inside the zone (its pole of inaccessibility, where
        the room to turn is), at any heading there; else the word leaving the ground least.
        The shortest word alone looped outside both: UT Austin 7.0.2 -> 1.2.4, in and out of
        zone 7 by its entry, was a 270 degree loop over the kerb, the car off the road 7 s."""
        r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if _short_hop(p0, h0, p1, h1):
            return np.array([p0, p1])
        cands = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1, r)
        if cands[0].length_m > 1.5 * chord + 2.0 and abs(wrap_angle_rad(h1 - h0)) < math.pi / 3:
            pts = hermite_turn(p0, h0, p1, h1, n=max(int(chord / self.params.ds_m), 6))
            if max_curvature(pts) * self.vehicle.min_turn_radius_m <= 0.9:
                return pts
            # a sideways step too sharp for the zone radius: the words at (about) the car's
            # own radius too, which have an S where the zone radius only has loops (UCFE
            # 61.0.3 -> 35.1.1: a 50 m loop over the kerb for a 3 m step)
            tight = dubins_paths(p0[0], p0[1], h0, p1[0], p1[1], h1,
                                 self.vehicle.min_turn_radius_m * LINK_TIGHT_FACTOR)
            cands = sorted(cands + tight, key=lambda c: c.length_m)
        ground = [shapely.LineString([p0, p1]).buffer(0.5 * self.default_lane_width_m)]
        zone_poly = None
        try:
            z = self.net.zone(perimeter.a)
            zpts = [(w.x_m, w.y_m) for w in z.perimeter.points]
            if len(zpts) >= 3:
                zone_poly = shapely.make_valid(shapely.Polygon(zpts))
                ground.append(zone_poly)
        except KeyError:
            pass
        if self.is_lane_waypoint(other):
            lane = self.net.lane(other.lane_id)
            width = lane.width_m or self.default_lane_width_m
            ground.append(shapely.LineString(self.lane_path(other.lane_id)[0].xy)
                          .buffer(0.5 * width, cap_style="flat"))
        region = shapely.union_all(ground)
        shapely.prepare(region)

        def outside(pts: FloatArray) -> float:
            return float(shapely.area(shapely.difference(
                self._swept(pts[:, 0], pts[:, 1], pts[:, 2]), region)))

        def best_of(words: list[DubinsPath]) -> tuple[FloatArray, float]:
            """The shortest word leaving the ground by at most LINK_TOLERANCE_M2 (a corner
            of the footprint over the perimeter line where the car leaves the zone), else
            the one leaving it least."""
            out: tuple[FloatArray, float] | None = None
            for w in words:
                pts = w.sample(self.params.ds_m)
                o = outside(pts)
                if o <= LINK_TOLERANCE_M2:
                    return pts, o
                if out is None or o < out[1]:
                    out = (pts, o)
            assert out is not None
            return out

        direct, miss = best_of(cands)
        if miss <= LINK_TOLERANCE_M2 or zone_poly is None or zone_poly.is_empty:
            return direct[:, :2]
        from shapely.ops import polylabel

        c = polylabel(zone_poly if zone_poly.geom_type == "Polygon"
                      else max(zone_poly.geoms, key=lambda g: g.area), tolerance=0.5)
        best: tuple[FloatArray, float, float] | None = None
        for hc in np.linspace(-math.pi, math.pi, 12, endpoint=False):
            a, oa = best_of(dubins_paths(p0[0], p0[1], h0, c.x, c.y, float(hc), r))
            b, ob = best_of(dubins_paths(c.x, c.y, float(hc), p1[0], p1[1], h1, r))
            both = np.vstack([a, b[1:]])
            key = (oa + ob, len(both))
            if best is None or key < (best[1], best[2]):
                best = (both, key[0], key[1])
        assert best is not None
        return (best[0] if best[1] < 0.5 * miss else direct)[:, :2]

    def _swept(self, x: FloatArray, y: FloatArray, yaw: FloatArray,
               reverse: bool = False) -> shapely.Geometry:
        """The area the car's footprint sweeps along rear-axle poses (heading = direction of
        travel, flipped in reverse); every 4th footprint, which at 0.5 m spacing leaves no
        gap wider than a few centimetres for a 4.8 m car."""
        v = self.vehicle
        h = yaw + (math.pi if reverse else 0.0)
        front, rear, half = v.length_m - v.rear_overhang_m, v.rear_overhang_m, 0.5 * v.width_m
        corners = np.array([[front, half], [-rear, half], [-rear, -half], [front, -half]])
        idx = np.unique(np.r_[np.arange(0, len(x), 4), len(x) - 1])
        c, s = np.cos(h[idx]), np.sin(h[idx])
        px = x[idx, None] + c[:, None] * corners[:, 0] - s[:, None] * corners[:, 1]
        py = y[idx, None] + s[:, None] * corners[:, 0] + c[:, None] * corners[:, 1]
        polys = shapely.polygons(np.stack([px, py], axis=-1))
        return shapely.union_all(polys)

    def _zone_region(self, zone: int) -> shapely.Geometry | None:
        if zone not in self._zones:
            try:
                z = self.net.zone(zone)
            except KeyError:
                self._zones[zone] = None
                return None
            pts = [(w.x_m, w.y_m) for w in z.perimeter.points]
            # the footprint may reach this far past the perimeter line (the simulator's
            # drivable region allows more: see drivable_region)
            poly = shapely.Polygon(pts).buffer(self.params.zone_edge_margin_m) \
                if len(pts) >= 3 else None
            if poly is not None:
                shapely.prepare(poly)
            self._zones[zone] = poly
        return self._zones[zone]

    def _zone_step(self, run: _RunBuilder, u: WaypointId, v: WaypointId, heading: float,
                   nxt: WaypointId | None) -> None:
        p0, p1 = (run.pts[-1].x, run.pts[-1].y), self.node_xy(v)
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        if chord < 1e-6:
            return
        if v.b != 0:
            # into a spot: arrive heading along the spot (toward its second waypoint)
            spot = self.net.spot(f"{v.a}.{v.b}")
            w1, w2 = spot.waypoints[0], spot.waypoints[-1]
            h1 = math.atan2(w2.y_m - w1.y_m, w2.x_m - w1.x_m)
            cap = self.params.spot_speed_mps
        elif nxt is not None and self.is_lane_waypoint(nxt):
            # leaving the zone: arrive at the perimeter exit already heading along the lane
            h1 = float(self.node_heading_rad(nxt) or 0.0)
            cap = min(self.params.zone_speed_mps, self.speed_limit(u.a))
        else:
            target = self.node_xy(nxt) if nxt is not None else p1
            h1 = math.atan2(target[1] - p1[1], target[0] - p1[0]) if nxt is not None else \
                math.atan2(p1[1] - p0[1], p1[0] - p0[0])
            cap = min(self.params.zone_speed_mps, self.speed_limit(u.a))
        if u.b == 0 or v.b == 0:
            pts = self._dubins(p0, heading, p1, h1, zone=u.a if u.a == v.a else None)
        else:
            pts = np.linspace(p0, p1, max(int(chord / self.params.ds_m), 6))
        for x, y in pts[1:]:
            run.add(_Point(float(x), float(y), None, None, u.a, cap))
        if v.b != 0 and v.c > 1:
            run.marks.append((run.last, "spot", f"{v.a}.{v.b}", None, None, None))

    def _reverse_out(self, runs: list[_RunBuilder], u: WaypointId, v: WaypointId,
                     nxt: WaypointId | None) -> _RunBuilder:
        """Leave a spot: reverse straight to its entry waypoint, then along a backward arc
        that turns the car toward the next target; a new forward run starts there."""
        rev = _RunBuilder(Gear.REVERSE)
        runs.append(rev)
        p0, p1 = self.node_xy(u), self.node_xy(v)
        cap = self.params.spot_speed_mps
        rev.add(_Point(p0[0], p0[1], None, None, u.a, cap))
        rev.node_idx.append((u, 0))
        chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
        for x, y in np.linspace(p0, p1, max(int(chord / self.params.ds_m), 4))[1:]:
            rev.add(_Point(float(x), float(y), None, None, u.a, cap))
        car_yaw = math.atan2(p0[1] - p1[1], p0[0] - p1[0])  # the car faces into the spot
        if nxt is not None:
            tx, ty = self.node_xy(nxt)
            want = math.atan2(ty - p1[1], tx - p1[0])
            turn = wrap_angle_rad(want - car_yaw)
            ang = max(-self.params.max_reverse_arc_rad, min(self.params.max_reverse_arc_rad, turn))
            r = self.vehicle.min_turn_radius_m * self.params.reverse_arc_radius_factor
            region = self._zone_region(u.a)
            chosen: FloatArray | None = None
            # the arc that turns the car furthest toward its target and stays in the zone
            for a in (ang, 0.66 * ang, 0.33 * ang):
                if abs(a) <= math.radians(5):
                    break
                pts = self._reverse_arc(p1, car_yaw, a, r)
                d = np.diff(np.vstack([[p1], pts]), axis=0)
                yaw_path = np.arctan2(d[:, 1], d[:, 0])
                if region is None or region.contains(
                        self._swept(pts[:, 0], pts[:, 1], yaw_path, reverse=True)):
                    chosen, car_yaw = pts, wrap_angle_rad(car_yaw + a)
                    break
            if chosen is not None:
                for x, y in chosen:
                    rev.add(_Point(float(x), float(y), None, None, u.a, cap))
        self._end_yaw = car_yaw
        fwd = _RunBuilder(Gear.DRIVE)
        runs.append(fwd)
        last = rev.pts[-1]
        fwd.add(_Point(last.x, last.y, None, None, u.a, self.params.zone_speed_mps))
        fwd.node_idx.append((v, 0))
        return fwd

    def _reverse_arc(self, p1: tuple[float, float], car_yaw: float, ang: float, r: float
                     ) -> FloatArray:
        """Points of a backward arc of radius r from p1 that changes the car's heading by
        ``ang``. Reversing with the wheels steered right (centre on the right) turns the
        heading left (yaw rate = v tan(steer) / L with v < 0), so for +ang the centre lies on
        the -sign(ang) side of the car."""
        sgn = 1.0 if ang > 0 else -1.0
        cx = p1[0] + r * math.cos(car_yaw - sgn * math.pi / 2)
        cy = p1[1] + r * math.sin(car_yaw - sgn * math.pi / 2)
        a0 = math.atan2(p1[1] - cy, p1[0] - cx)
        steps = max(int(abs(ang) * r / self.params.ds_m), 6)
        a = a0 + sgn * abs(ang) * np.arange(1, steps + 1) / steps
        return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
