"""Lane-change NMPC in the Frenet frame of a reference centreline (CasADi, built once).

Decision variables, stage-wise (the layout FATROP's structure detection needs)::

    w = [z_0, u_0, z_1, u_1, ..., z_{N-1}, u_{N-1}, z_N]
    z = [s, d, mu, v, steer, accel]     u = [steer_rate, jerk]

Everything that changes per tick is a parameter ``p`` (see ``_Layout``): the initial state,
the reference curvature at each stage, the lateral reference and the corridor bounds at each
stage, the target speed, the terminal offset and its tolerances, and ``max_obstacles``
obstacle slots (constant-velocity ellipses in (s, d); unused slots are parked far to the
side). The solver is built once per (solver, warm/cold, iteration cap) and re-solved with new
parameters, warm-started from the previous solution shifted by one stage and its multipliers.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from maneuvers.codegen import DEFAULT_FLAGS, CompiledNlp, compiled_nlp
from maneuvers.dynamics import N_CONTROLS, N_STATES, frenet_ode, rk4
from maneuvers.fastcall import BufferedFunction
from maneuvers.lane_change_length import LaneChangeComfort, lane_change_length, quintic_offset
from maneuvers.reference import ReferencePath
from maneuvers.result import ManeuverResult, ManeuverStatus, status_from_ipopt
from maneuvers.rti import RtiQp, RtiSettings
from maneuvers.trajectory import FORWARD, Trajectory
from maneuvers.vehicle import VehicleParams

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


def _rw(weight: float, dt_s: float) -> float:
    """The residual scale of a cost term ``weight e^2 dt_s``: sqrt(weight dt_s)."""
    return math.sqrt(weight * dt_s)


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


@dataclass(frozen=True, eq=False)
class TickInputs:
    """What one tick feeds the solver: the parameter vector p and the per-stage inputs it was
    built from (predicted arc length [m], lateral reference [m], reference curvature [1/m],
    corridor bounds [m], N + 1 values each; kappa has N) and the reference length [m]."""

    p: np.ndarray
    s_pred_m: np.ndarray
    d_ref_m: np.ndarray
    kappa_1pm: np.ndarray
    d_lo_m: np.ndarray
    d_hi_m: np.ndarray
    length_m: float


@dataclass(frozen=True)
class _Layout:
    """Index bookkeeping of w, p and g (stage-wise, so a solution can be shifted)."""

    n: int
    nz: int
    nu: int
    n_obs: int
    n_path: int  # path constraints per stage (same for every stage)

    @property
    def stage_w(self) -> int:
        return self.nz + self.nu

    @property
    def nw(self) -> int:
        return self.n * self.stage_w + self.nz

    def z_index(self, k: int) -> slice:
        return slice(k * self.stage_w, k * self.stage_w + self.nz)

    def u_index(self, k: int) -> slice:
        a = k * self.stage_w + self.nz
        return slice(a, a + self.nu)

    def _stage_start(self, k: int) -> int:
        if k == 0:
            return 0
        return (2 * self.nz + self.n_path) + (k - 1) * (self.nz + self.n_path)

    def dyn_rows(self, k: int) -> np.ndarray:
        """Rows of the dynamics constraints z_{k+1} - F(z_k, u_k) (k < N)."""
        a = self._stage_start(k)
        return np.arange(a, a + self.nz)

    def path_rows(self, k: int) -> np.ndarray:
        """Rows of the path constraints of stage k (0..N)."""
        a = self._stage_start(k) + (2 * self.nz if k == 0 else self.nz)
        if k == self.n:
            a = self._stage_start(k)
        return np.arange(a, a + self.n_path)


class _NmpcCore:
    """One built formulation (a fixed number of obstacle slots) and its solver instances.

    Keeps the last solution and multipliers for the next warm start; a failed solve clears
    them (the next solve is cold).
    """

    def __init__(self, vehicle: VehicleParams | None = None,
                 config: LaneChangeConfig | None = None) -> None:
        self.vehicle = vehicle or VehicleParams()
        self.config = config or LaneChangeConfig()
        self._compiled_libs: dict[str, CompiledNlp] = {}
        self._build()
        self._solvers: dict[tuple[str, bool, int], BufferedFunction] = {}
        self._warm: dict[str, np.ndarray] | None = None
        # build the default solvers now so the first tick does not pay for it (RTI: IPOPT
        # seeds a tick without a warm start and is its fallback)
        nlp_name = "ipopt" if self.config.solver == "rti" else self.config.solver
        self._solver(nlp_name, warm=False, max_iter=self.config.max_iterations)
        if self.config.prebuild_warm:
            self._solver(nlp_name, warm=True, max_iter=self.config.max_iterations)
        self._rti: RtiQp | None = None
        if self.config.solver == "rti":
            self._rti_qp()
        self.rti_fallbacks = 0
        """RTI ticks that fell back to a warm IPOPT solve (QP failure or violation)."""

    # ------------------------------------------------------------------ formulation
    def _build(self) -> None:
        cfg, veh = self.config, self.vehicle
        n, nz, nu, m = cfg.horizon_steps, N_STATES, N_CONTROLS, cfg.max_obstacles
        centres, disc_r = veh.disc_cover(cfg.n_vehicle_discs)
        self._disc_radius = disc_r
        corners = veh.corner_offsets()
        L = veh.wheelbase_m
        dt = cfg.dt_s

        p_x0 = ca.SX.sym("x0", nz)
        p_kappa = ca.SX.sym("kappa", n)
        p_dref = ca.SX.sym("dref", n + 1)
        p_vref = ca.SX.sym("vref")
        p_term = ca.SX.sym("term", 3)  # d_terminal, offset tol, heading tol
        p_obs = ca.SX.sym("obs", 6 * m)  # per slot: s, d, vs, vd, a, b
        p = ca.vertcat(p_x0, p_kappa, p_dref, p_vref, p_term, p_obs)
        self._p_sizes = {"x0": nz, "kappa": n, "dref": n + 1, "vref": 1, "term": 3, "obs": 6 * m}

        zs = [ca.SX.sym(f"z{k}", nz) for k in range(n + 1)]
        us = [ca.SX.sym(f"u{k}", nu) for k in range(n)]
        w_parts: list[ca.SX] = []
        for k in range(n):
            w_parts += [zs[k], us[k]]
        w_parts.append(zs[n])
        w = ca.vertcat(*w_parts)

        z_sym = ca.SX.sym("z", nz)
        u_sym = ca.SX.sym("u", nu)
        k_sym = ca.SX.sym("k")
        step = ca.Function(
            "step", [z_sym, u_sym, k_sym],
            [rk4(lambda z: frenet_ode(z, u_sym, k_sym, L), z_sym, dt)],
            ["z", "u", "kappa"], ["z_next"],
        )
        self._step = BufferedFunction(step)

        def lat_jerk(z: ca.SX, u: ca.SX) -> ca.SX:
            v, st, a = z[3], z[4], z[5]
            tn = ca.tan(st)
            return (2.0 * v * a * tn + v * v * (1.0 + tn * tn) * u[0]) / L

        def path(k: int, z: ca.SX) -> tuple[list[ca.SX], list[float], list[float]]:
            g, lo, hi = [], [], []
            d, mu = z[1], z[2]
            # corner lateral offsets: two-sided, bounds set per solve from the corridor
            for cx, cy in corners:
                g.append(d + cx * ca.sin(mu) + cy * ca.cos(mu))
                lo.append(-ca.inf)
                hi.append(ca.inf)
            g.append(z[3] * z[3] * ca.tan(z[4]) / L)
            lo.append(-veh.max_lat_accel_mps2)
            hi.append(veh.max_lat_accel_mps2)
            t_k = k * dt
            for j in range(m):
                o = p_obs[6 * j: 6 * j + 6]
                so = o[0] + o[2] * t_k
                do = o[1] + o[3] * t_k
                a = o[4]  # already grown by the disc radius + margin (inflate_ellipse)
                b = o[5]
                for c in centres:
                    es = (z[0] + c * ca.cos(mu) - so) / a
                    ed = (d + c * ca.sin(mu) - do) / b
                    g.append(es * es + ed * ed)
                    lo.append(1.0)
                    hi.append(ca.inf)
            return g, lo, hi

        # g layout (the order FATROP's structure detection accepts): for stage k < N
        # [dyn_k (nz), (k == 0: z_0 - x0 (nz)), path_k]; then [path_N, terminal (2)]
        g_all: list[ca.SX] = []
        lbg: list[float] = []
        ubg: list[float] = []
        eq: list[bool] = []
        resid: list[ca.SX] = []
        for k in range(n):
            g_all.append(zs[k + 1] - step(zs[k], us[k], p_kappa[k]))
            lbg += [0.0] * nz
            ubg += [0.0] * nz
            eq += [True] * nz
            if k == 0:
                g_all.append(zs[0] - p_x0)
                lbg += [0.0] * nz
                ubg += [0.0] * nz
                eq += [True] * nz
            gk, lo, hi = path(k, zs[k])
            g_all += gk
            lbg += lo
            ubg += hi
            eq += [False] * len(gk)
            z, u = zs[k], us[k]
            # the cost is a sum of squared residuals (so the RTI solver can use its
            # Gauss-Newton Hessian): each term w e^2 dt is (sqrt(w dt) e)^2
            resid += [
                _rw(cfg.w_lateral, dt) * (z[1] - p_dref[k]), _rw(cfg.w_heading, dt) * z[2],
                _rw(cfg.w_speed, dt) * (z[3] - p_vref), _rw(cfg.w_accel, dt) * z[5],
                _rw(cfg.w_steer, dt) * z[4], _rw(cfg.w_steer_rate, dt) * u[0],
                _rw(cfg.w_jerk, dt) * u[1], _rw(cfg.w_lat_jerk, dt) * lat_jerk(z, u),
            ]
        zn = zs[n]
        gk, lo, hi = path(n, zn)
        g_all += gk
        lbg += lo
        ubg += hi
        eq += [False] * len(gk)
        n_path = len(gk)
        e_d = zn[1] - p_term[0]
        g_all += [e_d / p_term[1], zn[2] / p_term[2]]
        lbg += [-1.0, -1.0]
        ubg += [1.0, 1.0]
        eq += [False] * 2
        dt_n = dt * 10.0
        resid += [
            _rw(cfg.w_lateral, dt_n) * (zn[1] - p_dref[n]), _rw(cfg.w_heading, dt_n) * zn[2],
            _rw(cfg.w_speed, dt_n) * (zn[3] - p_vref), _rw(cfg.w_steer, dt_n) * zn[4],
        ]
        r_all = ca.vertcat(*resid)
        cost = ca.sumsqr(r_all)

        self._layout = _Layout(n=n, nz=nz, nu=nu, n_obs=m, n_path=n_path)
        # index maps (built once): where z_k / u_k sit in w, and the one-stage shift
        lay = self._layout
        self._zidx = np.array([np.arange(lay.nw)[lay.z_index(k)] for k in range(n + 1)])
        uidx = np.array([np.arange(lay.nw)[lay.u_index(k)] for k in range(n)])
        self._uidx = uidx
        self._kappa_guess: np.ndarray | None = None
        src = np.arange(lay.nw)
        for k in range(n + 1):
            src[self._zidx[k]] = self._zidx[min(k + 1, n)]
        for k in range(n):
            src[uidx[k]] = uidx[min(k + 1, n - 1)]
        self._w_shift_src = src
        gsrc = np.arange(len(lbg))
        for k in range(n):
            gsrc[lay.dyn_rows(k)] = lay.dyn_rows(min(k + 1, n - 1))
            gsrc[lay.path_rows(k)] = lay.path_rows(k + 1)
        self._g_shift_src = gsrc
        obstacle_rows = np.concatenate([lay.path_rows(k)[5:] for k in range(n + 1)])
        keep = np.ones(len(lbg), dtype=bool)
        keep[obstacle_rows] = False
        self.common_rows = np.flatnonzero(keep)
        """Rows shared by every slot count, in the same order (warm start across cores)."""
        self._corner_rows = np.concatenate(
            [self._layout.path_rows(k)[:4] for k in range(n + 1)]
        )
        self._nlp = {"x": w, "p": p, "f": cost, "g": ca.vertcat(*g_all)}
        self._residual = r_all
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        self.n_constraints = len(lbg)
        self._equality = eq

        # simple bounds
        lbz = [-ca.inf, -ca.inf, -math.pi / 2, 0.0, -veh.max_steer_rad, -veh.max_decel_mps2]
        ubz = [ca.inf, ca.inf, math.pi / 2, veh.max_speed_mps, veh.max_steer_rad, veh.max_accel_mps2]
        lbu = [-veh.max_steer_rate_radps, -veh.max_jerk_mps3]
        ubu = [veh.max_steer_rate_radps, veh.max_jerk_mps3]
        lbx, ubx = [], []
        for _ in range(n):
            lbx += lbz + lbu
            ubx += ubz + ubu
        lbx += lbz
        ubx += ubz
        self._lbx = np.array(lbx, dtype=float)
        self._ubx = np.array(ubx, dtype=float)

    def _solver(self, name: str, warm: bool, max_iter: int) -> BufferedFunction:
        key = (name, warm, max_iter)
        sol = self._solvers.get(key) if hasattr(self, "_solvers") else None
        if sol is not None:
            return sol
        cfg = self.config
        # calc_lam_p: the parameter multipliers would cost a Jacobian of the Lagrangian in
        # the parameters on every solve (~1 ms) and nobody reads them
        opts: dict = {"expand": True, "print_time": False, "error_on_fail": False,
                      "calc_lam_p": False}
        if name == "ipopt":
            ip = {
                "print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": cfg.tolerance,
                "acceptable_tol": 1e-4, "acceptable_iter": 5,
                # MUMPS redoes its analysis on every solve (CasADi rebuilds IPOPT's algorithm
                # per call): AMD ordering and no scaling/permutation passes make that cheapest
                # on this banded KKT system, measured 0.8x the automatic choices' solve time
                "mumps_pivot_order": 0, "mumps_scaling": 0, "mumps_permuting_scaling": 0,
            }
            if warm:
                # a shifted solution is near-optimal: start the barrier small (2e-7: below
                # tol the first Newton step usually converges, mean 1.4 iterations instead of
                # 2.2 at 1e-6) and skip the gradient-based rescaling (the variables are
                # already in SI units of O(1..100))
                ip.update({
                    "warm_start_init_point": "yes", "mu_init": 2e-7, "nlp_scaling_method": "none",
                    "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
                    "warm_start_slack_bound_push": 1e-6, "warm_start_bound_frac": 1e-6,
                    "warm_start_slack_bound_frac": 1e-6,
                })
            opts["ipopt"] = ip
        else:
            opts.update({
                "structure_detection": "auto",
                "equality": self._equality,
                "fatrop": {"print_level": 0, "max_iter": max_iter, "tol": cfg.tolerance},
            })
            if warm:
                # FATROP (CasADi interface) takes no multiplier warm start: a small initial
                # barrier parameter is what makes the shifted primal guess pay off
                opts["fatrop"].update({"mu_init": 1e-6})
        nlp: dict | str = self._nlp
        if cfg.codegen:
            nlp = str(self._compiled(name, opts).path)
            opts.pop("expand")  # the compiled functions replace the expanded SX ones
        sol = BufferedFunction(ca.nlpsol(f"lane_change_{name}", name, nlp, opts))
        self._solvers[key] = sol
        return sol

    def _compiled(self, name: str, opts: dict) -> CompiledNlp:
        """The compiled NLP library of this formulation for solver ``name`` (built or found
        once per core and solver; the functions do not depend on warm/cold or the cap)."""
        lib = self._compiled_libs.get(name)
        if lib is None:
            cfg = self.config
            lib = compiled_nlp(f"lane_change_m{cfg.max_obstacles}", self._nlp, cfg.codegen_dir,
                               tuple(cfg.codegen_flags), plugin=name, plugin_options=opts)
            self._compiled_libs[name] = lib
        return lib

    @property
    def compiled_library(self) -> CompiledNlp | None:
        """The ``CompiledNlp`` of ``config.solver`` (None without ``config.codegen``)."""
        return self._compiled_libs.get(self.config.solver) if self.config.codegen else None

    # ------------------------------------------------------------------ per tick
    def reset(self) -> None:
        """Forget the warm start (the next solve is cold)."""
        self._warm = None

    @property
    def layout(self) -> _Layout:
        return self._layout

    def _predicted_s(self, x0: np.ndarray, vref: float) -> np.ndarray:
        lay = self._layout
        dt = self.config.dt_s
        if self._warm is not None:
            s = self._warm["x"][self._w_shift_src[self._zidx[:, 0]]]
            s = s - s[0] + x0[0]
            s[-1] = s[-2] + (s[-2] - s[-3])
            return s
        t = np.arange(lay.n + 1) * dt
        v = max(x0[3], 0.0)
        a = np.clip(vref - v, -self.vehicle.max_decel_mps2, self.vehicle.max_accel_mps2)
        return x0[0] + v * t + 0.25 * a * t**2

    def parameters(self, reference: ReferencePath, request: LaneChangeRequest) -> TickInputs:
        """The parameter vector and the per-stage inputs of ``request``."""
        lay, cfg = self._layout, self.config
        x0 = request.state.as_array()
        s_pred = self._predicted_s(x0, request.target_speed_mps)
        start_s = request.state.s_m if request.start_s_m is None else request.start_s_m
        start_d = request.state.d_m if request.start_offset_m is None else request.start_offset_m
        h = request.target_offset_m - start_d
        length = request.length_m
        if length is None:
            if abs(h) < 1e-6:
                length = 1.0
            else:
                v_lc = max(request.target_speed_mps, request.state.v_mps, 0.5)
                length = lane_change_length(v_lc, h, self.vehicle, cfg.comfort).comfortable_m
        dref = quintic_offset(s_pred, start_s, length, start_d, request.target_offset_m)
        kappa = reference.curvature(s_pred[:-1])
        lo = np.broadcast_to(np.asarray(request.corridor_min_m, dtype=float), (lay.n + 1,))
        hi = np.broadcast_to(np.asarray(request.corridor_max_m, dtype=float), (lay.n + 1,))
        completes = s_pred[-1] >= start_s + length
        if completes:
            term = [request.target_offset_m, cfg.terminal_offset_tol_m, cfg.terminal_heading_tol_rad]
        else:
            term = [request.target_offset_m, 1e3, 0.5]
        obs = np.zeros((lay.n_obs, 6))
        obs[:, 0] = request.state.s_m
        obs[:, 1] = PARKED_OFFSET_M
        obs[:, 4] = 1.0
        obs[:, 5] = 1.0
        grow = self._disc_radius + cfg.obstacle_margin_m
        for j, o in enumerate(request.obstacles):
            obs[j] = o.as_array()
            obs[j, 4], obs[j, 5] = inflate_ellipse(o.semi_s_m, o.semi_d_m, grow)
        p = np.concatenate([x0, kappa, dref, [request.target_speed_mps], term, obs.ravel()])
        return TickInputs(p, s_pred, dref, kappa, np.array(lo), np.array(hi), float(length))

    def _initial_guess(self, x0: np.ndarray, p_dref: np.ndarray, s_pred: np.ndarray,
                       vref: float) -> np.ndarray:
        lay = self._layout
        if self._warm is not None:
            w = self._warm["x"][self._w_shift_src]
            # the shift repeats the last stage; the dynamics put it one step further on (a
            # repeated stage would leave a v dt violation for the first iteration to remove)
            n = lay.n
            kappa_n = self._kappa_guess[n - 1] if self._kappa_guess is not None else 0.0
            out = self._step({"z": w[self._zidx[n - 1]], "u": w[self._uidx[n - 1]],
                              "kappa": kappa_n})
            w[self._zidx[n]] = out["z_next"]
        else:
            # cold: a kinematically consistent guess along the lateral reference (heading
            # from its slope, steering from its curvature); an inconsistent guess (mu = 0
            # while d moves) stalls IPOPT's line search at low speed
            w = np.zeros(lay.nw)
            v = max(x0[3], 0.0)
            ds = np.maximum(np.diff(s_pred), 1e-3)
            slope = np.diff(p_dref) / ds
            mu = np.arctan(np.concatenate([slope, slope[-1:]]))
            dmu = np.diff(mu) / ds
            kappa = self._kappa_guess if self._kappa_guess is not None else 0.0
            steer = np.arctan(self.vehicle.wheelbase_m * (np.concatenate([dmu, dmu[-1:]]) + kappa))
            steer = np.clip(steer, -self.vehicle.max_steer_rad, self.vehicle.max_steer_rad)
            z = np.column_stack([s_pred, p_dref, mu, np.full(lay.n + 1, v), steer,
                                 np.zeros(lay.n + 1)])
            w[self._zidx] = z
            rate = np.clip(np.diff(steer) / self.config.dt_s, -self.vehicle.max_steer_rate_radps,
                           self.vehicle.max_steer_rate_radps)
            w[self._uidx[:, 0]] = rate
        w[self._zidx[0]] = x0
        return w

    def _shift_multipliers(self, lam: np.ndarray, kind: str) -> np.ndarray:
        """Multipliers of the previous solve shifted one stage (same permutation as w)."""
        return lam[self._w_shift_src] if kind == "x" else lam[self._g_shift_src]

    def solve(self, reference: ReferencePath, request: LaneChangeRequest, *,
              solver: str | None = None, warm_start: bool = True,
              max_iterations: int | None = None, t0_s: float = 0.0) -> ManeuverResult:
        """Solve one tick. Never raises for bad numbers: NaN input, an iteration cap or an
        infeasible corridor come back as a status.

        solver: override ``config.solver`` ("ipopt" or "fatrop"); warm_start=False forces a
        cold solve; max_iterations overrides the cap (a separate, cached solver instance);
        t0_s: time stamp of the first trajectory sample [s].
        """
        cfg, lay = self.config, self._layout
        name = solver or cfg.solver
        if name not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {name!r}")
        if len(request.obstacles) > lay.n_obs:
            return self._fail(ManeuverStatus.INVALID_INPUT,
                              f"{len(request.obstacles)} obstacles but only {lay.n_obs} slots")
        x0 = request.state.as_array()
        scalars = np.concatenate([x0, [request.target_offset_m, request.target_speed_mps],
                                  np.ravel(request.corridor_min_m), np.ravel(request.corridor_max_m)]
                                 + [o.as_array() for o in request.obstacles])
        if not np.all(np.isfinite(scalars)):
            self.reset()
            return self._fail(ManeuverStatus.INVALID_INPUT, "non-finite value in the request")
        # a cold solve must not depend on the previous one: the predicted arc lengths of
        # ``parameters`` follow the warm solution when there is one
        use_warm = warm_start and self._warm is not None and self._warm.get("solver") == name
        if not use_warm:
            self._warm = None
        try:
            tick = self.parameters(reference, request)
        except ValueError as exc:
            self.reset()
            return self._fail(ManeuverStatus.INVALID_INPUT, str(exc))
        dlo, dhi = tick.d_lo_m, tick.d_hi_m
        width = np.min(dhi - dlo) - 2.0 * cfg.corridor_margin_m
        if width < self.vehicle.width_m:
            self.reset()
            return self._fail(ManeuverStatus.INFEASIBLE,
                              f"corridor {width + 2 * cfg.corridor_margin_m:.3f} m wide is narrower "
                              f"than the vehicle ({self.vehicle.width_m} m) plus margins")
        self._kappa_guess = np.concatenate([tick.kappa_1pm, tick.kappa_1pm[-1:]])
        x_init = self._initial_guess(x0, tick.d_ref_m, tick.s_pred_m, request.target_speed_mps)
        lbg = self._lbg.copy()
        ubg = self._ubg.copy()
        lbg[self._corner_rows] = np.repeat(dlo + cfg.corridor_margin_m, 4)
        ubg[self._corner_rows] = np.repeat(dhi - cfg.corridor_margin_m, 4)
        args = {"x0": x_init, "p": tick.p, "lbx": self._lbx, "ubx": self._ubx, "lbg": lbg, "ubg": ubg}
        if use_warm:
            args["lam_x0"] = self._shift_multipliers(self._warm["lam_x"], "x")
            args["lam_g0"] = self._shift_multipliers(self._warm["lam_g"], "g")
        if name == "rti":
            if use_warm:
                rti = self._solve_rti(reference, tick, x_init, lbg, ubg, t0_s)
                if rti is not None:
                    return rti
                self.rti_fallbacks += 1
            # no warm start, or the real-time iteration failed: IPOPT (warm from the shifted
            # solution when there is one) seeds the next real-time iteration
            name = "ipopt"
        fn = self._solver(name, use_warm, max_iterations or cfg.max_iterations)
        t_start = time.perf_counter()
        sol = fn(args)
        elapsed = time.perf_counter() - t_start
        stats = fn.stats()
        ok = bool(stats.get("success", False))
        ret = stats.get("return_status", "")
        if not isinstance(ret, str):  # FATROP reports an int; CasADi adds a unified string
            ret = str(stats.get("unified_return_status", ret))
        status = status_from_ipopt(ret, ok)
        iters = int(stats.get("iter_count", 0))
        wopt = sol["x"].copy()  # the buffers are the next solve's
        if ok and not np.all(np.isfinite(wopt)):
            status, ok = ManeuverStatus.SOLVER_ERROR, False
        if not ok:
            self.reset()
            return ManeuverResult(status, False, float("nan"), iters, elapsed, None,
                                  f"{name}: {ret}")
        self._warm = {"x": wopt, "lam_x": sol["lam_x"].copy(),
                      "lam_g": sol["lam_g"].copy(), "solver": solver or cfg.solver}
        z = wopt[self._zidx]
        traj = self.to_trajectory(reference, z, t0_s)
        return ManeuverResult(status, True, float(sol["f"][0]), iters, elapsed, traj,
                              f"{name}: {ret}; reference length "
                              f"{tick.length_m:.1f} m", frenet_states=z)

    def _rti_qp(self) -> RtiQp:
        if self._rti is None:
            nlp = self._nlp
            self._rti = RtiQp(nlp["x"], nlp["p"], self._residual, nlp["g"], self._lbx, self._ubx,
                              RtiSettings(qp_solver=self.config.rti_qp_solver))
        return self._rti

    def _violation(self, w: np.ndarray, p: np.ndarray, lbg: np.ndarray,
                   ubg: np.ndarray) -> float:
        """The largest constraint violation of ``w`` (bounds and g)."""
        g = self._rti_qp().constraints(w, p)
        return float(max(np.max(lbg - g), np.max(g - ubg), np.max(self._lbx - w),
                         np.max(w - self._ubx), 0.0))

    def _solve_rti(self, reference: ReferencePath, tick: TickInputs, w: np.ndarray,
                   lbg: np.ndarray, ubg: np.ndarray, t0_s: float) -> ManeuverResult | None:
        """The real-time iteration(s) from the shifted guess ``w``; None when it must fall
        back (QP failure, non-finite numbers, violation above ``rti_max_violation``)."""
        cfg = self.config
        qp = self._rti_qp()
        warm = self._warm
        assert warm is not None
        lam_g = self._shift_multipliers(warm["lam_g"], "g")
        lam_x = self._shift_multipliers(warm["lam_x"], "x")
        elapsed, qp_iters, iters = 0.0, 0, 0
        viol = math.inf
        while iters < cfg.rti_max_iterations:
            step = qp.step(w, tick.p, lbg, ubg, lam_g, lam_x)
            elapsed += step.linearise_s + step.qp_s
            qp_iters += step.qp_iterations
            iters += 1
            if not step.ok:
                return None
            assert step.w is not None and step.lam_g is not None and step.lam_x is not None
            w, lam_g, lam_x = step.w, step.lam_g, step.lam_x
            if iters < cfg.rti_iterations:
                continue
            t1 = time.perf_counter()
            viol = self._violation(w, tick.p, lbg, ubg)
            elapsed += time.perf_counter() - t1
            if viol <= cfg.rti_max_violation:
                break
        if not viol <= cfg.rti_max_violation:
            return None
        self._warm = {"x": w, "lam_x": lam_x, "lam_g": lam_g, "solver": "rti"}
        z = w[self._zidx]
        traj = self.to_trajectory(reference, z, t0_s)
        return ManeuverResult(ManeuverStatus.SOLVED, True, qp.cost(w, tick.p), iters, elapsed,
                              traj, f"rti: {qp.settings.qp_solver} {step.status}, {iters} SQP "
                              f"iteration(s), {qp_iters} QP iterations, max violation "
                              f"{viol:.1e}; reference length {tick.length_m:.1f} m",
                              frenet_states=z)

    def to_trajectory(self, reference: ReferencePath, z: np.ndarray, t0_s: float = 0.0) -> Trajectory:
        """Cartesian rear-axle trajectory of Frenet stage states z (shape (N + 1, 6))."""
        x, y, yaw = reference.to_cartesian(z[:, 0], z[:, 1], z[:, 2])
        t = t0_s + np.arange(z.shape[0]) * self.config.dt_s
        return Trajectory(t, x, y, yaw, z[:, 3], z[:, 4], z[:, 5],
                          np.full(z.shape[0], FORWARD, dtype=int))

    @staticmethod
    def _fail(status: ManeuverStatus, message: str) -> ManeuverResult:
        return ManeuverResult(status, False, float("nan"), 0, 0.0, None, message)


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
        self._cores = {m: _NmpcCore(self.vehicle, replace(self.config, max_obstacles=m))
                       for m in sorted(slots)}
        self._last: _NmpcCore | None = None
        # one solve at a time: the solver memory, the call buffers and the warm start are
        # per planner, and CasADi releases the GIL while it solves (one planner shared by two
        # threads crashed the process before this lock)
        self._lock = threading.Lock()

    @property
    def layout(self) -> _Layout:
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
        """Solve one tick. Never raises for bad numbers: NaN input, an iteration cap or an
        infeasible corridor come back as a status.

        solver: override ``config.solver`` ("ipopt" or "fatrop"); warm_start=False forces a
        cold solve; max_iterations overrides the cap (a separate, cached solver instance);
        t0_s: time stamp of the first trajectory sample [s].
        """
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
        if warm_start and last is not None and last is not core and last._warm is not None:
            w = last._warm
            lam_g = np.zeros(core.n_constraints)
            lam_g[core.common_rows] = w["lam_g"][last.common_rows]
            core._warm = {"x": w["x"], "lam_x": w["lam_x"], "lam_g": lam_g,
                          "solver": w["solver"]}
        if last is not None and last is not core:
            last.reset()
        res = core.solve(reference, request, solver=solver, warm_start=warm_start,
                         max_iterations=max_iterations, t0_s=t0_s)
        self._last = core
        return res

    def to_trajectory(self, reference: ReferencePath, z: np.ndarray, t0_s: float = 0.0) -> Trajectory:
        """Cartesian rear-axle trajectory of Frenet stage states z (shape (N + 1, 6))."""
        return self._cores[self.config.max_obstacles].to_trajectory(reference, z, t0_s)
