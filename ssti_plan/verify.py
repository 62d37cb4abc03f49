"""Verification of the trajectories the CIM releases (issue 17.5, in part).

Before the Navigator hands a behaviour's own runs (an obstacle lane change or pass, its
return, a back-up, a U-/K-turn's moves) to the nodes below, :class:`PlanVerifier` checks
each run against what the car can drive and what stands there:

* curvature: ``max |kappa| <= (1 + curvature_tol) / R_min`` over what the behaviour shaped
  (a lane change run's change, a turnaround move, a back-up; the map's own curves after a
  change are the route's);
* speed caps: within the vehicle's forward / reverse limits;
* the road: a turnaround's moves stay inside the road polygon from the map it was planned
  in (the swept footprint more than 0.5 m^2 outside rejects, 0.05 m^2 warns);
* static obstacles: the footprint swept along the run's path (python-fcl, as the simulator's
  collision count) against the stationary objects perceived now: a contact rejects the run;
  coming closer than ``margin_m`` is a warning (reported, not rejected: a pass squeezes by a
  parked car at less than the safety margin by design).

A rejected plan is never released: the Navigator treats it as a behaviour that could not be
planned (a safe stop, retried). The counts go into run.json (``plans``).

* moving obstacles (reported, not enforced yet): the first run timed by the fastest profile
  the caps and the acceleration limit allow from the car's speed, against the movers
  predicted at constant velocity over ``mover_horizon_s``; a contact is counted in run.json
  (``plans.mover_conflicts``) as a warning. It rejects nothing yet: what the planners
  already check against movers (the lane change's FCL on its own timing, the CIM's gap
  checks) decides, and a campaign has to show first that the check does not refuse plans the
  car drives safely (the ACC slows a run for a lead this timing ignores).

Not checked here yet (the rest of issue 17.5): enforcing the mover check, the road polygon for
lane changes and back-ups, steering-rate and acceleration limits of the timed profile, and the
route drive plans from the map (some maps' intersections are tighter than R_min in the RNDF
itself).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ssti_plan.collision import (
    CollisionChecker,
    PredictedObstacle,
    RoadEdgeChecker,
    Trajectory,
    VehicleDims,
)
from ssti_plan.drive_plan import DriveRun
from ssti_plan.messages import Gear
from ssti_plan.perception import ObstacleBox


@dataclass(frozen=True)
class VerifyParams:
    """curvature_tol: relative slack on 1 / R_min [-]; speed_tol_mps: slack on the speed
    limits [m/s]; margin_m: closer than this to a static obstacle is a warning [m];
    static_mps: objects slower than this are static [m/s]; step_m: the footprint is checked
    every this along the path [m]; range_m: objects further than this from the run are
    ignored [m]; road_reject_m2 / road_warn_m2: a footprint this far outside the road polygon
    (when one is given) rejects / warns [m^2]; mover_horizon_s: how far ahead the movers are
    predicted against the first run [s]; accel_mps2: the acceleration of the run's fastest
    timing [m/s^2]."""

    curvature_tol: float = 0.05
    speed_tol_mps: float = 0.05
    road_reject_m2: float = 0.5
    road_warn_m2: float = 0.05
    margin_m: float = 0.3
    static_mps: float = 0.5
    step_m: float = 0.25
    range_m: float = 10.0
    mover_horizon_s: float = 6.0
    accel_mps2: float = 2.0


@dataclass(frozen=True)
class Verdict:
    """ok: every run passed; reasons: why a run is rejected; warnings: what passed with less
    than the margin; min_clearance_m: to the static obstacles (inf without any)."""

    ok: bool
    runs: int
    reasons: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    min_clearance_m: float = math.inf


@dataclass
class VerifyLog:
    """The counts of one drive (run.json ``plans``)."""

    released: int = 0  # behaviour plans handed down after verification
    rejected: int = 0
    runs_checked: int = 0
    reasons: list[str] = field(default_factory=list)
    warnings: int = 0
    mover_conflicts: int = 0  # released plans whose first run meets a predicted mover
    conflicts: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"released": self.released, "rejected": self.rejected,
                "runs_checked": self.runs_checked, "warnings": self.warnings,
                "rejections": self.reasons[:20], "mover_conflicts": self.mover_conflicts,
                "conflicts": self.conflicts[:20]}


class PlanVerifier:
    """Checks a behaviour's runs (built once per Navigator; one fcl checker reused)."""

    def __init__(self, dims: VehicleDims, min_turn_radius_m: float, max_speed_mps: float,
                 max_reverse_speed_mps: float, params: VerifyParams | None = None) -> None:
        self.dims = dims
        self.min_turn_radius_m = float(min_turn_radius_m)
        self.max_speed_mps = float(max_speed_mps)
        self.max_reverse_speed_mps = float(max_reverse_speed_mps)
        self.params = params or VerifyParams()
        self._checker = CollisionChecker(dims, safety_margin_m=0.0)
        self.log = VerifyLog()

    def statics(self, objects: Sequence[Any]) -> list[ObstacleBox]:
        """The stationary objects among ``objects`` as boxes."""
        out = []
        for ob in objects:
            if not self._static(ob):
                continue
            out.append(ObstacleBox(str(ob.id), float(ob.x_m), float(ob.y_m),
                                   float(getattr(ob, "yaw_rad", 0.0) or 0.0),
                                   float(ob.length_m), float(ob.width_m)))
        return out

    def check(self, runs: Sequence[DriveRun], objects: Sequence[Any] = (),
              region: Any = None, v0_mps: float | None = None, t0_s: float = 0.0) -> Verdict:
        """``region``: the road polygon the runs must stay in (a turnaround's lanes from the
        map): a swept footprint more than ``road_reject_m2`` outside rejects, more than
        ``road_warn_m2`` warns. ``v0_mps`` / ``t0_s``: the car's speed and the time now, for
        the mover check of the first run (skipped without ``v0_mps``)."""
        p = self.params
        reasons: list[str] = []
        warnings: list[str] = []
        clear = math.inf
        statics = self.statics(objects)
        for k, run in enumerate(runs):
            what = f"run {k + 1}/{len(runs)} ({run.gear})"
            path = run.path
            ratio = float(np.max(np.abs(_own_kappa(run)), initial=0.0)) * self.min_turn_radius_m
            if ratio > 1.0 + p.curvature_tol:
                reasons.append(f"{what}: curvature {ratio:.2f} x 1/R_min")
            cap = float(np.max(run.v_cap_mps)) if len(run.v_cap_mps) else 0.0
            limit = self.max_reverse_speed_mps if run.gear is Gear.REVERSE \
                else self.max_speed_mps
            if cap > limit + p.speed_tol_mps:
                reasons.append(f"{what}: speed cap {cap:.2f} > {limit:.2f} m/s")
            traj = _poses(run, p.step_m)
            if region is not None:
                edge = RoadEdgeChecker(region, self.dims).check(traj)
                if not edge.inside and edge.outside_area_m2 > p.road_reject_m2:
                    reasons.append(f"{what}: leaves the road by {edge.outside_area_m2:.2f} m2")
                elif not edge.inside and edge.outside_area_m2 > p.road_warn_m2:
                    warnings.append(f"{what}: {edge.outside_area_m2:.2f} m2 off the road")
            if not statics:
                continue
            near = [b for b in statics if _near_path(path, b, p.range_m)]
            if not near:
                continue
            n = traj.n
            s = np.linspace(0.0, path.length_m, n)
            res = self._checker.check(traj) if self._set(near) else None
            while res is not None and res.first_contact is not None \
                    and res.first_contact.interval_index == 0 \
                    and not res.first_contact.between_samples:
                # touching it where the run starts (after a contact): braking cannot undo
                # that, and every plan would be refused; it is left out
                near = [b for b in near if b.id != res.first_contact.obstacle_id]
                res = self._checker.check(traj) if self._set(near) else None
            if res is None:
                continue
            clear = min(clear, res.min_distance_m)
            if res.collides and res.first_contact is not None:
                i = res.first_contact.interval_index
                reasons.append(f"{what}: hits {res.first_contact.obstacle_id} at "
                               f"{float(s[min(i, n - 1)]):.1f} m")
            elif res.min_distance_m < p.margin_m:
                warnings.append(f"{what}: {res.min_distance_m:.2f} m from "
                                f"{res.closest_obstacle_id}")
        conflict = None
        if v0_mps is not None and runs:
            conflict = self._mover_conflict(runs[0], objects, abs(v0_mps), t0_s)
            if conflict is not None:
                warnings.append(conflict)
        v = Verdict(not reasons, len(runs), tuple(reasons), tuple(warnings), clear)
        if conflict is not None and v.ok:
            self.log.mover_conflicts += 1
            self.log.conflicts.append(conflict)
        self.log.runs_checked += len(runs)
        self.log.warnings += len(warnings)
        if v.ok:
            self.log.released += 1
        else:
            self.log.rejected += 1
            self.log.reasons.extend(reasons)
        return v


    def _mover_conflict(self, run: DriveRun, objects: Sequence[Any], v0_mps: float,
                        t0_s: float) -> str | None:
        """The first predicted mover the run's footprint meets on the fastest timing the
        caps allow (None: none, a reverse run, or no mover near)."""
        p = self.params
        if run.gear is Gear.REVERSE:
            return None
        movers = [ob for ob in objects if not self._static(ob)]
        if not movers:
            return None
        traj = _poses(run, p.step_m)
        s = np.linspace(0.0, run.path.length_m, traj.n)
        cap = np.interp(s, run.path.s_m, run.v_cap_mps)
        v = np.minimum(cap, np.sqrt(v0_mps * v0_mps + 2.0 * p.accel_mps2 * s))
        v = np.maximum(v, 0.5)
        t = t0_s + np.concatenate([[0.0], np.cumsum(np.diff(s) / (0.5 * (v[1:] + v[:-1])))])
        keep = t <= t0_s + p.mover_horizon_s
        if int(np.count_nonzero(keep)) < 2:
            return None
        timed = Trajectory(t[keep], traj.x_m[keep], traj.y_m[keep], traj.yaw_rad[keep])
        boxes = [ObstacleBox(str(ob.id), float(ob.x_m), float(ob.y_m),
                             float(getattr(ob, "yaw_rad", 0.0) or 0.0), float(ob.length_m),
                             float(ob.width_m), float(ob.vx_mps), float(ob.vy_mps))
                 for ob in movers]
        pred = [PredictedObstacle.constant_velocity(b, timed.t_s, t0_s) for b in boxes]
        self._checker.set_obstacles((), pred, timed.t_s)
        res = self._checker.check(timed)
        if not res.collides or res.first_contact is None:
            return None
        c = res.first_contact
        if c.interval_index == 0 and not c.between_samples:
            return None  # touching where the run starts: the safety monitor's case
        i = min(c.interval_index, timed.n - 1)
        return (f"run 1 ({run.gear}) meets mover {c.obstacle_id} at "
                f"{float(s[keep][i]):.1f} m, t+{float(timed.t_s[i] - t0_s):.1f} s")

    def _static(self, ob: Any) -> bool:
        moving = getattr(ob, "is_moving", None)
        if moving is not None:
            return not moving
        return math.hypot(ob.vx_mps, ob.vy_mps) < self.params.static_mps

    def _set(self, boxes: list[ObstacleBox]) -> bool:
        if not boxes:
            return False
        self._checker.set_obstacles(boxes)
        return True


def _own_kappa(run: DriveRun) -> Any:
    """The curvature samples of the part of ``run`` the behaviour shaped itself: a lane
    change run's change (its ``lane_change`` marks; the lane it then follows is the map's,
    whose intersections may be tighter than R_min in the RNDF itself), every sample of a
    turnaround move or a back-up."""
    path = run.path
    marks = run.marks_of("lane_change")
    if not marks or run.marks_of("turnaround") or run.marks_of("back_up"):
        return path.kappa_1pm
    keep = np.zeros(len(path.s_m), dtype=bool)
    for m in marks:
        end = m.end_s_m if m.end_s_m is not None else m.s_m
        keep |= (path.s_m >= m.s_m - 1e-6) & (path.s_m <= end + 1e-6)
    return path.kappa_1pm[keep]


def _poses(run: DriveRun, step_m: float) -> Trajectory:
    """The run's rear-axle poses every ``step_m`` (the car's heading; the time is an index)."""
    path = run.path
    n = max(int(math.ceil(path.length_m / step_m)), 1) + 1
    s = np.linspace(0.0, path.length_m, n)
    yaw = np.interp(s, path.s_m, path.yaw_rad)
    if run.gear is Gear.REVERSE:
        yaw = yaw + math.pi
    return Trajectory(np.arange(n, dtype=float), np.interp(s, path.s_m, path.x_m),
                      np.interp(s, path.s_m, path.y_m), yaw)


def _near_path(path: Any, box: ObstacleBox, range_m: float) -> bool:
    r = range_m + 0.5 * math.hypot(box.length_m, box.width_m)
    d2 = (path.x_m - box.x_m) ** 2 + (path.y_m - box.y_m) ** 2
    return bool(np.min(d2) <= r * r)
