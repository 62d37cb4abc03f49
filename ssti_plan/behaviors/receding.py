"""The receding-horizon lane change: the NMPC re-solved from the measured state every
deliberative tick while the car drives a lane change the CIM released.

A lane change is released as one run (``LaneChangeBehavior.plan``: a cold solve over the
whole manoeuvre, checked, then the target lane). From the next tick on, until the car has
settled in the target lane, every deliberative tick:

1. projects the measured pose, speed, steering angle and acceleration into the Frenet frame
   of the change (the reference and lateral target of the released plan);
2. re-solves the NMPC (``LaneChangeConfig(solver="rti")``: one Gauss-Newton QP per tick from
   the previous solution shifted by one stage, HPIPM; IPOPT on the first tick and as the
   fallback) with the current obstacles, position and speed along the horizon;
3. checks the new trajectory like the released one (footprint inside the two-lane corridor,
   curvature, steering rate and speed limits; FCL against the obstacles, movers predicted at
   constant velocity on the NMPC's own timing), and only then
4. hands it to the controller: the run from the car on along the NMPC path (its speed plan as
   the speed caps), joined back onto the released run where the horizon ends.

A tick whose solve fails or whose trajectory is rejected changes nothing: the car keeps
driving the last checked run (each counted). ``RecedingStats`` counts the ticks and measures how
far the car strayed from what was checked: at every tick, the distance between the measured
position and the previous checked trajectory's position at that time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from maneuvers import (
    FrenetState,
    LaneChangeConfig,
    LaneChangePlanner,
    LaneChangeRequest,
    VehicleParams,
    check_feasibility,
)
from maneuvers import ReferencePath as FrenetReference
from maneuvers.lane_change_plan import planner_for
from maneuvers.trajectory import Trajectory as ManeuverTrajectory
from ssti_plan.behaviors.runs import patch_run
from ssti_plan.behaviors.turnaround_moves import move_path
from ssti_plan.drive_plan import DriveRun
from ssti_plan.messages import EgoState
from ssti_plan.path_join import JoinParams
from ssti_plan.perception import ObstacleBox

RECEDING_NMPC_CONFIG = LaneChangeConfig(horizon_steps=50, dt_s=0.1, max_obstacles=2,
                                        max_iterations=150, solver="rti")
"""The per-tick NMPC: N = 50 stages of the deliberative period (10 Hz), 5 s ahead."""

STITCH_POSITION_M = 0.25
STITCH_HEADING_RAD = 0.1
"""A tick starts from the last checked plan's state at the current time while the car is
within these of it, else from the measured state. Re-planning from the measured state on
every tick made the car lag: the path tracker sees no error on a path that starts at the car
and the wheels lag the planned steering (actuator rate and lag), so each tick forgave the
last tick's under-steer; on the static lane change the car fell 1.2 m behind the lateral
reference, reached 26 degrees of heading and overshot the target lane's centre by 0.6 m.
Starting from the plan (the stitching of Apollo's planner, and this project's speed profile)
leaves small errors to the tracker's feedback and keeps the plan consistent from tick to
tick; beyond the tolerance the plan restarts from where the car really is."""

CORRIDOR_EXIT_M = 0.5
CORRIDOR_EXIT_RAD = 0.4
"""A receding plan replaces the run only up to where the released run leaves the change's
corridor (offset beyond it by this [m], or heading this far off the reference's [rad]):
there the route turns off the lanes of the change, while the NMPC runs on along its
reference. Joined back only beyond, a plan 0.24 rad off the run's heading swung 1.8 m wide
of a right turn and the car left the road."""

TURN_JOIN_ROOM_M = JoinParams().min_length_m + 1.0
"""...and this far before that point [m]: the join back onto the run (at least
``JoinParams.min_length_m`` long) then merges before the turn begins. Joined inside the turn,
the join's curvature came on top of the turn's (R 4.8 m against R_min 6 m at a right turn
just after changing back round debris, DARPA sample 1.2.4 -> 3.1.1): the steering saturated
and the car ran wide, its whole footprint off the road for 5 s."""

SETTLED_OFFSET_M = 0.15
SETTLED_HEADING_RAD = 0.03
"""The change is over (the receding solves stop) once the car is this close to the target
lane's centre and this well aligned with it, past the reference's end."""


def thread_planner(vehicle: VehicleParams, config: LaneChangeConfig) -> LaneChangePlanner:
    """The per-tick NMPC of this thread (``planner_for(..., per_thread=True)``). The planner
    keeps the warm start of the drive it serves: two drives in one process (two service
    simulations, each in its own thread) with one shared planner started each tick from the
    other's solution. One drive runs in one thread, so a planner per thread is one per
    concurrent drive; the simulator and the tests use one."""
    return planner_for(vehicle, config, per_thread=True)


@dataclass(frozen=True)
class RecedingContext:
    """What a released lane change hands to the receding solves: the Frenet reference and
    the released request's target offset, corridor, start and length; the target speed; the
    released run's first point (which run of the plan is the change's); the CIM's label; the
    station on the reference where the lane it follows ends (beyond, the reference is a
    straight extension, no road: a receding plan is cut there and joined back onto the
    released run, which follows the road)."""

    reference: FrenetReference
    target_offset_m: float
    corridor_min_m: float
    corridor_max_m: float
    start_s_m: float
    start_offset_m: float
    length_m: float
    speed_mps: float
    run_start_xy: tuple[float, float]
    label: str
    reference_end_m: float = math.inf


@dataclass
class RecedingStats:
    """Counts over a run: ticks with a receding solve, of them started from the last
    checked plan (``STITCH_POSITION_M``) rather than the measured state, solved by the RTI / by the
    IPOPT fallback or first solve, rejected by the checks, failed to solve, not applied (the
    path could not be joined back), and handed to the controller; the worst solve time [s];
    the largest distance between the measured position and the previous checked trajectory
    at the same time [m] (``prediction_errors_m`` keeps every sample)."""

    ticks: int = 0
    stitched: int = 0
    rti: int = 0
    nlp: int = 0
    rejected: int = 0
    failed: int = 0
    not_applied: int = 0
    applied: int = 0
    worst_solve_s: float = 0.0
    prediction_errors_m: list[float] = field(default_factory=list)

    @property
    def max_prediction_error_m(self) -> float:
        return max(self.prediction_errors_m, default=0.0)

    def as_dict(self) -> dict:
        errs = np.asarray(self.prediction_errors_m, dtype=float)
        return {
            "ticks": self.ticks, "stitched": self.stitched, "rti": self.rti, "nlp": self.nlp, "rejected": self.rejected,
            "failed": self.failed, "not_applied": self.not_applied, "applied": self.applied,
            "worst_solve_ms": round(1e3 * self.worst_solve_s, 3),
            "max_prediction_error_m": round(self.max_prediction_error_m, 4),
            "median_prediction_error_m": round(float(np.median(errs)), 4) if errs.size else 0.0,
        }


@dataclass(frozen=True)
class Refinement:
    """One receding tick: ``run`` to hand to the controller (None: keep the current one),
    what happened (``status``: "applied", "rejected", "failed", "not_applied", "settled"),
    why, and the solve time [s]."""

    run: DriveRun | None
    status: str
    message: str = ""
    solve_time_s: float = 0.0


class RecedingLaneChange:
    """The receding solves of the lane change being driven (at most one at a time)."""

    def __init__(self, vehicle: VehicleParams, checks, config: LaneChangeConfig | None = None
                 ) -> None:
        """checks: the ``LaneChangeBehavior`` whose obstacle conversion and collision check
        the receding ticks share (``frenet_obstacles``, ``collides``)."""
        self.vehicle = vehicle
        self.checks = checks
        self.config = config or RECEDING_NMPC_CONFIG
        # built now (with the behaviour, which the simulator builds before its first tick):
        # a build inside a tick took that tick to 1.0-1.6 s
        self._planner: LaneChangePlanner = thread_planner(vehicle, self.config)
        self.context: RecedingContext | None = None
        self.stats = RecedingStats()
        self._checked: ManeuverTrajectory | None = None
        self._checked_z: np.ndarray | None = None

    @property
    def planner(self) -> LaneChangePlanner:
        """The per-tick NMPC (one per vehicle and formulation in the process)."""
        return self._planner

    def start(self, context: RecedingContext, released: ManeuverTrajectory | None = None,
              released_z: np.ndarray | None = None) -> None:
        """A lane change was released (its checked trajectory and Frenet stage states, in
        ``context.reference``): the next ticks refine it (the first solve is cold)."""
        self.context = context
        self._checked = released
        self._checked_z = None if released_z is None else np.asarray(released_z)
        self.planner.reset()

    def stop(self) -> None:
        self.context = None
        self._checked = None
        self._checked_z = None

    def _drives(self, run: DriveRun | None) -> bool:
        ctx = self.context
        if ctx is None or run is None or not run.marks_of("lane_change"):
            return False
        x0, y0 = float(run.path.x_m[0]), float(run.path.y_m[0])
        return math.hypot(x0 - ctx.run_start_xy[0], y0 - ctx.run_start_xy[1]) < 1e-6

    def refine(self, ego: EgoState, obstacles: Sequence[ObstacleBox], run: DriveRun | None,
               s_run_m: float) -> Refinement | None:
        """One receding tick on the current ``run`` (the controller's, the car at
        ``s_run_m``); None when no released lane change is being driven."""
        if not self._drives(run):
            self.stop()
            return None
        assert run is not None and self.context is not None
        ctx = self.context
        ref = ctx.reference
        s0, d0 = ref.project(ego.x_m, ego.y_m)
        _, _, yaw_ref = ref.pose(s0)
        mu0 = math.remainder(ego.yaw_rad - float(yaw_ref), 2 * math.pi)
        err = self._record_prediction_error(ego)
        if (s0 >= ctx.start_s_m + ctx.length_m
                and abs(d0 - ctx.target_offset_m) < SETTLED_OFFSET_M
                and abs(mu0) < SETTLED_HEADING_RAD):
            self.stop()
            return Refinement(None, "settled", "in the target lane")
        self.stats.ticks += 1
        v0 = max(abs(ego.v_mps), 0.0)
        accel = float(np.clip(ego.accel_mps2, -self.vehicle.max_decel_mps2,
                              self.vehicle.max_accel_mps2))
        steer = float(np.clip(ego.steer_rad, -self.vehicle.max_steer_rad,
                              self.vehicle.max_steer_rad))
        state = FrenetState(float(s0), float(d0), mu0, v0, steer, accel)
        planned = self._planned_state(ego.t_s)
        if planned is not None and err is not None and err <= STITCH_POSITION_M \
                and abs(planned.mu_rad - mu0) <= STITCH_HEADING_RAD:
            # lateral from the plan, longitudinal from the measurement: an along-track lag
            # (the speed loop's) is no lateral error and must not accumulate between plans
            state = replace(planned, s_m=float(s0), v_mps=v0)
            self.stats.stitched += 1
        req = LaneChangeRequest(
            state=state,
            target_offset_m=ctx.target_offset_m, target_speed_mps=ctx.speed_mps,
            corridor_min_m=ctx.corridor_min_m, corridor_max_m=ctx.corridor_max_m,
            obstacles=self.checks.frenet_obstacles(ref, float(s0), obstacles,
                                                   self.config.max_obstacles),
            start_s_m=ctx.start_s_m, start_offset_m=ctx.start_offset_m, length_m=ctx.length_m)
        res = self.planner.solve(ref, req, t0_s=ego.t_s)
        self.stats.worst_solve_s = max(self.stats.worst_solve_s, res.solve_time_s)
        if not res.success or res.trajectory is None:
            self.stats.failed += 1
            return Refinement(None, "failed", f"{res.status.value}: {res.message}",
                              res.solve_time_s)
        if res.message.startswith("rti"):
            self.stats.rti += 1
        else:
            self.stats.nlp += 1
        traj = res.trajectory
        corridor = ref.corridor_polygon(ctx.corridor_min_m - 0.2, ctx.corridor_max_m + 0.2,
                                        max(float(s0) - 6.0, 0.0), ref.length_m)
        viol = check_feasibility(traj, self.vehicle, corridor)
        if viol:
            self.stats.rejected += 1
            return Refinement(None, "rejected", viol[0].message, res.solve_time_s)
        hit = self.checks.collides(traj, obstacles, ego.t_s)
        if hit:
            self.stats.rejected += 1
            return Refinement(None, "rejected", f"collides with {hit}", res.solve_time_s)
        # only the part on the lane's real reference: beyond its end the reference (and so
        # the corridor) runs straight on where the road may turn (a Victorville pass planned
        # straight past a bend and the join back onto the road asked for R = 8 m at 4.5 m/s)
        z = np.asarray(res.frenet_states)
        keep = int(np.searchsorted(z[:, 0], ctx.reference_end_m - 1.0))
        # and only while the released run stays in the change's corridor: where the route
        # turns off the lanes of the change, the NMPC runs on along its reference
        s_exit = _corridor_end(ctx, run, s_run_m, float(_arc(traj)[-1]) + 5.0)
        keep = min(keep, int(np.searchsorted(z[:, 0], s_exit - 1.0 - TURN_JOIN_ROOM_M)))
        if keep < 3:
            self.stats.not_applied += 1
            return Refinement(None, "not_applied", "the run leaves the lanes of the change here",
                              res.solve_time_s)
        prefix = move_path(np.asarray(traj.x_m)[:keep], np.asarray(traj.y_m)[:keep],
                           np.asarray(traj.yaw_rad)[:keep], np.asarray(traj.steer_rad)[:keep],
                           1, self.vehicle.wheelbase_m, 0.5)
        new_run = None
        if prefix is not None and prefix.length_m > 2.0:
            v_prefix = np.interp(prefix.s_m, _arc(traj)[:keep], np.asarray(traj.v_mps)[:keep])
            new_run = patch_run(run, s_run_m, prefix, np.maximum(v_prefix + 0.5, 1.5))
        if new_run is None:
            self.stats.not_applied += 1
            return Refinement(None, "not_applied", "the horizon does not join the run",
                              res.solve_time_s)
        self.stats.applied += 1
        # what was released: the part of the plan the run now follows (the rest is the run's)
        self._checked = _head(traj, keep)
        self._checked_z = z[:keep]
        self.context = replace(ctx, run_start_xy=(float(new_run.path.x_m[0]),
                                                  float(new_run.path.y_m[0])))
        return Refinement(new_run, "applied", res.message, res.solve_time_s)

    def _record_prediction_error(self, ego: EgoState) -> float | None:
        """The distance from the measured position to the last checked trajectory's
        position at the same time (within its horizon), recorded; None without one."""
        tr = self._checked
        if tr is None:
            return None
        t = np.asarray(tr.t_s)
        if not t[0] <= ego.t_s <= t[-1]:
            return None
        x = float(np.interp(ego.t_s, t, np.asarray(tr.x_m)))
        y = float(np.interp(ego.t_s, t, np.asarray(tr.y_m)))
        err = math.hypot(ego.x_m - x, ego.y_m - y)
        self.stats.prediction_errors_m.append(err)
        return err

    def _planned_state(self, t_s: float) -> FrenetState | None:
        """The last checked plan's Frenet state at time ``t_s`` (linear interpolation of its
        stages), None outside its horizon or without one."""
        tr, z = self._checked, self._checked_z
        if tr is None or z is None:
            return None
        t = np.asarray(tr.t_s)
        if not t[0] <= t_s <= t[-1]:
            return None
        return FrenetState(*(float(np.interp(t_s, t, z[:, i])) for i in range(z.shape[1])))


def _corridor_end(ctx: RecedingContext, run: DriveRun, s_run_m: float, ahead_m: float,
                  step_m: float = 1.0) -> float:
    """The reference station where ``run`` (from the car on, ``ahead_m`` of it) leaves the
    change's corridor: its offset beyond the corridor by ``CORRIDOR_EXIT_M`` or its heading
    more than ``CORRIDOR_EXIT_RAD`` off the reference's (inf: it stays in)."""
    ref = ctx.reference
    path = run.path
    for s in np.arange(s_run_m, min(s_run_m + ahead_m, path.length_m), step_m):
        x, y, yaw, _ = path.sample(float(s))
        sr, d = ref.project(x, y)
        _, _, yaw_ref = ref.pose(sr)
        mu = abs(math.remainder(yaw - float(yaw_ref), 2 * math.pi))
        if (d < ctx.corridor_min_m - CORRIDOR_EXIT_M or d > ctx.corridor_max_m + CORRIDOR_EXIT_M
                or mu > CORRIDOR_EXIT_RAD):
            return float(sr)
    return math.inf


def _head(traj: ManeuverTrajectory, n: int) -> ManeuverTrajectory:
    """The first ``n`` samples of ``traj``."""
    return ManeuverTrajectory(*(np.asarray(getattr(traj, f))[:n] for f in (
        "t_s", "x_m", "y_m", "yaw_rad", "v_mps", "steer_rad", "accel_mps2", "gear")))


def _arc(traj: ManeuverTrajectory) -> np.ndarray:
    seg = np.hypot(np.diff(np.asarray(traj.x_m)), np.diff(np.asarray(traj.y_m)))
    return np.concatenate([[0.0], np.cumsum(seg)])
