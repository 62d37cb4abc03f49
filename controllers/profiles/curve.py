"""The braking-feasibility governor behind :meth:`SpeedProfiler.curve`: a forward/backward-pass
envelope is the target, and each ruckig step is accepted only if full-limit braking from its
end stays under every curvature cap ahead, so the result is jerk-limited and under the caps."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from ruckig import Trajectory

from controllers.profiles.model import (
    Phase,
    ProfileKind,
    ProfileLimits,
    ProfileStatus,
    SpeedProfile,
    _solve_phase_time,
    _trajectory_phases,
)


class CurveGovernor:
    """Time-stepping braking-feasibility governor behind :meth:`SpeedProfiler.curve`."""

    def __init__(
        self,
        limits: ProfileLimits,
        velocity: Callable[..., Trajectory],
        s: np.ndarray,
        cap: np.ndarray,
        env: np.ndarray,
        dt_s: float,
        max_steps: int,
    ) -> None:
        self.limits = limits
        # (v0, a0, v_target, out=None) -> the profiler's velocity-interface trajectory, into
        # ``out`` or the profiler's scratch trajectory
        self.velocity = velocity
        self._step = Trajectory(1)  # the step taken (the scratch is for feasibility checks)
        self.s = s
        self.cap = cap
        self.env = env
        self.dt = dt_s
        self.max_steps = max_steps
        lim = limits
        self.t_jerk = max(lim.max_accel_mps2, lim.max_decel_mps2) / lim.max_jerk_mps3
        self.n_brake_samples = 40

    def _excess_along(self, traj: Trajectory, s0: float, v_peak: float) -> float:
        """Largest speed above the caps [m/s] along ``traj`` started at arc length ``s0``
        (or an upper bound of it that is <= 0 when the trajectory is clearly below them);
        ``v_peak`` [m/s] bounds the trajectory's speed."""
        (s_end,), _, _ = traj.at_time(traj.duration)
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + s_end, side="right"))
        # cheap bound first: the fastest speed of the trajectory against the lowest cap on the
        # cell range it covers (caps are linear between nodes, so the end cells count too)
        lo_cell = max(i0 - 1, 0)
        cap_min = float(np.min(self.cap[lo_cell : min(max(i1, i0 + 1) + 1, len(self.cap))]))
        bound = v_peak - cap_min
        if bound <= 0.0:
            return bound
        t = np.linspace(0.0, traj.duration, self.n_brake_samples)
        prof = SpeedProfile(
            ProfileKind.CURVE, ProfileStatus.OK, tuple(_trajectory_phases(traj, 0.0, s0, 1))
        )
        smp = prof.sample_at(t)
        excess = float(np.max(smp.v_mps - np.interp(smp.s_m, self.s, self.cap)))
        i0 = int(np.searchsorted(self.s, s0, side="left"))
        i1 = int(np.searchsorted(self.s, smp.s_m[-1], side="right"))
        if i1 > i0:  # the grid nodes inside, so narrow cap dips are not stepped over
            v_at = np.interp(self.s[i0:i1], smp.s_m, smp.v_mps)
            excess = max(excess, float(np.max(v_at - self.cap[i0:i1])))
        return excess

    def _witness(self, s0: float, v0: float, a0: float) -> tuple[float, float]:
        """Is there a full-limit braking manoeuvre from (s0, v0, a0) that stays under the caps?

        Returns (excess [m/s], v_c [m/s]): the smallest cap excess of two witnesses, braking to
        ``v_c`` (the lowest cap within the stopping distance) and cruising, or braking to a
        stop. Braking is the pointwise-slowest motion, so a positive excess of both means the
        state is unsafe (up to the jerk lag of a non-stop witness); <= 0 means it is safe.
        """
        stop = self.velocity(v0, a0, 0.0)
        d_stop = float(stop.at_time(stop.duration)[0][0])
        v_peak = self._v_peak(v0, a0)
        excess_stop = self._excess_along(stop, s0, v_peak)
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + d_stop, side="right"))
        v_c = float(np.min(self.cap[i0 : max(i1, i0 + 1)]))
        if excess_stop > 1e-6 or v_c <= 1e-9:
            return excess_stop, v_c
        to_cap = self.velocity(v0, a0, min(v_c, v0))
        return min(excess_stop, max(self._excess_along(to_cap, s0, v_peak), -1.0)), v_c

    def _v_peak(self, v0: float, a0: float) -> float:
        """Highest speed [m/s] of a braking trajectory from (v0, a0): it still rises while
        the jerk takes a positive acceleration away."""
        return v0 + max(a0, 0.0) ** 2 / (2.0 * self.limits.max_jerk_mps3)

    def _binding_cap(self, s0: float, v0: float, a0: float) -> float:
        """The lowest cap [m/s] within the full-limit stopping distance from (s0, v0, a0)."""
        stop = self.velocity(v0, a0, 0.0)
        d_stop = float(stop.at_time(stop.duration)[0][0])
        i0 = min(int(np.searchsorted(self.s, s0, side="left")), len(self.s) - 1)
        i1 = int(np.searchsorted(self.s, s0 + d_stop, side="right"))
        return float(np.min(self.cap[i0 : max(i1, i0 + 1)]))

    def _safe(self, s0: float, v0: float, a0: float) -> bool:
        """The test used for accepting a step: the brake-to-cap witness alone.

        Accepting a step only when braking to the binding cap works (not merely braking to a
        stop) keeps the car from arriving at a curve still braking hard, which with a jerk
        limit would undershoot the cap."""
        v_c = self._binding_cap(s0, v0, a0)
        to_cap = self.velocity(v0, a0, min(v_c, v0))
        return self._excess_along(to_cap, s0, self._v_peak(v0, a0)) <= 1e-6

    def _target(self, s0: float, v0: float) -> float:
        """Envelope speed over the jerk lag ahead: the speed to steer towards."""
        look = v0 * self.t_jerk + 1.0
        i0 = int(np.searchsorted(self.s, s0, side="left"))
        i1 = int(np.searchsorted(self.s, s0 + look, side="right"))
        i0 = min(i0, len(self.s) - 1)
        return float(np.min(self.env[i0 : max(i1, i0 + 1)]))

    def run(self, v0: float, a0: float) -> SpeedProfile:
        s_end = float(self.s[-1])
        s, v, a, t = float(self.s[0]), v0, a0, 0.0
        phases: list[Phase] = []
        status = ProfileStatus.OK
        message = ""
        max_excess = max(0.0, self._witness(s, v, a)[0])
        if max_excess > 1e-6:
            status = ProfileStatus.CAP_EXCEEDED
            message = f"start state exceeds the curvature caps by {max_excess:.3f} m/s"
        v_goal = 0.0
        for _ in range(self.max_steps):
            if s >= s_end:
                break
            chosen = None
            v_tgt = self._target(s, v)
            v_c = self._binding_cap(s, v, a)
            # preference order: towards the envelope, hold, brake to the binding cap, stop
            for v_goal in (v_tgt, min(v, v_tgt), min(v_c, v_tgt), 0.0):
                traj = self.velocity(v, a, max(v_goal, 0.0), self._step)
                (s1,), (v1,), (a1,) = traj.at_time(self.dt)
                if v_goal == 0.0 or self._safe(s + s1, v1, a1):
                    chosen = traj
                    break
            assert chosen is not None
            new = _trajectory_phases(chosen, t, s, 1, until_s=self.dt)
            s1, v1, a1 = new[-1].state(new[-1].duration_s)
            if v1 <= 1e-9 and v_goal == 0.0 and s1 < s_end and v_tgt <= 1e-9:
                status = ProfileStatus.STEP_LIMIT
                message = "stopped before the path end"
                phases.extend(new)
                break
            phases.extend(new)
            excess = v1 - float(np.interp(s1, self.s, self.cap))
            max_excess = max(max_excess, excess)
            t = new[-1].t0_s + new[-1].duration_s
            s, v, a = s1, v1, a1
        else:
            status = ProfileStatus.STEP_LIMIT
            message = f"path end not reached after {self.max_steps} steps"
        if s > s_end and phases:
            # cut the last phase where it passes the path end
            last = phases[-1]
            tau = _solve_phase_time(last, s_end)
            phases[-1] = Phase(last.t0_s, tau, last.s0_m, last.v0_mps, last.a0_mps2, last.j_mps3)
        if not phases:
            phases.append(Phase(0.0, 0.0, s, v, a, 0.0))
        if status is ProfileStatus.OK and max_excess > 1e-3:
            status = ProfileStatus.CAP_EXCEEDED
            message = f"curvature caps exceeded by up to {max_excess:.3f} m/s"
        return SpeedProfile(
            ProfileKind.CURVE,
            status,
            tuple(phases),
            message,
            target_s_m=s_end,
            max_cap_excess_mps=max(max_excess, 0.0),
        )
