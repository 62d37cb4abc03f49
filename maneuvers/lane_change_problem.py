"""What a lane change is asked and tuned with: the Frenet state, the obstacles (constant-velocity
ellipses in (s, d), grown by the vehicle's disc cover), the NMPC's configuration and one tick's
request."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from maneuvers.codegen import DEFAULT_FLAGS
from maneuvers.lane_change_length import LaneChangeComfort

SOLVERS = ("ipopt", "fatrop", "rti")
PARKED_OFFSET_M = 500.0
"""Lateral offset of an unused obstacle slot [m]: far outside any corridor."""


@dataclass(frozen=True)
class FrenetState:
    """Rear-axle state in the Frenet frame of the reference (SI units).

    s_m: arc length along the reference [m]. d_m: lateral offset, + left [m].
    mu_rad: heading relative to the reference tangent [rad]. v_mps: speed [m/s].
    steer_rad: steering angle [rad]. accel_mps2: longitudinal acceleration [m/s^2].
    """

    s_m: float
    d_m: float
    mu_rad: float = 0.0
    v_mps: float = 0.0
    steer_rad: float = 0.0
    accel_mps2: float = 0.0

    def as_array(self) -> np.ndarray:
        """``[s, d, mu, v, steer, accel]``."""
        return np.array(
            [self.s_m, self.d_m, self.mu_rad, self.v_mps, self.steer_rad, self.accel_mps2],
            dtype=float,
        )


@dataclass(frozen=True)
class Obstacle:
    """An obstacle as an ellipse in the Frenet frame, predicted at constant velocity.

    s_m, d_m: centre at the request time [m]. vs_mps, vd_mps: velocity along/across [m/s].
    semi_s_m, semi_d_m: semi-axes along and across the reference [m].
    """

    s_m: float
    d_m: float
    semi_s_m: float
    semi_d_m: float
    vs_mps: float = 0.0
    vd_mps: float = 0.0

    @staticmethod
    def from_box(s_m: float, d_m: float, length_m: float, width_m: float,
                 vs_mps: float = 0.0, vd_mps: float = 0.0) -> Obstacle:
        """The ellipse circumscribing an axis-aligned box (semi-axes scaled by sqrt(2))."""
        k = math.sqrt(2.0)
        return Obstacle(s_m, d_m, 0.5 * length_m * k, 0.5 * width_m * k, vs_mps, vd_mps)

    def as_array(self) -> np.ndarray:
        return np.array([self.s_m, self.d_m, self.vs_mps, self.vd_mps, self.semi_s_m,
                         self.semi_d_m], dtype=float)


def inflate_ellipse(a_m: float, b_m: float, r_m: float, samples: int = 720) -> tuple[float, float]:
    """Semi-axes (a + k r, b + k r), k >= 1 minimal, of an ellipse that contains the ellipse
    (a, b) grown by a disc of radius r (its Minkowski sum with the disc).

    k = 1 is exact for a circle but NOT conservative for an eccentric ellipse (the grown
    shape bulges beyond (a + r, b + r) near the ends of the major axis); k is found by
    bisection on a dense boundary sample, plus 1 mm of slack. Memoised on the float values
    (numpy scalars and 0-d arrays included): a tracked car keeps its extents from tick to
    tick, and the bisection (~0.4 ms) would otherwise run on every tick for every obstacle.
    """
    return _inflate_ellipse(float(a_m), float(b_m), float(r_m), int(samples))


@functools.lru_cache(maxsize=1024)
def _inflate_ellipse(a_m: float, b_m: float, r_m: float, samples: int) -> tuple[float, float]:
    if r_m <= 0:
        return a_m, b_m
    t = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    nx, ny = b_m * np.cos(t), a_m * np.sin(t)
    scale = r_m / np.hypot(nx, ny)
    px = a_m * np.cos(t) + scale * nx
    py = b_m * np.sin(t) + scale * ny

    def inside(k: float) -> bool:
        return bool(np.all((px / (a_m + k * r_m)) ** 2 + (py / (b_m + k * r_m)) ** 2 <= 1.0))

    lo, hi = 1.0, 1.0 + max(a_m, b_m) / min(a_m, b_m)
    if inside(lo):
        return a_m + r_m + 1e-3, b_m + r_m + 1e-3
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if inside(mid) else (mid, hi)
    return a_m + hi * r_m + 1e-3, b_m + hi * r_m + 1e-3


@dataclass(frozen=True)
class LaneChangeConfig:
    """Formulation and solver settings of ``LaneChangePlanner`` (fixed at build time).

    horizon_steps / dt_s: N stages of dt seconds (horizon N dt).
    max_obstacles: obstacle slots; n_vehicle_discs: discs covering the footprint.
    obstacle_free_variant: also build the formulation without obstacle constraints and use
        it on ticks with no obstacle.
    count_variants: also build one formulation per obstacle count 1 .. max_obstacles - 1; a
        tick uses the smallest formulation that holds its obstacles, so a parked slot costs
        no constraint rows (one car ahead with two slots: 4.7 instead of 7.9 ms per warm tick,
        1.8 instead of 2.4 iterations). Each formulation adds ~0.6 s to the planner's build
        (and, with ``codegen``, one compiled library).
    solver: "ipopt" (default), "fatrop" or "rti" (SQP real-time iteration: one Gauss-Newton
        QP per tick, solved by OSQP, from the previous solution shifted; a tick without a
        warm start is solved by IPOPT, and a tick whose QP fails or whose new point violates
        a constraint by more than ``rti_max_violation`` falls back to a warm IPOPT solve; see
        ``maneuvers.rti``). max_iterations / tolerance: solver settings.
    prebuild_warm: build the warm-start solver with the planner (else on its first use: a
        one-shot planner never needs it; each instance costs ~0.3 s to build).
    rti_iterations: Gauss-Newton iterations per RTI tick (1 = the real-time iteration).
    rti_max_iterations: more iterations (up to this many) while the new point violates a
        constraint by more than ``rti_max_violation`` (a new lane change, a jump of the
        measured state); beyond them the tick falls back to IPOPT.
    rti_max_violation: largest constraint violation accepted after an RTI tick (metres for
        the corridor rows, the normalised ellipse distance for the obstacle rows).
    rti_qp_solver: the QP solver of the RTI (``maneuvers.rti.QP_SOLVERS``; HPIPM exploits
        the stage structure and is the fastest measured).
    corridor_margin_m: kept between every footprint corner and the corridor bounds [m].
    obstacle_margin_m: added to every obstacle ellipse's semi-axes [m].
    terminal_offset_tol_m / terminal_heading_tol_rad: "centred and aligned" at the end
        when the lane change completes inside the horizon.
    w_*: cost weights (lateral tracking, heading, speed, accel, steer, steer rate, jerk,
        lateral jerk); comfort: the lane-change reference profile's limits.
    codegen: the solver evaluates C code generated from the NLP and compiled with gcc (cached on
        disk by a hash of the generated source, the CasADi version and the flags; see
        ``maneuvers.codegen``) instead of CasADi's SX virtual machine: the same problem and
        iterates, 0.65-0.95x the warm tick time (IPOPT and FATROP; one library per solver).
        The first build of a new formulation compiles (~25 s at N = 50). codegen_dir: the
        cache directory (None = ``maneuvers.codegen.default_cache_dir()``); codegen_flags:
        gcc flags.
    """

    horizon_steps: int = 50
    dt_s: float = 0.1
    max_obstacles: int = 2
    obstacle_free_variant: bool = True
    count_variants: bool = True
    n_vehicle_discs: int = 3
    solver: str = "ipopt"
    max_iterations: int = 200
    tolerance: float = 1e-6
    corridor_margin_m: float = 0.1
    obstacle_margin_m: float = 0.2
    terminal_offset_tol_m: float = 0.05
    terminal_heading_tol_rad: float = 0.01
    w_lateral: float = 1.0
    w_heading: float = 1.0
    w_speed: float = 0.5
    w_accel: float = 0.1
    w_steer: float = 1.0
    w_steer_rate: float = 10.0
    w_jerk: float = 0.1
    w_lat_jerk: float = 0.05
    comfort: LaneChangeComfort = field(default_factory=LaneChangeComfort)
    codegen: bool = False
    codegen_dir: str | None = None
    codegen_flags: tuple[str, ...] = DEFAULT_FLAGS
    prebuild_warm: bool = True
    rti_iterations: int = 1
    rti_max_iterations: int = 4
    rti_max_violation: float = 0.02
    rti_qp_solver: str = "hpipm"

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"LaneChangeConfig.solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.horizon_steps < 2:
            raise ValueError(f"LaneChangeConfig.horizon_steps must be >= 2, got {self.horizon_steps}")
        for name in ("dt_s", "tolerance", "terminal_offset_tol_m", "terminal_heading_tol_rad"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"LaneChangeConfig.{name} must be finite and > 0, got {v!r}")
        if self.rti_iterations < 1 or self.rti_max_iterations < self.rti_iterations or not (
                math.isfinite(self.rti_max_violation) and self.rti_max_violation > 0):
            raise ValueError("LaneChangeConfig: 1 <= rti_iterations <= rti_max_iterations and a "
                             f"finite rti_max_violation > 0 required, got {self.rti_iterations}, "
                             f"{self.rti_max_iterations}, {self.rti_max_violation!r}")
        if self.max_obstacles < 0 or self.n_vehicle_discs < 1 or self.max_iterations < 1:
            raise ValueError("LaneChangeConfig: max_obstacles >= 0, n_vehicle_discs >= 1, "
                             "max_iterations >= 1 required")


@dataclass(frozen=True)
class LaneChangeRequest:
    """What changes per tick.

    state: current rear-axle Frenet state.
    target_offset_m: lateral offset of the target lane's centre [m] (0 = stay in lane).
    target_speed_mps: speed to track [m/s].
    corridor_min_m / corridor_max_m: lateral bounds of the drivable corridor (current +
        target lane) [m]; scalars or arrays of N + 1 stage values.
    obstacles: at most ``config.max_obstacles`` obstacles.
    start_s_m / start_offset_m: where the lane change began (the quintic reference starts
        there); None = at the current state.
    length_m: length of the lateral reference profile [m]; None = the comfortable length.
    """

    state: FrenetState
    target_offset_m: float
    target_speed_mps: float
    corridor_min_m: float | np.ndarray
    corridor_max_m: float | np.ndarray
    obstacles: tuple[Obstacle, ...] = ()
    start_s_m: float | None = None
    start_offset_m: float | None = None
    length_m: float | None = None
