"""One built lane-change NMPC (a fixed number of obstacle slots): its solver instances (IPOPT,
FATROP, the real-time iteration; compiled code when configured) and the per-tick solve, re-solved
with new parameters and warm-started from the previous solution shifted by one stage and its
multipliers."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from maneuvers.codegen import CompiledNlp, compiled_nlp
from maneuvers.fastcall import BufferedFunction
from maneuvers.lane_change_length import lane_change_length, quintic_offset
from maneuvers.lane_change_nlp import LaneChangeNlp
from maneuvers.lane_change_problem import (
    PARKED_OFFSET_M,
    SOLVERS,
    LaneChangeConfig,
    LaneChangeRequest,
    inflate_ellipse,
)
from maneuvers.reference import ReferencePath
from maneuvers.result import ManeuverResult, ManeuverStatus, status_from_ipopt
from maneuvers.rti import RtiQp, RtiSettings
from maneuvers.trajectory import FORWARD, Trajectory
from maneuvers.vehicle import VehicleParams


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

class NmpcCore(LaneChangeNlp):
    """One built formulation (a fixed number of obstacle slots) and its solver instances.

    Keeps the last solution and multipliers for the next warm start; a failed solve clears
    them (the next solve is cold).
    """

    def __init__(self, vehicle: VehicleParams | None = None,
                 config: LaneChangeConfig | None = None) -> None:
        super().__init__(vehicle, config)
        self._compiled_libs: dict[str, CompiledNlp] = {}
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

    def take_warm_start(self, other: NmpcCore) -> None:
        """Warm-start the next solve from ``other``'s last solution (another slot count): the
        primal point and bound multipliers have the same layout, the constraint multipliers
        are mapped row by row (obstacle rows start from zero). Nothing when it has none."""
        w = other._warm
        if w is None:
            return
        lam_g = np.zeros(self.n_constraints)
        lam_g[self.common_rows] = w["lam_g"][other.common_rows]
        self._warm = {"x": w["x"], "lam_x": w["lam_x"], "lam_g": lam_g, "solver": w["solver"]}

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
