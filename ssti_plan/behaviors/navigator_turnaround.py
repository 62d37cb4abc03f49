"""The Navigator's turnarounds (a part of :class:`~ssti_plan.behaviors.navigator.Navigator`):
the turnaround planner, built on first use; the road a turnaround must stay on; the hold at
a cusp for an approaching mover (issue 15.5), and how long the remaining moves take.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from maneuvers import TurnaroundConfig
from rndf import network_geometry
from ssti_plan.behaviors.navigator_types import NavigatorParts, NavOutput
from ssti_plan.behaviors.turnaround import TurnaroundBehavior
from ssti_plan.behaviors.turnaround_region import lane_paths_region
from ssti_plan.cim import CimEgo, Decision
from ssti_plan.drive_plan import PlanError
from ssti_plan.messages import EgoState, Event, Gear, TurnSignal

#: a turnaround holds for an oncoming mover at a cusp where the car leaves this much room
#: beside the mover's path [m]
HOLD_CLEAR_M = 0.3
#: the average speed of a turnaround move as a share of its speed cap, and the stand at each
#: cusp [s] (the remaining time of a turnaround)
MOVE_SPEED_SHARE = 0.5
CUSP_STAND_S = 1.5


class Turnarounds(NavigatorParts):
    """The turnaround steps of the Navigator (its state: the planner and its config, the
    move being driven)."""

    _turnaround: TurnaroundBehavior | None
    _turnaround_config: TurnaroundConfig | None
    _run_index: int

    @property
    def turnaround(self) -> TurnaroundBehavior:
        if self._turnaround is None:
            self._turnaround = TurnaroundBehavior(self.vehicle, self._turnaround_config)
        return self._turnaround

    def _turn_hold(self, d: Decision, ego: EgoState, tracks: Sequence[Any],
                   events: list[Event], where: str) -> NavOutput:
        """Hold the turnaround at a cusp for an approaching mover (issue 15.5). The cusp is
        chosen once, when the hold begins: where the car stands when it is at rest (at a
        cusp), else the end of the current move, or of the next one when the car there
        leaves the mover's lane free and at the first it does not (a K-turn's forward moves
        end across the opposing lane, its reverse moves back in the ego's lane). The car
        drives to that cusp and stands there (speed 0) until the CIM releases the hold."""
        k = self._run_index
        if self._hold_run is None:
            at_rest = abs(ego.v_mps) <= self.params.stopped_mps
            options = ([k] if at_rest else []) + [k + 1, k + 2]
            options = [j for j in options if j <= len(self._turn_runs)]
            tr = next((t for t in tracks if str(t.id) == d.lead_id), None)
            half = 0.5 * (tr.width_m if tr is not None else self.vehicle.width_m)
            clear = [self._cusp_clearance_m(j, ego, d.target_lane, half) for j in options]
            pick = next((j for j, c in zip(options, clear, strict=True)
                         if c >= HOLD_CLEAR_M), None)
            if pick is None:
                pick = options[max(range(len(options)), key=lambda i: (clear[i], -i))]
            self._hold_run = pick
            c = clear[options.index(pick)]
            events.append(Event(ego.t_s, "turn_hold", where,
                                f"{d.reason}: at the cusp before move {pick + 1} "
                                f"({c:.1f} m clear of its path)"))
        if k >= self._hold_run:
            return NavOutput(stop_ahead_m=0.0, speed_cap_mps=0.0, signal=TurnSignal.LEFT)
        return NavOutput(signal=TurnSignal.LEFT)

    def _cusp_clearance_m(self, j: int, ego: EgoState, lane: int | None,
                          half_width_m: float) -> float:
        """How far the car's footprint at the start of move ``j`` (where it stands now when
        ``j`` is the current move; ``j`` = the number of moves: the end) stays from the
        centreline of MLR lane ``lane`` (the mover's path), less the mover's half width [m];
        negative when it reaches across; inf without a lane."""
        if lane is None or not 0 <= lane < len(self.mlr):
            return math.inf
        if j == 0 or j == self._run_index and abs(ego.v_mps) <= self.params.stopped_mps:
            x, y, heading = ego.x_m, ego.y_m, ego.yaw_rad
        else:
            run = self._turn_runs[j - 1]
            x, y = float(run.path.x_m[-1]), float(run.path.y_m[-1])
            heading = float(run.path.yaw_rad[-1]) + (math.pi if run.gear is Gear.REVERSE
                                                     else 0.0)
        poly = self.mlr[lane].polyline
        v = self.vehicle
        c, s = math.cos(heading), math.sin(heading)
        lats = []
        for a in (-v.rear_overhang_m, v.length_m - v.rear_overhang_m):
            for b in (-0.5 * v.width_m, 0.5 * v.width_m):
                lats.append(poly.project(x + a * c - b * s, y + a * s + b * c).lateral_m)
        if min(lats) < 0.0 < max(lats):
            return -half_width_m - min(-min(lats), max(lats))  # across its path
        return min(abs(q) for q in lats) - half_width_m

    def _turn_region(self, cim_ego: CimEgo) -> tuple[Any, Any]:
        """(region, lane path): the real road a turnaround must stay on and the ego lane's
        centreline (the turn may start elsewhere along it). The region: the ego's lane and
        the opposing lanes of its segment, as the corner-filleted paths the car drives
        (``DrivePlanner.lane_path``, the simulator's road) buffered by half their width, the
        ground between them, 0.5 m around (``lane_paths_region``; the straight rectangle's
        corners leave it where the road bends). (None, None) outside a lane."""
        lane = self.mlr[cim_ego.lane].lane
        if lane is None:
            return None, None
        geo = network_geometry(self.paths.net, self.paths.default_lane_width_m)
        try:
            ids = [lane, *geo.neighbors(lane).opposing]
            paths = [self.paths.lane_path(i)[0] for i in ids]
            widths = [self.paths.net.lane(i).width_m or self.paths.default_lane_width_m
                      for i in ids]
            return lane_paths_region([(q.xy, w) for q, w in zip(paths, widths, strict=True)]
                                     ), paths[0]
        except (KeyError, ValueError, PlanError):
            return None, None


def _moves_time_s(runs: Sequence[Any]) -> float:
    """About how long the turnaround moves ``runs`` take [s]."""
    t = 0.0
    for r in runs:
        v = max(MOVE_SPEED_SHARE * float(np.max(r.v_cap_mps)), 0.3)
        t += r.path.length_m / v + CUSP_STAND_S
    return t
