"""VehicleParams validation and geometry; Trajectory helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuvers import FORWARD, REVERSE, Trajectory, VehicleParams, footprint_corners


def test_defaults_and_derived_steer_limit() -> None:
    v = VehicleParams()
    assert (v.length_m, v.width_m, v.wheelbase_m, v.rear_overhang_m) == (4.8, 1.9, 2.8, 1.0)
    assert v.min_turn_radius_m == 6.0
    # tan(steer_max) / L = 1 / R_min
    assert math.tan(v.max_steer_rad) / v.wheelbase_m == pytest.approx(1.0 / 6.0)
    assert v.front_length_m == pytest.approx(3.8)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("width_m", -1.0, "width_m"),
        ("min_turn_radius_m", float("nan"), "min_turn_radius_m"),
        ("max_jerk_mps3", 0.0, "max_jerk_mps3"),
        ("wheelbase_m", 4.5, "wheelbase_m"),
        ("min_turn_radius_m", 0.5, "min_turn_radius_m"),
    ],
)
def test_validation_names_the_field(field: str, value: float, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        VehicleParams(**{field: value})


def test_footprint_corners_known_pose() -> None:
    v = VehicleParams()
    c = footprint_corners(np.array([1.0]), np.array([2.0]), np.array([math.pi / 2]), v)[0]
    # heading +y: the front is 3.8 m up, the left side is -x
    assert c[0] == pytest.approx([1.0 - 0.95, 2.0 + 3.8])
    assert c[2] == pytest.approx([1.0 + 0.95, 2.0 - 1.0])


def test_disc_cover_contains_corners() -> None:
    v = VehicleParams()
    centres, r = v.disc_cover(3)
    corners = v.corner_offsets()
    for cx, cy in corners:
        assert min(math.hypot(cx - c, cy) for c in centres) <= r + 1e-12


def _traj() -> Trajectory:
    t = np.arange(5) * 1.0
    x = np.array([0.0, 1.0, 2.0, 1.5, 1.0])
    v = np.array([0.0, 1.0, 0.0, -0.5, 0.0])
    gear = np.array([FORWARD, FORWARD, FORWARD, REVERSE, REVERSE])
    z = np.zeros(5)
    return Trajectory(t, x, z, z, v, z, z, gear)


def test_trajectory_helpers() -> None:
    tr = _traj()
    assert tr.length_m == pytest.approx(3.0)
    assert tr.cusps.tolist() == [2]
    assert tr.n_cusps == 1
    s = tr.sample(2.5)
    assert s.x_m == pytest.approx(1.75) and s.v_mps == pytest.approx(-0.25)
    rows = tr.to_list()
    assert len(rows) == 5 and rows[3] == [3.0, 1.5, 0.0, 0.0, -0.5, 0.0]


def test_trajectory_rejects_bad_arrays() -> None:
    z = np.zeros(3)
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory(np.array([0.0, 1.0, 1.0]), z, z, z, z, z, z, np.ones(3, dtype=int))
    with pytest.raises(ValueError, match="x_m"):
        Trajectory(np.arange(3.0), np.zeros(2), z, z, z, z, z, np.ones(3, dtype=int))
    with pytest.raises(ValueError, match="gear"):
        Trajectory(np.arange(3.0), z, z, z, z, z, z, np.zeros(3, dtype=int))
