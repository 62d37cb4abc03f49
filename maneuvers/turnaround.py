"""U-turns and multi-point (K-point) turns as multi-phase optimal-control problems.

Phase p of P has K intervals of free duration T_p / K, a fixed direction (v >= 0 forward,
v <= 0 reverse) and zero speed at both ends (the cusps). Every footprint corner stays
inside the road rectangle at every node (with ``edge_margin_m``) and clear of the obstacle
boxes (discs covering the car against a p-norm rounded box). The start is the ego lane
centre at x = 0 heading +x at rest; the end is the furthest opposing lane centre heading
-x at rest, at any x. One problem per (phase count, vehicle, obstacle slots, config) is
built and cached; the road enters only through parameters and bounds, so repeated calls
are parameter-only solves.

The decision (the paper's rule): a U-turn is tried exactly when the lateral distance from
the ego lane centre to the furthest opposing lane centre is >= 2 R_min, and taken when the
one-phase problem (the whole footprint) is feasible; otherwise 3, 5, 7, ... phases are
tried in turn and the first feasible one (the fewest cusps) is returned.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from enum import StrEnum

import casadi as ca
import numpy as np

from maneuvers.dynamics import N_CONTROLS, N_STATES, cartesian_ode, rk4
from maneuvers.geometric import (
    ArcMove,
    arc_pose,
    boxes_overlap,
    construct,
    seed_moves,
    turn_room_shortfall,
)
from maneuvers.result import ManeuverResult, ManeuverStatus, status_from_ipopt
from maneuvers.road import Road
from maneuvers.trajectory import FORWARD, REVERSE, Trajectory
from maneuvers.vehicle import VehicleParams, footprint_corners

PARK_M = 1.0e4
"""Where unused obstacle slots are parked (far outside any road) [m]."""
BOX_NORM = 8
"""Exponent of the p-norm that rounds obstacle boxes (larger = closer to the box)."""


class TurnaroundKind(StrEnum):
    U_TURN = "u_turn"
    K_TURN = "k_turn"
    NONE = "none"


@dataclass(frozen=True)
class TurnaroundConfig:
    """Settings of the turnaround OCPs (part of the cache key).

    intervals_per_phase: K, RK4 intervals per phase of a K-turn.
    u_turn_intervals: intervals of the one-phase U-turn.
    max_phases: the largest phase count of the regular sequence 3, 5, ..., max_phases (odd).
    phase_limit: the largest phase count ever tried (odd, >= max_phases): when the geometric
        construction needs more moves than max_phases (a narrow road, a large R_min) but no
        more than this, its move count and the next odd count are tried as well.
    edge_margin_m: kept between the footprint and the road edges/boxes at the nodes [m]
        (covers the footprint's motion between nodes).
    max_speed_mps: forward speed limit during a turnaround (min with the vehicle's) [m/s].
    min_phase_s: lower bound of each phase's duration [s].
    max_interval_s: upper bound of one RK4 interval (phase duration / K) [s]; keeps the
        discretisation error and the footprint's motion between nodes small.
    max_obstacles: obstacle box slots (used only when the road has obstacles).
    n_vehicle_discs: discs covering the footprint for the obstacle constraints.
    max_iterations: IPOPT iteration cap of an attempt the geometric construction supports
        (phase count >= its move count, or the U-turn when the R_min half circle fits).
    probe_iterations: the cap of the other attempts (fewer phases than the construction
        needs): they are still tried, in order, but a solver that finds no feasible point
        within this budget counts as infeasible. ``exhaustive=True`` gives every attempt
        ``max_iterations``. tolerance: IPOPT tol.
    terminal_straight: require zero steering at the goal (leave aligned and straight).
    w_time, w_steer_rate, w_jerk: cost weights (total time, control effort).
    """

    intervals_per_phase: int = 14
    u_turn_intervals: int = 30
    max_phases: int = 9
    phase_limit: int = 41
    edge_margin_m: float = 0.05
    max_speed_mps: float = 3.0
    min_phase_s: float = 0.5
    max_interval_s: float = 0.6
    max_obstacles: int = 2
    n_vehicle_discs: int = 3
    max_iterations: int = 300
    probe_iterations: int = 40
    exhaustive: bool = False
    tolerance: float = 1e-6
    terminal_straight: bool = True
    w_time: float = 1.0
    w_steer_rate: float = 1.0
    w_jerk: float = 0.1

    def __post_init__(self) -> None:
        if self.intervals_per_phase < 2 or self.u_turn_intervals < 2:
            raise ValueError("TurnaroundConfig: intervals_per_phase and u_turn_intervals must be >= 2")
        if self.max_phases < 1 or self.max_phases % 2 == 0:
            raise ValueError(f"TurnaroundConfig.max_phases must be odd and >= 1, got {self.max_phases}")
        if self.phase_limit < self.max_phases or self.phase_limit % 2 == 0:
            raise ValueError("TurnaroundConfig.phase_limit must be odd and >= max_phases, got "
                             f"{self.phase_limit} (max_phases {self.max_phases})")
        if not (0 < self.min_phase_s and 0 < self.max_interval_s):
            raise ValueError("TurnaroundConfig: min_phase_s > 0 and max_interval_s > 0 required")
        if self.edge_margin_m < 0 or self.max_speed_mps <= 0:
            raise ValueError("TurnaroundConfig: edge_margin_m >= 0 and max_speed_mps > 0 required")


@dataclass(frozen=True)
class PhaseAttempt:
    """One solve of the decision sequence: phase count, status, iterations, time [s]."""

    n_phases: int
    status: ManeuverStatus
    iterations: int
    solve_time_s: float
    message: str = ""


@dataclass(frozen=True, eq=False)
class TurnaroundResult:
    """The outcome of ``plan_turnaround``.

    kind: u_turn, k_turn, or none (no feasible turnaround).
    result: the ``ManeuverResult`` of the chosen attempt (or the typed failure).
    n_phases: phases of the chosen maneuver (1 for a U-turn); 0 when none.
    moves_lower_bound: ceil(2 R_min / W_eff), the point-model bound on the number of moves,
        W_eff = road width - vehicle width.
    u_turn_tried: whether the paper's rule allowed a U-turn attempt (distance >= 2 R_min).
    opposing_distance_m: lateral distance to the furthest opposing lane centre [m].
    geometric_moves: moves of the geometric construction (None if it did not reach pi).
    attempts: every solve in order.
    reason: why no turnaround exists (empty on success).
    """

    kind: TurnaroundKind
    result: ManeuverResult
    n_phases: int
    moves_lower_bound: int
    u_turn_tried: bool
    opposing_distance_m: float
    geometric_moves: int | None
    attempts: tuple[PhaseAttempt, ...] = field(default_factory=tuple)
    reason: str = ""

    @property
    def feasible(self) -> bool:
        return self.result.success

    @property
    def cusps(self) -> int:
        """Direction changes (n_phases - 1; 0 for a U-turn or no solution)."""
        return max(self.n_phases - 1, 0)

    @property
    def trajectory(self) -> Trajectory | None:
        return self.result.trajectory

    @property
    def solve_time_s(self) -> float:
        """Total solver time over all attempts [s]."""
        return float(sum(a.solve_time_s for a in self.attempts))


def moves_lower_bound(road: Road, vehicle: VehicleParams) -> int:
    """ceil(2 R_min / W_eff), W_eff = road width - vehicle width (a point-model bound)."""
    w_eff = road.width_m - vehicle.width_m
    if w_eff <= 0:
        return 0
    return int(math.ceil(2.0 * vehicle.min_turn_radius_m / w_eff - 1e-9))


class PhaseProblem:
    """The P-phase turnaround OCP for one vehicle, built once and solved per road.

    Decision vector: [Z (nodes x 6, row-major), U (intervals x 2), T (P)], nodes = P K + 1.
    Parameters: [A, B, W] of the road, then 4 values per obstacle slot (cx, cy, hx, hy).
    """

    def __init__(self, n_phases: int, vehicle: VehicleParams, config: TurnaroundConfig,
                 n_obstacle_slots: int) -> None:
        self.n_phases = n_phases
        self.vehicle = vehicle
        self.config = config
        self.n_slots = n_obstacle_slots
        self.k = config.u_turn_intervals if n_phases == 1 else config.intervals_per_phase
        self.n_int = n_phases * self.k
        self.n_nodes = self.n_int + 1
        self.directions = [FORWARD if p % 2 == 0 else REVERSE for p in range(n_phases)]
        self._lock = threading.Lock()
        self._build()

    def _build(self) -> None:
        veh, cfg = self.vehicle, self.config
        nz, nu, P, K = N_STATES, N_CONTROLS, self.n_phases, self.k
        Z = ca.SX.sym("Z", nz, self.n_nodes)
        U = ca.SX.sym("U", nu, self.n_int)
        T = ca.SX.sym("T", P)
        p_road = ca.SX.sym("road", 3)
        p_obs = ca.SX.sym("obs", 4 * self.n_slots)
        z_s = ca.SX.sym("z", nz)
        u_s = ca.SX.sym("u", nu)
        h_s = ca.SX.sym("h")
        step = ca.Function("step", [z_s, u_s, h_s],
                           [rk4(lambda z: cartesian_ode(z, u_s, veh.wheelbase_m), z_s, h_s)])
        corners = veh.corner_offsets(cfg.edge_margin_m)
        centres, disc_r = veh.disc_cover(cfg.n_vehicle_discs)
        g: list[ca.SX] = []
        lbg: list[float] = []
        ubg: list[float] = []
        corner_rows_x: list[int] = []
        corner_rows_y: list[int] = []
        cost = cfg.w_time * ca.sum1(T)
        row = 0
        for i in range(self.n_int):
            p = i // K
            h = T[p] / K
            g.append(Z[:, i + 1] - step(Z[:, i], U[:, i], h))
            lbg += [0.0] * nz
            ubg += [0.0] * nz
            row += nz
            z = Z[:, i + 1]
            c, s = ca.cos(z[2]), ca.sin(z[2])
            for cx, cy in corners:
                g.append(z[0] + c * cx - s * cy)
                corner_rows_x.append(row)
                g.append(z[1] + s * cx + c * cy)
                corner_rows_y.append(row + 1)
                lbg += [-ca.inf, -ca.inf]
                ubg += [ca.inf, ca.inf]
                row += 2
            g.append(z[3] * z[3] * ca.tan(z[4]) / veh.wheelbase_m)
            lbg.append(-veh.max_lat_accel_mps2)
            ubg.append(veh.max_lat_accel_mps2)
            row += 1
            for j in range(self.n_slots):
                ob = p_obs[4 * j: 4 * j + 4]
                for cc in centres:
                    px = z[0] + c * cc
                    py = z[1] + s * cc
                    ax = (ob[2] + disc_r + cfg.edge_margin_m) * 2.0 ** (1.0 / BOX_NORM)
                    ay = (ob[3] + disc_r + cfg.edge_margin_m) * 2.0 ** (1.0 / BOX_NORM)
                    q = ((px - ob[0]) / ax) ** BOX_NORM + ((py - ob[1]) / ay) ** BOX_NORM
                    g.append(q ** (1.0 / BOX_NORM))
                    lbg.append(1.0)
                    ubg.append(ca.inf)
                    row += 1
            cost += (cfg.w_steer_rate * U[0, i] ** 2 + cfg.w_jerk * U[1, i] ** 2) * h
        w = ca.vertcat(ca.vec(Z), ca.vec(U), T)
        self._nlp = {"x": w, "p": ca.vertcat(p_road, p_obs), "f": cost, "g": ca.vertcat(*g)}
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        self._rows_x = np.array(corner_rows_x)
        self._rows_y = np.array(corner_rows_y)
        self._solvers: dict[int, ca.Function] = {}
        # simple bounds (road-independent except the start/goal rows set per solve)
        v_fwd = min(cfg.max_speed_mps, veh.max_speed_mps)
        v_rev = veh.max_reverse_speed_mps
        lbz = np.zeros((self.n_nodes, nz))
        ubz = np.zeros((self.n_nodes, nz))
        lbz[:, 0:3] = -np.inf
        ubz[:, 0:3] = np.inf
        lbz[:, 4], ubz[:, 4] = -veh.max_steer_rad, veh.max_steer_rad
        lbz[:, 5], ubz[:, 5] = -veh.max_decel_mps2, veh.max_accel_mps2
        for i in range(self.n_nodes):
            p = min(i // K, P - 1)
            at_cusp = i % K == 0
            if at_cusp:
                lbz[i, 3] = ubz[i, 3] = 0.0
            elif self.directions[p] == FORWARD:
                lbz[i, 3], ubz[i, 3] = 0.0, v_fwd
            else:
                lbz[i, 3], ubz[i, 3] = -v_rev, 0.0
        lbz[0] = ubz[0] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # start row, y set per solve
        lbz[-1, 2] = ubz[-1, 2] = math.pi
        lbz[-1, 5] = ubz[-1, 5] = 0.0
        if cfg.terminal_straight:
            lbz[-1, 4] = ubz[-1, 4] = 0.0
        lbu = np.tile([-veh.max_steer_rate_radps, -veh.max_jerk_mps3], (self.n_int, 1))
        ubu = -lbu
        self._lbz, self._ubz, self._lbu, self._ubu = lbz, ubz, lbu, ubu

    def solver(self, max_iterations: int) -> ca.Function:
        """The IPOPT instance with this iteration cap (built once, cached)."""
        sol = self._solvers.get(max_iterations)
        if sol is None:
            opts = {
                "expand": True, "print_time": False, "error_on_fail": False,
                "ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iterations,
                          "tol": self.config.tolerance, "acceptable_tol": 1e-4,
                          "acceptable_iter": 10},
            }
            sol = ca.nlpsol(f"turnaround_{self.n_phases}", "ipopt", self._nlp, opts)
            self._solvers[max_iterations] = sol
        return sol

    def bounds(self, road: Road) -> tuple[np.ndarray, ...]:
        """lbx, ubx, lbg, ubg for ``road``."""
        cfg = self.config
        lbz, ubz = self._lbz.copy(), self._ubz.copy()
        lbz[0, 1] = ubz[0, 1] = road.start_y_m
        lbz[-1, 1] = ubz[-1, 1] = road.goal_y_m
        P = self.n_phases
        lbx = np.concatenate([lbz.ravel(), self._lbu.ravel(), np.full(P, cfg.min_phase_s)])
        ubx = np.concatenate([ubz.ravel(), self._ubu.ravel(), np.full(P, cfg.max_interval_s * self.k)])
        lbg, ubg = self._lbg.copy(), self._ubg.copy()
        x_min, y_min, x_max, y_max = road.bounds
        lbg[self._rows_x], ubg[self._rows_x] = x_min, x_max
        lbg[self._rows_y], ubg[self._rows_y] = y_min, y_max
        return lbx, ubx, lbg, ubg

    def parameters(self, road: Road) -> np.ndarray:
        obs = np.zeros((self.n_slots, 4))
        obs[:, 0] = PARK_M
        obs[:, 1] = PARK_M
        obs[:, 2:] = 1.0
        for j, b in enumerate(road.obstacles[: self.n_slots]):
            obs[j] = [*b.centre, *b.half_size]
        return np.concatenate([[road.space_ahead_m, road.space_behind_m, road.width_m], obs.ravel()])

    def seed(self, moves: tuple[ArcMove | tuple[ArcMove, ...], ...]) -> np.ndarray:
        """Initial guess from one move per phase (sinusoidal speed per move).

        A move is an ``ArcMove`` or a chain of them (same direction, each starting where the
        previous one ends); the phase's nodes are spread along the chain's arc length.
        """
        veh, cfg, K = self.vehicle, self.config, self.k
        v_peak = 0.6 * min(cfg.max_speed_mps, veh.max_reverse_speed_mps)
        Z = np.zeros((self.n_nodes, N_STATES))
        U = np.zeros((self.n_int, N_CONTROLS))
        T = np.zeros(self.n_phases)
        for p, mv in enumerate(moves):
            chain = mv if isinstance(mv, tuple) else (mv,)
            seg_len = np.array([abs(m.ds_m) for m in chain])
            total = float(seg_len.sum())
            sign = 1.0 if chain[0].ds_m >= 0 else -1.0
            T[p] = float(np.clip(max(total * math.pi / (2 * v_peak), 2.0), cfg.min_phase_s,
                                 cfg.max_interval_s * K))
            tau = np.linspace(0.0, 1.0, K + 1)
            dist = total * 0.5 * (1.0 - np.cos(math.pi * tau))
            edges = np.concatenate([[0.0], np.cumsum(seg_len)])
            seg = np.clip(np.searchsorted(edges, dist, side="right") - 1, 0, len(chain) - 1)
            x = np.empty(K + 1)
            y = np.empty(K + 1)
            yaw = np.empty(K + 1)
            steer = np.empty(K + 1)
            for i in range(K + 1):
                m = chain[seg[i]]
                xi, yi, yawi = arc_pose(m.start, m.kappa_1pm, sign * (dist[i] - edges[seg[i]]))
                x[i], y[i], yaw[i] = float(xi), float(yi), float(yawi)
                steer[i] = math.atan(veh.wheelbase_m * m.kappa_1pm)
            v = sign * total * math.pi / (2 * T[p]) * np.sin(math.pi * tau)
            a = sign * total * (math.pi / T[p]) ** 2 / 2 * np.cos(math.pi * tau)
            Z[p * K: (p + 1) * K + 1] = np.column_stack([x, y, yaw, v, steer, a])
        Z[:, 5] = np.clip(Z[:, 5], -veh.max_decel_mps2, veh.max_accel_mps2)
        Z[:, 4] = np.clip(Z[:, 4], -veh.max_steer_rad, veh.max_steer_rad)
        return np.concatenate([Z.ravel(), U.ravel(), T])

    def solve(self, road: Road, x_init: np.ndarray, max_iterations: int | None = None
              ) -> tuple[ManeuverResult, np.ndarray | None]:
        """Solve for ``road`` from the initial guess; returns the result and the raw w."""
        lbx, ubx, lbg, ubg = self.bounds(road)
        x_init = np.clip(x_init, lbx, ubx)
        # one solve at a time per problem: the problems are shared by every caller in the
        # process (``phase_problem``), the solver's stats belong to its last call, and two
        # threads in one solver crashed the process
        with self._lock:
            solver = self.solver(max_iterations or self.config.max_iterations)
            t0 = time.perf_counter()
            sol = solver(x0=x_init, p=self.parameters(road), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            elapsed = time.perf_counter() - t0
            st = solver.stats()
        ok = bool(st.get("success", False))
        status = status_from_ipopt(str(st.get("return_status", "")), ok)
        iters = int(st.get("iter_count", 0))
        msg = f"{self.n_phases} phase(s): ipopt {st.get('return_status', '')}"
        if not ok:
            return ManeuverResult(status, False, float("nan"), iters, elapsed, None, msg), None
        w = np.asarray(sol["x"]).ravel()
        return (ManeuverResult(status, True, float(sol["f"]), iters, elapsed,
                               self.to_trajectory(w), msg), w)

    def to_trajectory(self, w: np.ndarray) -> Trajectory:
        nz, K = N_STATES, self.k
        Z = w[: self.n_nodes * nz].reshape(self.n_nodes, nz)
        T = w[-self.n_phases:]
        dt = np.repeat(T / K, K)
        t = np.concatenate([[0.0], np.cumsum(dt)])
        gear = np.array([self.directions[min(max(i - 1, 0) // K, self.n_phases - 1)]
                         for i in range(self.n_nodes)], dtype=int)
        gear[0] = self.directions[0]
        return Trajectory(t, Z[:, 0], Z[:, 1], Z[:, 2], Z[:, 3], Z[:, 4], Z[:, 5], gear)


_CACHE: dict[tuple, PhaseProblem] = {}
_CACHE_LOCK = threading.Lock()


def phase_problem(n_phases: int, vehicle: VehicleParams, config: TurnaroundConfig,
                  n_obstacle_slots: int = 0) -> PhaseProblem:
    """The cached P-phase problem for (P, vehicle, config, obstacle slots)."""
    key = (n_phases, vehicle, config, n_obstacle_slots)
    with _CACHE_LOCK:  # two threads must not build (and then use) two copies
        prob = _CACHE.get(key)
        if prob is None:
            prob = PhaseProblem(n_phases, vehicle, config, n_obstacle_slots)
            _CACHE[key] = prob
    return prob


def u_turn_seed(road: Road, vehicle: VehicleParams, tight: bool = False,
                margin_m: float = 0.05) -> tuple[ArcMove | tuple[ArcMove, ...], ...]:
    """The U-turn's initial guess (one forward move).

    Default: a half circle of diameter = the opposing distance (>= 2 R_min). ``tight`` (the
    R_min half circle's footprint does not fit): the shape such solutions take, a small swerve
    towards the near kerb, an R_min arc to 150 degrees, then a wider arc that ends in the
    goal lane, which lowers the outer front corner where it peaks.
    """
    r = vehicle.min_turn_radius_m
    start = (0.0, road.start_y_m, 0.0)
    if not tight:
        rr = max(0.5 * road.opposing_distance_m, r)
        return (ArcMove(start, math.pi * rr, 1.0 / rr),)
    room = road.start_y_m - 0.5 * vehicle.width_m - margin_m - 0.05
    drop = float(np.clip(0.5 * room, 0.0, 0.4))
    rs = 2.0 * r
    chain: list[ArcMove] = []
    pose = start
    if drop > 1e-3:
        th = math.acos(1.0 - drop / (2.0 * rs))
        for k in (-1.0 / rs, 1.0 / rs):
            m = ArcMove(pose, th * rs, k)
            chain.append(m)
            pose = tuple(float(v) for v in m.end())
    th1 = math.radians(150.0)
    m = ArcMove(pose, th1 * r, 1.0 / r)
    chain.append(m)
    pose = tuple(float(v) for v in m.end())
    r2 = max((road.goal_y_m - pose[1]) / (1.0 + math.cos(th1)), r)
    chain.append(ArcMove(pose, (math.pi - th1) * r2, 1.0 / r2))
    return (tuple(chain),)


def _start_problem(road: Road, vehicle: VehicleParams, margin_m: float) -> str:
    """Why the start pose cannot be planned from ("" when it can)."""
    c = footprint_corners(np.array([0.0]), np.array([road.start_y_m]), np.array([0.0]),
                          vehicle, margin_m)
    x_min, y_min, x_max, y_max = road.bounds
    if not np.all((c[..., 0] >= x_min) & (c[..., 0] <= x_max)
                  & (c[..., 1] >= y_min) & (c[..., 1] <= y_max)):
        return "the vehicle's footprint at the start does not fit the road"
    for j, b in enumerate(road.obstacles):
        if boxes_overlap(footprint_corners(np.array([0.0]), np.array([road.start_y_m]),
                                           np.array([0.0]), vehicle), b)[0]:
            return f"the vehicle's footprint at the start overlaps obstacle box {j}"
    return turn_room_shortfall(road, vehicle, margin_m)


def phase_sequence(config: TurnaroundConfig, geometric_moves: int | None,
                   probes: bool = True) -> tuple[int, ...]:
    """The K-turn phase counts tried in order.

    The construction needs at most ``max_phases`` moves, or stalls (no information): the
    regular sequence 3, 5, ..., max_phases (the counts below the construction's are cheap
    probes). It needs more than ``max_phases`` but no more than ``phase_limit``: its count
    and the next odd one (within the limit) only, as the probes 3..max_phases would be
    spent on counts it already rules out. Beyond the limit: nothing (the road needs more
    moves than the planner may take).

    probes=False (the fallbacks of a caller that already spent its probes): no count below
    the construction's: its count (at least 3) and the next odd one, within the limit;
    nothing when the construction stalls.
    """
    n = geometric_moves
    if n is not None and n > config.phase_limit:
        return ()
    if n is not None and (n > config.max_phases or not probes):
        n = max(n, 3)
        return tuple(k for k in (n, n + 2) if k <= config.phase_limit)
    if probes:
        return tuple(range(3, config.max_phases + 1, 2))
    return ()


def plan_turnaround(road: Road, vehicle: VehicleParams | None = None,
                    config: TurnaroundConfig | None = None, *,
                    phase_counts: tuple[int, ...] | None = None,
                    iterations: int | None = None, probes: bool = True) -> TurnaroundResult:
    """Decide and solve the turnaround on ``road`` (never raises for an infeasible road).

    phase_counts: override the K-turn sequence (default ``phase_sequence``); the U-turn
        attempt still follows the paper's rule.
    iterations: the IPOPT iteration cap of every attempt (default: ``max_iterations`` for
        the attempts the construction supports or ``exhaustive``, else ``probe_iterations``);
        a per-call budget that needs no other cached problem (the config is the cache key).
    probes: False skips the K-turn counts below the construction's (``phase_sequence``);
        with ``phase_counts`` given it has no effect.
    The work is bounded: at most one U-turn and len(phase_counts) K-turn solves, each with
    an iteration cap; a road the car cannot turn in at all (``turn_room_shortfall``) fails
    before any solve.
    """
    vehicle = vehicle or VehicleParams()
    config = config or TurnaroundConfig()
    dist = road.opposing_distance_m
    bound = moves_lower_bound(road, vehicle)
    u_tried = dist >= 2.0 * vehicle.min_turn_radius_m
    geo = construct(road, vehicle, margin_m=config.edge_margin_m,
                    max_moves=2 * config.phase_limit)
    geo_moves = geo.n_moves if geo.reached_heading else None
    attempts: list[PhaseAttempt] = []
    slots = config.max_obstacles if road.obstacles else 0
    if len(road.obstacles) > config.max_obstacles:
        fail = ManeuverResult(ManeuverStatus.INVALID_INPUT, False, float("nan"), 0, 0.0, None,
                              f"{len(road.obstacles)} obstacles, {config.max_obstacles} slots")
        return TurnaroundResult(TurnaroundKind.NONE, fail, 0, bound, u_tried, dist, geo_moves,
                                (), fail.message)
    reason = _start_problem(road, vehicle, config.edge_margin_m)
    if reason:
        fail = ManeuverResult(ManeuverStatus.INFEASIBLE, False, float("nan"), 0, 0.0, None, reason)
        return TurnaroundResult(TurnaroundKind.NONE, fail, 0, bound, u_tried, dist, geo_moves,
                                (), reason)

    def attempt(n: int, moves: tuple, supported: bool) -> ManeuverResult:
        prob = phase_problem(n, vehicle, config, slots)
        full = supported or config.exhaustive
        cap = iterations or (config.max_iterations if full else config.probe_iterations)
        res, _ = prob.solve(road, prob.seed(moves), cap)
        attempts.append(PhaseAttempt(n, res.status, res.iterations, res.solve_time_s, res.message))
        return res

    if u_tried:
        res = attempt(1, u_turn_seed(road, vehicle, tight=geo_moves != 1,
                                     margin_m=config.edge_margin_m), geo_moves == 1)
        if res.success:
            return TurnaroundResult(TurnaroundKind.U_TURN, res, 1, bound, True, dist, geo_moves,
                                    tuple(attempts))
    counts = phase_counts or phase_sequence(config, geo_moves, probes)
    last = None
    for n in counts:
        supported = geo_moves is not None and n >= geo_moves
        res = attempt(n, seed_moves(road, vehicle, n, config.edge_margin_m), supported)
        last = res
        if res.success:
            return TurnaroundResult(TurnaroundKind.K_TURN, res, n, bound, u_tried, dist,
                                    geo_moves, tuple(attempts))
    reason = (f"no feasible turnaround with up to {max(counts)} phases"
              f"{' (U-turn infeasible too)' if u_tried else ''}" if counts else
              "no feasible turnaround" + (" (U-turn infeasible)" if u_tried else "")
              + ", no K-turn phase count left to try")
    if geo_moves is None:
        reason += (f"; the geometric construction stalls at heading "
                   f"{math.degrees(geo.final_yaw_rad):.0f} deg after {geo.n_moves} moves")
    elif geo_moves > config.phase_limit:
        reason += (f"; the geometric construction needs {geo_moves} moves, more than "
                   f"phase_limit {config.phase_limit}")
    total_iters = sum(a.iterations for a in attempts)
    total_t = sum(a.solve_time_s for a in attempts)
    status = ManeuverStatus.INFEASIBLE
    fail = ManeuverResult(status, False, float("nan"), total_iters, total_t, None,
                          reason + (f"; last: {last.message}" if last else ""))
    return TurnaroundResult(TurnaroundKind.NONE, fail, 0, bound, u_tried, dist, geo_moves,
                            tuple(attempts), reason)
