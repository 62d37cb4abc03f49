"""Property tests (hypothesis) of invariants: lane changes and obstacle geometry."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuvers import VehicleParams, check_feasibility, plan_lane_change
from maneuvers.lane_change_problem import inflate_ellipse

VEH = VehicleParams(max_speed_mps=35.0)


@settings(max_examples=8, deadline=None)
@given(speed=st.floats(3.0, 30.0), width=st.floats(3.0, 4.5), left=st.booleans())
def test_lane_change_invariants(speed: float, width: float, left: bool) -> None:
    plan = plan_lane_change(speed, width, "left" if left else "right", vehicle=VEH)
    assert plan.feasible, plan.result.message
    tr = plan.result.trajectory
    for arr in (tr.x_m, tr.y_m, tr.yaw_rad, tr.v_mps, tr.steer_rad, tr.accel_mps2):
        assert np.all(np.isfinite(arr))
    assert check_feasibility(tr, VEH, plan.corridor) == []
    z = plan.result.frenet_states
    assert abs(z[-1, 1] - plan.target_offset_m) <= 0.06
    # the car never moves away from the target lane by more than 10 cm from its closest
    # approach so far (no swerve; a few cm of overshoot and settle are allowed)
    err = np.abs(z[:, 1] - plan.target_offset_m)
    assert np.all(err <= np.minimum.accumulate(err) + 0.1)
    sign = 1.0 if left else -1.0
    assert np.all(sign * (z[:, 1] - plan.target_offset_m) <= 0.1)


@settings(max_examples=200, deadline=None)
@given(a=st.floats(0.5, 5.0), b=st.floats(0.5, 5.0), r=st.floats(0.1, 3.0),
       t=st.floats(0.0, 2 * math.pi))
def test_inflated_ellipse_contains_the_disc_swept_ellipse(a: float, b: float, r: float,
                                                          t: float) -> None:
    """The NMPC keeps disc centres outside inflate_ellipse(a, b, r); that is conservative
    only if every point of the ellipse (a, b) grown by r lies inside it (any t, not only
    the function's own samples)."""
    A, B = inflate_ellipse(a, b, r)
    x, y = a * math.cos(t), b * math.sin(t)
    nx, ny = b * math.cos(t), a * math.sin(t)  # outward normal of the ellipse at t
    k = r / math.hypot(nx, ny)
    px, py = x + k * nx, y + k * ny
    assert (px / A) ** 2 + (py / B) ** 2 <= 1.0 + 1e-9
    assert A >= a + r and B >= b + r


def test_plain_inflation_is_not_conservative_for_eccentric_ellipses() -> None:
    # regression: (a + r, b + r) was used first; it misses the grown shape of a parked car
    a, b, r = 3.39, 1.34, 1.44
    t = np.linspace(0, 2 * np.pi, 2000)
    nx, ny = b * np.cos(t), a * np.sin(t)
    k = r / np.hypot(nx, ny)
    px, py = a * np.cos(t) + k * nx, b * np.sin(t) + k * ny
    assert np.max((px / (a + r)) ** 2 + (py / (b + r)) ** 2) > 1.0
    A, B = inflate_ellipse(a, b, r)
    assert np.max((px / A) ** 2 + (py / B) ** 2) <= 1.0
