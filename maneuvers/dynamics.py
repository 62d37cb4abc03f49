"""Kinematic bicycle about the rear axle and its RK4 discretisation (CasADi).

Cartesian state ``[x, y, yaw, v, steer, accel]``, Frenet state
``[s, d, mu, v, steer, accel]`` (arc length along the reference, signed lateral offset,
heading relative to the reference tangent); controls ``[steer_rate, jerk]`` in both.

Continuous model (Cartesian)::

    x' = v cos(yaw)   y' = v sin(yaw)   yaw' = v tan(steer) / L
    v' = accel        steer' = u_steer_rate   accel' = u_jerk

Frenet model along a reference of curvature kappa::

    s' = v cos(mu) / (1 - d kappa)   d' = v sin(mu)   mu' = v tan(steer) / L - kappa s'

Discretisation: one classic RK4 step per interval with the controls held constant over the
interval (zero-order hold). With constant steer rate and jerk, steer, accel and v are
polynomials in time that RK4 integrates exactly; only the pose is approximated, with a
local error O((v dt)^5 kappa^4) per step (see docs/maneuvers.md and the tests against the
closed-form arc at R_min).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

N_STATES = 6
N_CONTROLS = 2


def cartesian_ode(state: ca.SX, control: ca.SX, wheelbase_m: float) -> ca.SX:
    """Right-hand side of the Cartesian kinematic bicycle (rear-axle reference)."""
    yaw, v, steer, accel = state[2], state[3], state[4], state[5]
    return ca.vertcat(
        v * ca.cos(yaw),
        v * ca.sin(yaw),
        v * ca.tan(steer) / wheelbase_m,
        accel,
        control[0],
        control[1],
    )


def frenet_ode(state: ca.SX, control: ca.SX, kappa: ca.SX, wheelbase_m: float) -> ca.SX:
    """Right-hand side of the kinematic bicycle in the Frenet frame of a reference path."""
    d, mu, v, steer, accel = state[1], state[2], state[3], state[4], state[5]
    s_dot = v * ca.cos(mu) / (1.0 - d * kappa)
    return ca.vertcat(
        s_dot,
        v * ca.sin(mu),
        v * ca.tan(steer) / wheelbase_m - kappa * s_dot,
        accel,
        control[0],
        control[1],
    )


def rk4(f, x: ca.SX, dt: ca.SX | float) -> ca.SX:
    """One RK4 step of ``x' = f(x)`` (controls and parameters closed over by ``f``)."""
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def cartesian_step_function(wheelbase_m: float) -> ca.Function:
    """CasADi Function ``F(x[6], u[2], dt) -> x_next[6]``: one RK4 step (Cartesian)."""
    x = ca.SX.sym("x", N_STATES)
    u = ca.SX.sym("u", N_CONTROLS)
    dt = ca.SX.sym("dt")
    xn = rk4(lambda z: cartesian_ode(z, u, wheelbase_m), x, dt)
    return ca.Function("cartesian_rk4", [x, u, dt], [xn], ["x", "u", "dt"], ["x_next"])


def frenet_step_function(wheelbase_m: float) -> ca.Function:
    """CasADi Function ``F(x[6], u[2], kappa, dt) -> x_next[6]``: one RK4 step (Frenet).

    The reference curvature is held constant over the step (the value at the step start).
    """
    x = ca.SX.sym("x", N_STATES)
    u = ca.SX.sym("u", N_CONTROLS)
    kappa = ca.SX.sym("kappa")
    dt = ca.SX.sym("dt")
    xn = rk4(lambda z: frenet_ode(z, u, kappa, wheelbase_m), x, dt)
    return ca.Function("frenet_rk4", [x, u, kappa, dt], [xn], ["x", "u", "kappa", "dt"], ["x_next"])


def simulate_cartesian(
    x0: np.ndarray, controls: np.ndarray, dt_s: float, wheelbase_m: float, substeps: int = 1
) -> np.ndarray:
    """Integrate the Cartesian model from ``x0`` under piecewise-constant ``controls``.

    controls: shape (n, 2) of [steer_rate, jerk]; returns states of shape (n + 1, 6).
    ``substeps`` RK4 steps are taken per control interval (1 = the OCP's discretisation).
    """
    step = cartesian_step_function(wheelbase_m)
    u = np.asarray(controls, dtype=float).reshape(-1, N_CONTROLS)
    out = np.empty((u.shape[0] + 1, N_STATES))
    out[0] = np.asarray(x0, dtype=float)
    h = dt_s / substeps
    for k in range(u.shape[0]):
        z = out[k]
        for _ in range(substeps):
            z = np.asarray(step(z, u[k], h)).ravel()
        out[k + 1] = z
    return out
