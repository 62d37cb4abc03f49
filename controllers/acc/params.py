"""The ACC's tuning and limits (``AccParams``) and its input, the vehicle ahead (``LeadState``)."""

from __future__ import annotations

from dataclasses import dataclass

TIME_GAP_RANGE_S = (0.8, 2.2)  # ISO 15622 selectable time-gap range

@dataclass(frozen=True)
class AccParams:
    """ACC tuning and limits (SI units).

    horizon_steps: MPC horizon N [steps].
    dt_s: MPC step and controller period [s].
    standstill_gap_m: d0, desired gap at standstill [m].
    time_gap_s: h, desired time gap [s], selectable in [0.8, 2.2] (ISO 15622).
    accel_min_mps2 / accel_max_mps2: comfort acceleration limits [m/s^2].
    jerk_max_mps3: upward jerk limit [m/s^3].
    brake_jerk_standstill_mps3 / brake_jerk_high_speed_mps3: braking-jerk limit at 0 m/s and at
        or above ``brake_jerk_speed_mps`` [m/s^3], linear in between.
    safe_standstill_gap_m / safe_time_gap_s: the safe gap ``d_s + h_s v`` never to be undercut
        (soft constraint with slack).
    far_gap_m: a lead farther than this is ignored (pure speed tracking) [m].
    emergency_decel_mps2: deceleration of the emergency layer (positive) [m/s^2].
    emergency_margin_m: gap kept at standstill behind the lead by the emergency layer [m].
    emergency_ttc_s: the emergency layer also acts below this time to collision [s].
    standstill_speed_mps: below this speed a negative measured acceleration is treated as 0
        (the brakes hold the car) [m/s].
    standstill_speed_margin_mps: slack on the relaxed speed lower bound while stopping [m/s].
    standstill_hold_decel_mps2: brake command holding the car when stopped too close [m/s^2].
    standstill_creep_margin_m: stopped behind a stopped lead within d0 + this, or behind any
        lead within safe_standstill_gap_m + this, the car is held; farther away the QP creeps
        up to d0 [m].
    fallback_decel_mps2: braking used when the QP fails (positive) [m/s^2].
    w_*: cost weights; slack_weight is quadratic, slack_weight_linear linear (exact penalty).
    terminal_weight: multiplier on the tracking terms of the last step.
    max_iter, osqp_rho, eps_abs, eps_rel: OSQP settings (eps 2e-3: the plan's accelerations
        are then accurate to a few mm/s^2, far below what a 0.1 s tick can actuate; measured,
        12 % fewer iterations and a 30 % lower iteration p99 than 1e-3 on the benchmark).
    osqp_alpha: ADMM relaxation (OSQP's default 1.6). With the re-simulated warm start less
        over-relaxation pays: on the ``acc_qp`` scenario 1.4 needs 6.4 warm iterations (mean,
        79 % of the ticks done at the first check) against 9.9 at 1.6, and 15.7 cold against
        22; commands stay within 0.006 m/s^2 of a 1e-7-tolerance solve.
    warm_start: reuse the previous solution (False: every solve starts cold, a baseline).
    reduce_inactive_gap_rows: solve the QP without the safe-gap rows and their slacks on ticks
        where no plan the hard limits allow can come near the safe gap (then both QPs have the
        same solution; see ``AccQp.gap_rows_inactive``). False: always the full QP.
    The warm start (when ``warm_start``): the primal iterate is the last plan's jerks (and
        slacks) shifted one step, the states re-simulated from the measured state (so the
        dynamics rows hold exactly), and the multipliers shifted one step (the active jerk and
        acceleration limits move one step per tick, so do their multipliers). It won against
        three other warm starts on the ``acc_qp`` benchmark (docs/controllers.md, which has the
        measurements); those were removed.
    """

    horizon_steps: int = 30
    dt_s: float = 0.1
    standstill_gap_m: float = 5.0
    time_gap_s: float = 1.8
    accel_min_mps2: float = -3.5
    accel_max_mps2: float = 2.0
    jerk_max_mps3: float = 2.5
    brake_jerk_standstill_mps3: float = 5.0
    brake_jerk_high_speed_mps3: float = 2.5
    brake_jerk_speed_mps: float = 20.0
    safe_standstill_gap_m: float = 2.0
    safe_time_gap_s: float = 0.6
    far_gap_m: float = 200.0
    emergency_decel_mps2: float = 8.0
    emergency_margin_m: float = 1.0
    emergency_ttc_s: float = 1.0
    standstill_speed_mps: float = 0.05
    standstill_speed_margin_mps: float = 0.3
    standstill_hold_decel_mps2: float = 0.5
    standstill_creep_margin_m: float = 0.5
    fallback_decel_mps2: float = 3.0
    w_gap: float = 0.2
    w_rel_speed: float = 1.0
    w_speed: float = 1.0
    w_accel: float = 1.0
    w_jerk: float = 0.5
    slack_weight: float = 0.1
    slack_weight_linear: float = 10.0
    terminal_weight: float = 5.0
    max_iter: int = 1000
    warm_start: bool = True
    reduce_inactive_gap_rows: bool = True
    osqp_rho: float = 3.0
    osqp_alpha: float = 1.4
    eps_abs: float = 2.0e-3
    eps_rel: float = 2.0e-3

    def __post_init__(self) -> None:
        lo, hi = TIME_GAP_RANGE_S
        if not (lo <= self.time_gap_s <= hi):
            raise ValueError(
                f"AccParams.time_gap_s = {self.time_gap_s} s is outside the selectable range "
                f"[{lo}, {hi}] s (ISO 15622)"
            )
        if self.horizon_steps < 2:
            raise ValueError(f"AccParams.horizon_steps = {self.horizon_steps} must be >= 2")
        positive = (
            "dt_s",
            "accel_max_mps2",
            "jerk_max_mps3",
            "brake_jerk_standstill_mps3",
            "brake_jerk_high_speed_mps3",
            "brake_jerk_speed_mps",
            "emergency_decel_mps2",
            "fallback_decel_mps2",
            "far_gap_m",
            "w_accel",
            "w_jerk",
            "slack_weight",
        )
        if self.safe_time_gap_s < 0.0:
            raise ValueError(f"AccParams.safe_time_gap_s = {self.safe_time_gap_s} must be >= 0")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"AccParams.{name} = {getattr(self, name)} must be > 0")
        if not self.accel_min_mps2 < 0.0:
            raise ValueError(f"AccParams.accel_min_mps2 = {self.accel_min_mps2} must be < 0")
        if self.emergency_decel_mps2 < -self.accel_min_mps2:
            raise ValueError(
                f"AccParams.emergency_decel_mps2 = {self.emergency_decel_mps2} must be >= "
                f"-accel_min_mps2 = {-self.accel_min_mps2}"
            )
        if self.standstill_gap_m < self.safe_standstill_gap_m:
            raise ValueError(
                f"AccParams.standstill_gap_m = {self.standstill_gap_m} must be >= "
                f"safe_standstill_gap_m = {self.safe_standstill_gap_m}"
            )
        if not 0.0 < self.osqp_alpha < 2.0:
            raise ValueError(
                f"AccParams.osqp_alpha = {self.osqp_alpha} must be in (0, 2) (ADMM relaxation)"
            )
        if self.max_iter < 1:
            raise ValueError(f"AccParams.max_iter = {self.max_iter} must be >= 1")

    def desired_gap_m(self, speed_mps: float) -> float:
        """The gap to keep behind a lead, d0 + h v [m]."""
        return self.standstill_gap_m + self.time_gap_s * speed_mps

    def safe_gap_m(self, speed_mps: float) -> float:
        """The gap never to undercut (soft QP constraint) [m]."""
        return self.safe_standstill_gap_m + self.safe_time_gap_s * speed_mps


@dataclass(frozen=True)
class LeadState:
    """The vehicle ahead in the ego lane.

    gap_m: bumper-to-bumper distance [m]; speed_mps: its speed [m/s];
    accel_mps2: its acceleration [m/s^2] (negative when braking).
    """

    gap_m: float
    speed_mps: float
    accel_mps2: float = 0.0
