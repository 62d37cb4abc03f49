"""Closed-form stopping kinematics of the ACC's safety layers: the speed-dependent braking-jerk
limit, the constant deceleration that stops behind a (braking) lead, the time to collision."""

from __future__ import annotations

import math

import numpy as np

from controllers.acc.params import AccParams, LeadState


def braking_jerk_limit_mps3(
    params: AccParams, speed_mps: float | np.ndarray
) -> float | np.ndarray:
    """Speed-dependent braking-jerk limit (positive) [m/s^3]: linear from the standstill value
    to the high-speed value at ``brake_jerk_speed_mps``, constant above."""
    return np.interp(
        speed_mps,
        (0.0, params.brake_jerk_speed_mps),
        (params.brake_jerk_standstill_mps3, params.brake_jerk_high_speed_mps3),
    )


def required_decel_mps2(
    ego_speed_mps: float, lead: LeadState, margin_m: float
) -> float:
    """Constant ego deceleration (positive) [m/s^2] that ends behind the lead with ``margin_m``.

    The lead keeps its current acceleration if braking (until it stops) or its speed otherwise.
    Returns ``inf`` when the gap is already below the margin and the ego is still closing.
    """
    v = max(ego_speed_mps, 0.0)
    vl = max(lead.speed_mps, 0.0)
    room = lead.gap_m - margin_m
    al = min(lead.accel_mps2, 0.0)
    if room <= 0.0:
        closing = v > vl or (v > 0.0 and al < 0.0)
        return math.inf if closing else 0.0
    b_closing = (v - vl) ** 2 / (2.0 * room) if v > vl else 0.0
    if al >= -1e-9:
        return b_closing
    # braking lead: it stops after t_l, having covered vl^2 / (2 |al|)
    t_l = vl / -al
    b_stop = v * v / (2.0 * (room + vl * vl / (2.0 * -al)))
    b = b_stop
    if v > vl:
        # the gap is smallest when the speeds meet; if that happens before the lead stops, the
        # relative deceleration b - |al| must absorb the closing speed within the room
        b1 = -al + b_closing
        t_meet = 2.0 * room / (v - vl)
        if t_meet <= t_l:
            b = max(b, b1)
    return b


def time_to_collision_s(ego_speed_mps: float, lead: LeadState) -> float:
    """Gap over closing speed at constant speeds [s]; ``inf`` when the gap is not closing."""
    closing = ego_speed_mps - lead.speed_mps
    if closing <= 0.0:
        return math.inf
    return max(lead.gap_m, 0.0) / closing
