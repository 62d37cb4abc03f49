"""The lane-change NMPC's formulation in the Frenet frame of a reference centreline (CasADi
symbols, built once per vehicle, configuration and number of obstacle slots).

Decision variables, stage-wise (the layout FATROP's structure detection needs)::

    w = [z_0, u_0, z_1, u_1, ..., z_{N-1}, u_{N-1}, z_N]
    z = [s, d, mu, v, steer, accel]     u = [steer_rate, jerk]

Everything that changes per tick is a parameter ``p`` (see ``Layout``): the initial state,
the reference curvature at each stage, the lateral reference and the corridor bounds at each
stage, the target speed, the terminal offset and its tolerances, and ``max_obstacles``
obstacle slots (constant-velocity ellipses in (s, d); unused slots are parked far to the
side). The cost is a sum of squared residuals (the RTI solver's Gauss-Newton Hessian).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from maneuvers.dynamics import N_CONTROLS, N_STATES, frenet_ode, rk4
from maneuvers.fastcall import BufferedFunction
from maneuvers.lane_change_problem import (
    LaneChangeConfig,
)
from maneuvers.vehicle import VehicleParams


def _rw(weight: float, dt_s: float) -> float:
    """The residual scale of a cost term ``weight e^2 dt_s``: sqrt(weight dt_s)."""
    return math.sqrt(weight * dt_s)

@dataclass(frozen=True)
class Layout:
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


class LaneChangeNlp:
    """The formulation: the NLP's symbols (w, p, cost, g), its bounds, the index maps of w and
    g and the one-stage shift used by the warm start."""

    def __init__(self, vehicle: VehicleParams | None = None,
                 config: LaneChangeConfig | None = None) -> None:
        self.vehicle = vehicle or VehicleParams()
        self.config = config or LaneChangeConfig()
        self._build()

    @property
    def layout(self) -> Layout:
        return self._layout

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

        self._layout = Layout(n=n, nz=nz, nu=nu, n_obs=m, n_path=n_path)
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
