"""The obstacle lane change as a drive run: the CasADi NMPC (``maneuvers.LaneChangePlanner``,
built once, solved cold per manoeuvre) in the Frenet frame of the current lane, with the
obstacles as constant-velocity ellipses; the solution is checked for feasibility (limits,
the corridor of the two lanes) and collisions (FCL) before it becomes a run, which then
continues along the target lane.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from maneuvers import (
    FrenetState,
    LaneChangeConfig,
    LaneChangePlanner,
    LaneChangeRequest,
    Obstacle,
    VehicleParams,
    check_feasibility,
)
from maneuvers import ReferencePath as FrenetReference
from maneuvers.lane_change_plan import planner_for
from rndf import LaneId
from ssti_plan.behaviors.receding import RecedingContext, RecedingLaneChange
from ssti_plan.behaviors.result import BehaviorPlan, BehaviorStatus, failed
from ssti_plan.behaviors.runs import lane_points, make_run
from ssti_plan.behaviors.turnaround_moves import move_path
from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    Trajectory,
    VehicleDims,
)
from ssti_plan.drive_plan import DrivePlanner, Mark
from ssti_plan.messages import EgoState, Gear
from ssti_plan.perception import ObstacleBox

SETTLED_M = 0.25
DEFAULT_NMPC_CONFIG = LaneChangeConfig(horizon_steps=60, dt_s=0.15, max_obstacles=2,
                                       max_iterations=150)
"""The closed-loop NMPC without a config file; the ``lane_change.cim_*`` defaults equal it
(tests/api/test_config_sections.py)."""
"""The lane change counts as complete once |d - target| stays below this [m]."""


@dataclass(frozen=True)
class LaneChangeTarget:
    """Where to change: from RNDF lane ``from_lane`` into ``to_lane`` (adjacent or several
    lanes over), the lateral reference over ``length_m`` [m], then ``continue_m`` [m] along
    the target lane (or up to its station ``continue_to_s_m`` when given), at ``speed_mps``
    (target speed of the NMPC) under the cap ``cap_mps`` [m/s]. ``side`` for the signal."""

    from_lane: LaneId
    to_lane: LaneId
    side: str
    length_m: float
    speed_mps: float
    cap_mps: float
    continue_m: float = 60.0
    continue_to_s_m: float | None = None
    label: str = "obstacle"


class LaneChangeBehavior:
    """Plans obstacle lane changes (the NMPC is built once per vehicle and configuration in
    the process and reused; every manoeuvre is a cold parameter solve)."""

    def __init__(self, vehicle: VehicleParams, paths: DrivePlanner,
                 config: LaneChangeConfig | None = None, lat_accel_mps2: float = 2.0,
                 receding: LaneChangeConfig | None | bool = True) -> None:
        """receding: the per-tick NMPC's formulation (True: ``RECEDING_NMPC_CONFIG``;
        False or None: no receding solves, the released run is driven as planned)."""
        self.vehicle = vehicle
        self.paths = paths
        self.config = config or DEFAULT_NMPC_CONFIG
        # one planner per (vehicle, config) in the process: built once, solved many times
        self.planner: LaneChangePlanner = planner_for(vehicle, self.config)
        self.lat_accel_mps2 = lat_accel_mps2
        self.collider = CollisionChecker(VehicleDims(vehicle.length_m, vehicle.width_m,
                                                     vehicle.rear_overhang_m),
                                         safety_margin_m=0.2)
        self.receding: RecedingLaneChange | None = None
        if receding:
            self.receding = RecedingLaneChange(
                vehicle, self, None if receding is True else receding)

    def plan(self, target: LaneChangeTarget, ego: EgoState,
             obstacles: Sequence[ObstacleBox] = ()) -> BehaviorPlan:
        """The lane-change run from the ego's pose (see the module docstring)."""
        cfg = self.config
        path_a, _ = self.paths.lane_path(target.from_lane)
        path_b, _ = self.paths.lane_path(target.to_lane)
        s_a = path_a.project(ego.x_m, ego.y_m).s_m
        v0 = max(abs(ego.v_mps), 0.5)
        v_ref = max(min(target.speed_mps, target.cap_mps), 1.0)
        horizon_m = max(v0, v_ref) * cfg.horizon_steps * cfg.dt_s + 20.0
        if self.receding is not None:
            # the receding ticks plan from further on: the reference reaches their horizons
            rc = self.receding.config
            horizon_m += max(v0, target.cap_mps) * rc.horizon_steps * rc.dt_s
        # the Frenet reference: lane A from a little behind the ego, extended straight
        ref_pts = lane_points(self.paths, target.from_lane, s_a - 5.0, s_a + horizon_m, 2.0)
        if len(ref_pts) < 3:
            return failed(BehaviorStatus.INVALID, f"lane {target.from_lane} too short here")
        lane_end_xy = ref_pts[-1].copy()
        beyond_m = s_a + horizon_m - path_a.length_m
        ref_pts = _extend_straight(ref_pts, beyond_m)
        ref = FrenetReference.from_waypoints(ref_pts, spacing_m=0.5)
        # where lane A really ends on the reference (its straight extension is no road)
        lane_end_s = ref.length_m if beyond_m <= 0.5 else float(ref.project(*lane_end_xy)[0])
        s0, d0 = ref.project(ego.x_m, ego.y_m)
        _, _, yaw_ref = ref.pose(s0)
        mu0 = math.remainder(ego.yaw_rad - float(yaw_ref), 2 * math.pi)
        # the target lane's lateral offset abreast the end of the change
        xe, ye = path_a.sample(s_a + target.length_m)[:2]
        pb = path_b.project(xe, ye)
        xb, yb = path_b.sample(pb.s_m)[:2]
        _, h = ref.project(xb, yb)
        w = self.paths.default_lane_width_m
        d_lo, d_hi = min(0.0, h) - 0.5 * w - 0.3, max(0.0, h) + 0.5 * w + 0.3
        obs = self.frenet_obstacles(ref, s0, obstacles, cfg.max_obstacles)
        req = LaneChangeRequest(
            state=FrenetState(s0, d0, mu0, v0, ego.steer_rad, 0.0),
            target_offset_m=h, target_speed_mps=v_ref, corridor_min_m=d_lo,
            corridor_max_m=d_hi, obstacles=obs, start_s_m=s0, start_offset_m=d0,
            length_m=max(target.length_m, 1.0))
        res = self.planner.solve(ref, req, warm_start=False, t0_s=ego.t_s)
        if not res.success or res.trajectory is None or res.frenet_states is None:
            return failed(BehaviorStatus.SOLVER_FAILED,
                          f"lane change {target.from_lane}->{target.to_lane}: {res.status.value} "
                          f"({res.message})", res.solve_time_s)
        traj = res.trajectory
        z = res.frenet_states
        err = np.abs(z[:, 1] - h)
        unsettled = np.flatnonzero(err >= SETTLED_M)
        k_set = 0 if unsettled.size == 0 else int(unsettled[-1]) + 1
        if k_set >= z.shape[0]:
            return failed(BehaviorStatus.SOLVER_FAILED,
                          f"lane change {target.from_lane}->{target.to_lane} does not complete "
                          f"within the {cfg.horizon_steps * cfg.dt_s:.1f} s horizon",
                          res.solve_time_s, traj)
        corridor = ref.corridor_polygon(d_lo - 0.2, d_hi + 0.2, max(s0 - 6.0, 0.0),
                                        ref.length_m)
        viol = check_feasibility(traj, self.vehicle, corridor)
        if viol:
            return failed(BehaviorStatus.INFEASIBLE, f"lane change: {viol[0].message}",
                          res.solve_time_s, traj)
        hit = self.collides(traj, obstacles, ego.t_s)
        if hit:
            return failed(BehaviorStatus.COLLISION, f"lane change collides with {hit}",
                          res.solve_time_s, traj)
        # the run: the NMPC path (positions, headings, curvature tan(steer) / L, the whole
        # horizon: it is centred in the target lane after settling), then the target lane
        lc = move_path(np.asarray(traj.x_m), np.asarray(traj.y_m), np.asarray(traj.yaw_rad),
                       np.asarray(traj.steer_rad), 1, self.vehicle.wheelbase_m, 0.5)
        if lc is None:
            return failed(BehaviorStatus.INVALID, "lane change run shorter than 5 cm")
        xe, ye = float(lc.x_m[-1]), float(lc.y_m[-1])
        s_b_end = path_b.project(xe, ye).s_m
        s_b_stop = (target.continue_to_s_m if target.continue_to_s_m is not None
                    else s_b_end + target.continue_m)
        if s_b_stop < s_b_end - 0.5:
            # the run must end at that station of the target lane (a plan joins there): cut
            # the NMPC path abreast it, after the change has settled
            xc, yc = path_b.sample(s_b_stop)[:2]
            k_cut = lc.project(xc, yc).s_m
            k_min = float(np.hypot(traj.x_m[k_set] - traj.x_m[0], traj.y_m[k_set] - traj.y_m[0]))
            if k_cut < min(k_min, lc.length_m - 0.5):
                return failed(BehaviorStatus.INVALID,
                              "the lane change does not settle before the joining point")
            lc = lc.slice(0.0, k_cut)
            xe, ye = float(lc.x_m[-1]), float(lc.y_m[-1])
            s_b_end = path_b.project(xe, ye).s_m
        path = lc
        if s_b_stop > s_b_end + 1.5:
            path = lc.concat(path_b.slice(s_b_end + 0.5, min(s_b_stop, path_b.length_m)))
        s_set = float(lc.s_m[min(k_set, len(lc.s_m) - 1)]) if k_set < len(traj.x_m) else \
            lc.length_m
        s_set = path.project(float(traj.x_m[k_set]), float(traj.y_m[k_set]),
                             hint_s_m=s_set, window_m=20.0).s_m
        marks = (Mark(0.0, "lane_change", f"{target.from_lane}->{target.to_lane}", s_set,
                      target.side, s_set),)
        lanes = ((0.0, s_set, None), (s_set, path.length_m, target.to_lane))
        run = make_run(path, Gear.DRIVE, target.cap_mps, self.lat_accel_mps2, marks, lanes)
        if self.receding is not None:
            self.receding.start(RecedingContext(
                ref, h, d_lo, d_hi, s0 if req.start_s_m is None else req.start_s_m,
                d0, float(req.length_m or target.length_m), v_ref,
                (float(run.path.x_m[0]), float(run.path.y_m[0])), target.label, lane_end_s),
                traj, z)
        return BehaviorPlan(BehaviorStatus.OK, (run,), traj, res.solve_time_s,
                            f"{target.label} lane change over {s_set:.1f} m", "lane_change")

    def frenet_obstacles(self, ref: FrenetReference, s0: float, boxes: Sequence[ObstacleBox],
                         max_obstacles: int) -> tuple[Obstacle, ...]:
        """The nearest obstacles (at most ``max_obstacles``) as Frenet ellipses."""
        out: list[tuple[float, Obstacle]] = []
        for b in boxes:
            s, d = ref.project(b.x_m, b.y_m)
            if s < s0 - 10.0 or s > ref.length_m - 1.0:
                continue
            _, _, yaw = ref.pose(s)
            c, sn = math.cos(float(yaw)), math.sin(float(yaw))
            vs, vd = b.vx_mps * c + b.vy_mps * sn, -b.vx_mps * sn + b.vy_mps * c
            dyaw = b.yaw_rad - float(yaw)
            ls = abs(b.length_m * math.cos(dyaw)) + abs(b.width_m * math.sin(dyaw))
            ld = abs(b.length_m * math.sin(dyaw)) + abs(b.width_m * math.cos(dyaw))
            out.append((abs(s - s0), Obstacle.from_box(s, d, ls, ld, vs, vd)))
        out.sort(key=lambda t: t[0])
        return tuple(o for _, o in out[:max_obstacles])

    def collides(self, traj, boxes: Sequence[ObstacleBox], t0_s: float) -> str | None:
        """The id of an obstacle the trajectory's footprint hits (movers at constant
        velocity on the trajectory's timing), else None."""
        if not boxes:
            return None
        t = np.asarray(traj.t_s, dtype=float)
        ct = Trajectory(t, traj.x_m, traj.y_m, traj.yaw_rad)
        static = [b for b in boxes if b.speed_mps == 0.0]
        moving = [PredictedObstacle.constant_velocity(b, t, t0_s) for b in boxes
                  if b.speed_mps > 0.0]
        self.collider.set_obstacles(static, moving, t)
        res = self.collider.check(ct)
        if res.collides:
            return res.closest_obstacle_id or "an obstacle"
        return None


def _extend_straight(pts: np.ndarray, extra_m: float) -> np.ndarray:
    """Append a straight continuation of ``extra_m`` metres past the last point."""
    if extra_m <= 0.5 or len(pts) < 2:
        return pts
    d = pts[-1] - pts[-2]
    d = d / max(float(np.hypot(*d)), 1e-9)
    n = int(math.ceil(extra_m / 2.0))
    return np.vstack([pts, pts[-1] + np.outer(np.arange(1, n + 1) * 2.0, d)])
