"""Lane-change NMPC in the Frenet frame of a reference centreline (CasADi, built once):
``LaneChangePlanner``, which holds one built core per obstacle-slot count and hands the warm
start between them.

The problem's data are in ``maneuvers.lane_change_problem``, the formulation in
``maneuvers.lane_change_nlp``, one built core and its per-tick solve in
``maneuvers.lane_change_core``.
"""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np

from maneuvers.codegen import CompiledNlp
from maneuvers.lane_change_core import NmpcCore
from maneuvers.lane_change_nlp import Layout
from maneuvers.lane_change_problem import (
    LaneChangeConfig,
    LaneChangeRequest,
)
from maneuvers.reference import ReferencePath
from maneuvers.result import ManeuverResult
from maneuvers.trajectory import Trajectory
from maneuvers.vehicle import VehicleParams


class LaneChangePlanner:
    """Frenet-frame lane-change NMPC: build once, ``solve`` every tick (warm-started).

    The formulations are built once: one with ``config.max_obstacles`` slots (unused slots
    parked far to the side), with ``config.obstacle_free_variant`` one without obstacle
    constraints for ticks with no obstacle (about half the constraints), and with
    ``config.count_variants`` one per count in between; each tick uses the smallest that holds
    its obstacles. The warm start moves between them: the primal point and bound multipliers
    have the same layout, the constraint multipliers are mapped row by row (obstacle rows start
    from zero).

    The planner keeps the last solution and multipliers for the next warm start; a failed
    solve clears them (the next solve is cold). ``reset()`` clears them explicitly.
    """

    def __init__(self, vehicle: VehicleParams | None = None,
                 config: LaneChangeConfig | None = None) -> None:
        self.vehicle = vehicle or VehicleParams()
        self.config = config or LaneChangeConfig()
        slots = {self.config.max_obstacles}
        if self.config.obstacle_free_variant:
            slots.add(0)
        if self.config.count_variants:
            slots.update(range(1, self.config.max_obstacles))
        self._cores = {m: NmpcCore(self.vehicle, replace(self.config, max_obstacles=m))
                       for m in sorted(slots)}
        self._last: NmpcCore | None = None
        # one solve at a time: the solver memory, the call buffers and the warm start are
        # per planner, and CasADi releases the GIL while it solves (one planner shared by two
        # threads crashed the process before this lock)
        self._lock = threading.Lock()

    @property
    def layout(self) -> Layout:
        """Index layout of the full (max-obstacle) formulation."""
        return self._cores[self.config.max_obstacles].layout

    @property
    def compiled_libraries(self) -> dict[int, CompiledNlp]:
        """Compiled NLP library per obstacle-slot count (empty without ``config.codegen``)."""
        libs = {m: core.compiled_library for m, core in self._cores.items()}
        return {m: lib for m, lib in libs.items() if lib is not None}

    def reset(self) -> None:
        """Forget the warm start (the next solve is cold)."""
        with self._lock:
            for core in self._cores.values():
                core.reset()
            self._last = None

    def solve(self, reference: ReferencePath, request: LaneChangeRequest, *,
              solver: str | None = None, warm_start: bool = True,
              max_iterations: int | None = None, t0_s: float = 0.0) -> ManeuverResult:
        """Solve one tick with the smallest core that holds the request's obstacles, one solve
        at a time; the arguments and the statuses are those of :meth:`NmpcCore.solve`."""
        with self._lock:
            return self._solve(reference, request, solver=solver, warm_start=warm_start,
                               max_iterations=max_iterations, t0_s=t0_s)

    def _solve(self, reference: ReferencePath, request: LaneChangeRequest, *,
               solver: str | None, warm_start: bool, max_iterations: int | None,
               t0_s: float) -> ManeuverResult:
        n_obs = len(request.obstacles)
        m = min((k for k in self._cores if k >= n_obs), default=self.config.max_obstacles)
        core = self._cores[m]
        last = self._last
        if warm_start and last is not None and last is not core:
            core.take_warm_start(last)
        if last is not None and last is not core:
            last.reset()
        res = core.solve(reference, request, solver=solver, warm_start=warm_start,
                         max_iterations=max_iterations, t0_s=t0_s)
        self._last = core
        return res

    def to_trajectory(self, reference: ReferencePath, z: np.ndarray, t0_s: float = 0.0) -> Trajectory:
        """Cartesian rear-axle trajectory of Frenet stage states z (shape (N + 1, 6))."""
        return self._cores[self.config.max_obstacles].to_trajectory(reference, z, t0_s)
