"""The drive plan's exits (:mod:`ssti_plan.drive_plan`): a turn through an intersection, from
the exit waypoint heading along its lane to the entry waypoint heading along the next lane, as
a straight-arc-straight corner fillet at the turn radius, cutting back along the lane it
leaves and on along the lane it enters as far as there is room (else a Dubins path at that
radius, else a Hermite curve); and the links into and out of zones
(:mod:`ssti_plan.drive_plan_zones`).

:class:`TurnSteps` is a part of :class:`~ssti_plan.drive_plan.DrivePlanner`: it uses the
planner's map queries and its zone links.
"""

from __future__ import annotations

import math

import numpy as np

from controllers import wrap_angle_rad
from rndf import LaneId, WaypointId
from ssti_plan.drive_plan_build import _Point, _RunBuilder
from ssti_plan.drive_plan_map import FloatArray
from ssti_plan.drive_plan_zones import ZoneSteps
from ssti_plan.dubins import DubinsPath, dubins_path
from ssti_plan.path import fillet, hermite_turn

LOOP_SLACK_RAD = math.pi / 3
"""A Dubins turn path may turn by at most this much more than the exit's heading change
(more is a loop around, off the intersection) [rad]."""


class TurnSteps(ZoneSteps):
    """The exit step of the drive planner (its state: ``_skip``, the stations where the next
    along-lane steps start)."""

    _skip: dict[LaneId, float]

    def _exit(self, run: _RunBuilder, u: WaypointId, v: WaypointId, heading: float,
              kind: str, nxt: WaypointId | None = None) -> None:
        h0 = self.node_heading_rad(u)
        h0 = heading if h0 is None else h0
        p0 = (run.pts[-1].x, run.pts[-1].y)
        p1 = self.node_xy(v)
        h1 = self.node_heading_rad(v)
        if h1 is None:
            h1 = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        if math.hypot(p1[0] - p0[0], p1[1] - p0[1]) < 1e-6:
            return
        cap = min(self.speed_limit(u.a), self.speed_limit(v.a), self.params.turn_speed_mps)
        dh = wrap_angle_rad(h1 - h0)
        r_turn = self.vehicle.min_turn_radius_m * self.params.turn_radius_factor
        f = fillet(p0, h0, p1, h1, r_turn) if kind == "turn" else None
        use_dubins: DubinsPath | None = None
        if f is not None and (f[0] > 0 or f[1] > 0):
            retract, extend, _ = f
            retract = min(retract, self._room_behind(run, u))
            # the turn may end past v only along v's lane (a perimeter point or a spot has none)
            extend = min(extend, self._room_ahead(v, nxt)) if self.is_lane_waypoint(v) else 0.0
            if retract > 0 and run.pts[-1].lane is not None:
                self._retract_to(run, run.pts[-1].lane, (run.pts[-1].lane_s or 0.0) - retract)
                p0 = (run.pts[-1].x, run.pts[-1].y)
                h0 = self.node_heading_rad(u) if run.pts[-1].lane_s is None else float(
                    self.lane_path(run.pts[-1].lane)[0].sample(run.pts[-1].lane_s)[2])
            if extend > 0:
                pb, sv = self.waypoint_station(v)
                s_end = min(sv + extend, pb.length_m)
                x1, y1, h1, _ = pb.sample(s_end)
                p1 = (x1, y1)
                self._skip[v.lane_id] = s_end
            # with the room there is: the largest radius that now needs no more cutting
            f = fillet(p0, h0, p1, h1, r_turn)
            if f is not None and (f[0] > 1e-6 or f[1] > 1e-6):
                # not enough room for the fillet: a Dubins path at the turn radius respects
                # the car's curvature limit whenever it does not loop around
                dub = dubins_path(p0[0], p0[1], h0, p1[0], p1[1], h1, r_turn)
                chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
                # (not one that loops around outside the intersection: a turn by much more
                # than the heading change, as a 100 deg left turn made as a 270 deg loop)
                if dub.length_m < 1.5 * chord + r_turn and \
                        dub.turning_rad <= abs(dh) + LOOP_SLACK_RAD:
                    use_dubins = dub
                else:
                    natural = fillet(p0, h0, p1, h1, 1e-3)
                    f = natural if natural is not None and natural[2] > 1.0 else None
        i0 = run.last
        if v.b == 0 and nxt is not None and nxt.a == v.a:
            # into a zone: enter heading as far toward the next zone target as a short,
            # curvature-feasible connection allows (else straight on); the zone step turns
            # the rest inside the zone
            tx, ty = self.node_xy(nxt)
            want = math.atan2(ty - p1[1], tx - p1[0])
            r = self.vehicle.min_turn_radius_m * self.params.zone_radius_factor
            chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
            pts = None
            for frac in (1.0, 0.75, 0.5, 0.25):
                h_in = h0 + frac * wrap_angle_rad(want - h0)
                cand = dubins_path(p0[0], p0[1], h0, p1[0], p1[1], h_in, r)
                if cand.length_m <= 1.5 * chord + 2.0:
                    pts = cand.sample(self.params.ds_m)[:, :2]
                    break
            if pts is None:
                pts = self._dubins(p0, h0, p1, h0)
        elif use_dubins is not None and u.b != 0 and v.b != 0:
            pts = use_dubins.sample(self.params.ds_m)[:, :2]  # the path that was checked
        elif u.b == 0 or v.b == 0:
            pts = self._zone_link(p0, h0, p1, h1, u if u.b == 0 else v, v if u.b == 0 else u)
        else:
            pts = self._turn_points(p0, h0, p1, h1, f)
        for x, y in pts[1:]:
            run.add(_Point(float(x), float(y), None, None, v.a, cap))
        side = "straight" if abs(dh) < math.radians(30) else ("left" if dh > 0 else "right")
        run.marks.append((i0, kind, f"{u}->{v}", run.last, side, dh))
        if self.is_lane_waypoint(v):
            pb, sv = self.waypoint_station(v)
            run.pts[-1].lane = v.lane_id
            run.pts[-1].lane_s = max(sv, self._skip.get(v.lane_id, sv))

    def _turn_points(self, p0: tuple[float, float], h0: float, p1: tuple[float, float],
                     h1: float, f: tuple[float, float, float] | None) -> FloatArray:
        """Points from p0 to p1: a straight-arc-straight fillet when there is a corner, else a
        Hermite curve."""
        ds = self.params.ds_m
        if f is None:
            chord = math.hypot(p1[0] - p0[0], p1[1] - p0[1])
            return hermite_turn(p0, h0, p1, h1, n=max(int(chord / ds), 6))
        _, _, radius = f
        dh = wrap_angle_rad(h1 - h0)
        d0 = np.array([math.cos(h0), math.sin(h0)])
        d1 = np.array([math.cos(h1), math.sin(h1)])
        t, u = np.linalg.solve(np.column_stack([d0, -d1]), np.array(p1) - np.array(p0))
        tangent = radius * math.tan(abs(dh) / 2.0)
        a = np.array(p0) + max(t - tangent, 0.0) * d0
        b = np.array(p1) + min(u + tangent, 0.0) * d1
        sgn = 1.0 if dh > 0 else -1.0
        centre = a + radius * np.array([-d0[1], d0[0]]) * sgn
        a0 = math.atan2(a[1] - centre[1], a[0] - centre[0])
        n_arc = max(int(abs(dh) * radius / ds), 4)
        ang = a0 + sgn * np.linspace(0.0, abs(dh), n_arc + 1)
        arc = centre + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        parts = [np.array([p0])]
        la = float(np.linalg.norm(a - np.array(p0)))
        if la > ds:
            parts.append(np.linspace(p0, a, max(int(la / ds), 2))[1:])
        parts.append(arc)
        lb = float(np.linalg.norm(np.array(p1) - b))
        if lb > ds:
            parts.append(np.linspace(b, p1, max(int(lb / ds), 2))[1:])
        elif lb > 1e-6:
            parts.append(np.array([p1]))
        return np.vstack(parts)

    def _room_behind(self, run: _RunBuilder, u: WaypointId) -> float:
        """How far back along its current lane the run may be cut (to where it joined the
        lane, and never into a previous turn or lane change)."""
        if not run.pts or run.pts[-1].lane is None or run.pts[-1].lane_s is None:
            return 0.0
        lane = run.pts[-1].lane
        floor_idx = max([m[3] if m[3] is not None else m[0] for m in run.marks
                         if m[1] in ("turn", "lane_change", "u_turn")] + [0])
        k = run.last
        while k > floor_idx and run.pts[k - 1].lane == lane and run.pts[k - 1].lane_s is not None:
            k -= 1
        return max(0.0, (run.pts[-1].lane_s or 0.0) - (run.pts[k].lane_s or 0.0) - 0.5)

    def _room_ahead(self, v: WaypointId, nxt: WaypointId | None) -> float:
        pb, sv = self.waypoint_station(v)
        end = pb.length_m
        if nxt is not None and self.is_lane_waypoint(nxt) and nxt.lane_id == v.lane_id:
            end = self.waypoint_station(nxt)[1]
        return max(0.0, end - sv - 1.0)

    def _retract_to(self, run: _RunBuilder, lane: LaneId, s_keep: float) -> None:
        """Drop the points of ``lane`` past station ``s_keep`` and end the run exactly there."""
        while len(run.pts) > 1 and run.pts[-1].lane == lane and \
                (run.pts[-1].lane_s or 0.0) > s_keep + 1e-6:
            run.pts.pop()
        path, _ = self.lane_path(lane)
        x, y, _, _ = path.sample(s_keep)
        if run.pts[-1].lane == lane and (run.pts[-1].lane_s or 0.0) < s_keep - 1e-6:
            run.add(_Point(x, y, lane, s_keep, run.pts[-1].area, run.pts[-1].cap))
        run.node_idx = [(w, min(i, run.last)) for w, i in run.node_idx]
        run.marks = [(min(m[0], run.last),) + m[1:] for m in run.marks]
