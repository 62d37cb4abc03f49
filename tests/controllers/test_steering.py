"""Path tracking with a kinematic bicycle (rear axle) and a first-order steering lag."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg

from controllers import (
    ProfileLimits,
    SpeedController,
    SpeedProfiler,
    SteeringController,
    SteeringParams,
    TrackPath,
    lqr_gains,
    wrap_angle_rad,
)

PARAMS = SteeringParams()
R_MIN = PARAMS.min_turn_radius_m


@dataclass
class Bicycle:
    """Rear-axle kinematic bicycle; the wheels follow the command with time constant tau_s."""

    x: float
    y: float
    yaw: float
    steer: float = 0.0
    tau_s: float = 0.1
    wheelbase_m: float = PARAMS.wheelbase_m

    def advance(self, steer_cmd: float, v_signed: float, dt: float, substeps: int = 5) -> None:
        h = dt / substeps
        for _ in range(substeps):
            self.steer += (steer_cmd - self.steer) * h / self.tau_s
            self.x += v_signed * math.cos(self.yaw) * h
            self.y += v_signed * math.sin(self.yaw) * h
            self.yaw += v_signed * math.tan(self.steer) / self.wheelbase_m * h


def straight(direction: int, length: float = 200.0, n: int = 801) -> TrackPath:
    s = np.linspace(0.0, length, n)
    x = s if direction > 0 else -s  # reversing along -x while facing +x
    return TrackPath(x, np.zeros(n), np.zeros(n), np.zeros(n), np.full(n, direction))


def circle(direction: int, radius: float, turns: float = 2.0, n: int = 1601) -> TrackPath:
    """Counter-clockwise circle through the origin; in reverse the car faces backwards."""
    th = np.linspace(0.0, 2 * math.pi * turns, n)
    x = radius * np.sin(th)
    y = radius - radius * np.cos(th)
    if direction > 0:
        return TrackPath(x, y, th, np.full(n, 1.0 / radius), np.full(n, 1))
    return TrackPath(x, y, th + math.pi, np.full(n, -1.0 / radius), np.full(n, -1))


def track(path: TrackPath, e0: float, th0: float, speed: float, duration: float, dt: float = 0.05):
    """Closed loop at constant speed; returns (errors, steering commands, rates, plant)."""
    ctrl = SteeringController(path, PARAMS)
    yaw0 = path.yaw_rad[0]
    car = Bicycle(path.x_m[0] - e0 * math.sin(yaw0), path.y_m[0] + e0 * math.cos(yaw0), yaw0 + th0)
    errs, cmds = [], []
    for _ in range(int(duration / dt)):
        cmd = ctrl.step(car.x, car.y, car.yaw, speed, dt)
        errs.append((cmd.lateral_error_m, cmd.heading_error_rad, cmd.s_m))
        cmds.append(cmd.steer_rad)
        car.advance(cmd.steer_rad, cmd.direction * speed, dt)
    cmds_arr = np.array(cmds)
    rates = np.diff(np.concatenate(([0.0], cmds_arr))) / dt
    return np.array(errs), cmds_arr, rates, car


def assert_limits(cmds: np.ndarray, rates: np.ndarray) -> None:
    assert np.all(np.abs(cmds) <= PARAMS.max_steer_rad + 1e-12)
    assert np.all(np.abs(rates) <= PARAMS.max_steer_rate_radps + 1e-9)


def test_lqr_gains_match_the_riccati_solution() -> None:
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    for length, qh in [(3.0, 0.0), (8.0, 0.5), (12.0, 2.0)]:
        q = np.diag([1.0 / length**4, qh / length**2])
        p = scipy.linalg.solve_continuous_are(a, b, q, np.eye(1))
        k_ref = (b.T @ p).ravel()
        assert lqr_gains(length, qh) == pytest.approx(tuple(k_ref), rel=1e-9)


ERRORS = [(1.0, math.radians(10)), (-1.0, -math.radians(10)), (1.0, -math.radians(10))]


@pytest.mark.parametrize(("e0", "th0"), ERRORS)
@pytest.mark.parametrize(("direction", "speed"), [(1, 5.0), (1, 12.0), (-1, 2.0)])
def test_straight_line_converges_forward_and_reverse(direction, speed, e0, th0) -> None:
    errs, cmds, rates, _ = track(straight(direction), e0, th0, speed, duration=min(150.0, 15.0 * speed) / speed)
    assert_limits(cmds, rates)
    tail = errs[-int(0.25 * len(errs)) :]
    assert np.all(np.abs(tail[:, 0]) < 0.02)
    assert np.all(np.abs(tail[:, 1]) < math.radians(0.5))
    # settles, no sustained oscillation: the error never grows back above 10 % of the start
    half = errs[len(errs) // 2 :]
    assert np.abs(half[:, 0]).max() < 0.1 * abs(e0)


@pytest.mark.parametrize(("e0", "th0"), [*ERRORS, (-1.0, math.radians(10))])
@pytest.mark.parametrize(("direction", "speed"), [(1, 3.0), (-1, 2.0)])
def test_arc_at_minimum_radius_converges_forward_and_reverse(direction, speed, e0, th0) -> None:
    path = circle(direction, R_MIN)
    errs, cmds, rates, _ = track(path, e0, th0, speed, duration=2 * math.pi * R_MIN * 1.9 / speed)
    assert_limits(cmds, rates)
    tail = errs[-int(0.2 * len(errs)) :]
    # at R_min the feed-forward alone needs full lock: errors close only from one side, so
    # convergence is slower and ends at a few centimetres
    assert np.all(np.abs(tail[:, 0]) < 0.05)
    assert np.all(np.abs(tail[:, 1]) < math.radians(2.0))


def test_reverse_out_and_forward_back_through_a_cusp() -> None:
    """Forward 15 m along +x, then reverse 12 m back with a curve; profile + speed control."""
    n1 = 61
    x1 = np.linspace(0.0, 15.0, n1)
    fwd = (x1, np.zeros(n1), np.zeros(n1), np.zeros(n1), np.ones(n1, dtype=int))
    # reverse: back up along an arc of radius 10 m bending to the left of travel
    r = 10.0
    th = np.linspace(0.0, 12.0 / r, 49)[1:]
    xr = 15.0 - r * np.sin(th)
    yr = -(r - r * np.cos(th))
    yaw_r = th  # facing +x-ish, the heading turns as the rear swings
    rev = (xr, yr, yaw_r, np.full(th.size, -1.0 / r), -np.ones(th.size, dtype=int))
    path = TrackPath(*(np.concatenate((a, b)) for a, b in zip(fwd, rev, strict=True)))
    assert path.cusp_indices.tolist() == [n1 - 1]
    lengths = [path.s_m[n1 - 1], path.s_m[-1] - path.s_m[n1 - 1]]
    profile = SpeedProfiler(ProfileLimits(max_speed_mps=3.0)).multi_point_turn(lengths, [1, -1])
    assert profile.success
    steer_ctrl = SteeringController(path, PARAMS)
    speed_ctrl = SpeedController()
    car = Bicycle(0.0, 0.3, math.radians(5))
    v = 0.0
    dt = 0.05
    segments_seen = set()
    max_err_after_settle = 0.0
    for k in range(int((profile.duration_s + 3.0) / dt)):
        ref = profile.at_time(k * dt)
        cmd = steer_ctrl.step(car.x, car.y, car.yaw, v * ref.direction, dt)
        segments_seen.add(cmd.segment)
        if k * dt > 6.0:
            max_err_after_settle = max(max_err_after_settle, abs(cmd.lateral_error_m))
        acc = speed_ctrl.step(ref.v_mps, ref.a_mps2, v, dt).accel_cmd_mps2
        car.advance(cmd.steer_rad, ref.direction * v, dt)
        v = max(v + acc * dt, 0.0)
    assert segments_seen == {0, 1}
    assert max_err_after_settle < 0.15
    assert math.hypot(car.x - path.x_m[-1], car.y - path.y_m[-1]) < 0.3
    assert abs(wrap_angle_rad(car.yaw - path.yaw_rad[-1])) < math.radians(3)


def test_track_path_validation_names_the_field() -> None:
    z = np.zeros(5)
    with pytest.raises(ValueError, match="TrackPath.y_m has 4 samples"):
        TrackPath(z, np.zeros(4), z, z, np.ones(5))
    with pytest.raises(ValueError, match="direction"):
        TrackPath(z, z, z, z, np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        TrackPath(z, z, np.full(5, np.nan), z, np.ones(5))


def test_from_poses_recovers_the_curvature_of_a_circle() -> None:
    for direction in (1, -1):
        p = circle(direction, 12.0, turns=0.5, n=200)
        rebuilt = TrackPath.from_poses(p.x_m, p.y_m, p.yaw_rad, p.direction)
        assert np.allclose(rebuilt.curvature_1pm, p.curvature_1pm, rtol=1e-3)


def test_steering_params_validation() -> None:
    with pytest.raises(ValueError, match="max_steer_rate_radps"):
        SteeringParams(max_steer_rate_radps=0.0)
    assert SteeringParams().min_turn_radius_m == pytest.approx(6.0)


def _arc(x0, y0, yaw0, radius, length, direction, turn, n):
    """Rear-axle poses along an arc: ``turn`` +1 left / -1 right of the *heading*, driven in
    ``direction``; returns arrays and the steering curvature (maneuvers' convention)."""
    sig = np.linspace(0.0, length, n)
    dyaw = direction * turn * sig / radius  # heading change per travelled distance
    yaw = yaw0 + dyaw
    # integrate the rear-axle motion exactly: d(x, y)/dsigma = direction * (cos, sin)(yaw)
    if turn == 0:
        x = x0 + direction * sig * math.cos(yaw0)
        y = y0 + direction * sig * math.sin(yaw0)
    else:
        k = direction * turn / radius
        x = x0 + direction * (np.sin(yaw) - math.sin(yaw0)) / k
        y = y0 - direction * (np.cos(yaw) - math.cos(yaw0)) / k
    kappa = np.full(n, turn / radius)
    return x, y, yaw, kappa, np.full(n, direction, dtype=int)


def test_three_point_turn_at_r_min_like_maneuvers_produces() -> None:
    """Forward left arc, reverse right arc, forward left arc (all at R_min), as arrays with the
    cusp sample in the move that ends there; tracked with profile + speed controller."""
    moves = [(+1, +1, 6.0), (-1, -1, 5.0), (+1, +1, 6.0)]
    xs, ys, yaws, ks, ds = [], [], [], [], []
    x0, y0, yaw0 = 0.0, 0.0, 0.0
    for i, (direction, turn, length) in enumerate(moves):
        x, y, yaw, k, d = _arc(x0, y0, yaw0, R_MIN, length, direction, turn, 41)
        sl = slice(0 if i == 0 else 1, None)
        for acc_list, arr in zip((xs, ys, yaws, ks, ds), (x, y, yaw, k, d), strict=True):
            acc_list.append(arr[sl])
        x0, y0, yaw0 = x[-1], y[-1], yaw[-1]
    path = TrackPath(*(np.concatenate(a) for a in (xs, ys, yaws, ks, ds)))
    assert len(path.segments) == 3
    # sanity of the construction: the curvature matches the heading change per distance
    rebuilt = TrackPath.from_poses(path.x_m, path.y_m, path.yaw_rad, path.direction)
    inner = np.ones(path.n, dtype=bool)
    inner[path.cusp_indices] = False
    assert np.allclose(rebuilt.curvature_1pm[inner][1:-1], path.curvature_1pm[inner][1:-1],
                       atol=2e-3)
    lengths = [m[2] for m in moves]
    profile = SpeedProfiler(ProfileLimits(max_speed_mps=2.0)).multi_point_turn(
        lengths, [m[0] for m in moves]
    )
    steer_ctrl = SteeringController(path, PARAMS)
    speed_ctrl = SpeedController()
    car = Bicycle(0.0, 0.2, math.radians(3))
    v, dt = 0.0, 0.05
    cmds, errs, segs = [], [], []
    clock = 0.0  # profile time; held at standstill until the wheels are at the new lock
    for _ in range(int((profile.duration_s + 10.0) / dt)):
        ref = profile.at_time(clock)
        cmd = steer_ctrl.step(car.x, car.y, car.yaw, v, dt, gear=ref.direction)
        cmds.append(cmd.steer_rad)
        errs.append(cmd.lateral_error_m)
        segs.append(cmd.segment)
        if cmd.steer_settled or v > 0.05:
            clock += dt
        acc = speed_ctrl.step(ref.v_mps, ref.a_mps2, v, dt).accel_cmd_mps2
        car.advance(cmd.steer_rad, ref.direction * v, dt)
        v = max(v + acc * dt, 0.0)
    assert sorted(set(segs)) == [0, 1, 2] and segs == sorted(segs)
    cmds_arr = np.array(cmds)
    assert_limits(cmds_arr, np.diff(np.concatenate(([0.0], cmds_arr))) / dt)
    assert np.abs(np.array(errs)).max() < 0.35
    assert math.hypot(car.x - path.x_m[-1], car.y - path.y_m[-1]) < 0.35
    assert abs(wrap_angle_rad(car.yaw - path.yaw_rad[-1])) < math.radians(5)


def test_reset_with_a_station_hint_tracks_a_path_replaced_under_a_moving_car() -> None:
    # a straight path along x, the car 30 m along it on the line: with the hint the
    # reference point is abreast the car (no lateral error); without it the search window
    # around the path's start holds the reference point metres behind the car
    from controllers import SteeringController, TrackPath

    n = 201
    x = np.linspace(0.0, 100.0, n)
    path = TrackPath(x, np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n, dtype=int))
    hinted = SteeringController(path)
    hinted.reset(0.0, s_hint_m=30.0)
    cmd = hinted.step(30.0, 0.05, 0.0, 5.0, 0.02)
    assert cmd.s_m == pytest.approx(30.0, abs=0.01)
    assert abs(cmd.lateral_error_m) < 0.06
    plain = SteeringController(path)
    plain.reset(0.0)
    assert plain.step(30.0, 0.05, 0.0, 5.0, 0.02).s_m < 15.0
