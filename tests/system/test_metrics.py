"""The strict run metrics (ssti_plan/sim/metrics/, issue 16.1): each one fails on a
trajectory built to violate it and passes on a good one (closed-form cases)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import rndf
from rndf import network_geometry
from ssti_plan.collision import VehicleDims
from ssti_plan.config import adapters, load_config
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.sim import metrics as M
from ssti_plan.sim.road import drivable_region

DIMS = VehicleDims(4.8, 1.9, 1.0)
R_MIN = 6.0
LIM = M.Limits(min_turn_radius_m=R_MIN, max_steer_rad=math.atan(2.8 / R_MIN),
               max_accel_mps2=3.0, max_brake_mps2=9.0, max_speed_mps=20.0,
               max_reverse_speed_mps=2.5, safety_margin_m=0.3)
HZ = 50.0


def trace(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, v: np.ndarray | float,
          steer: np.ndarray | float = 0.0, accel: np.ndarray | float = 0.0,
          gear: np.ndarray | float = 1.0, beh: np.ndarray | int = 0,
          lat: np.ndarray | float = 0.0) -> np.ndarray:
    n = len(x)
    t = np.arange(1, n + 1) / HZ
    cols = [t, x, y, yaw, v, steer, accel, gear, beh, lat]
    return np.column_stack([np.broadcast_to(np.asarray(c, float), (n,)) for c in cols])


def circle(radius_m: float, v_mps: float, seconds: float = 10.0) -> np.ndarray:
    t = np.arange(1, int(seconds * HZ) + 1) / HZ
    th = v_mps * t / radius_m
    return trace(radius_m * np.sin(th), radius_m * (1 - np.cos(th)), th, v_mps)


def line(v_mps: np.ndarray | float, seconds: float = 10.0, x0: float = 0.0, y0: float = 0.0,
         yaw: float = 0.0) -> np.ndarray:
    n = int(seconds * HZ)
    v = np.broadcast_to(np.asarray(v_mps, float), (n,))
    s = np.cumsum(v) / HZ
    return trace(x0 + s * math.cos(yaw), y0 + s * math.sin(yaw), np.full(n, yaw), v)


# -- 1. curvature ----------------------------------------------------------------------------


@pytest.mark.parametrize("radius_m", [5.0, 10.0, 30.0])
def test_a_circle_driven_at_v_has_curvature_one_over_r(radius_m: float) -> None:
    tr = circle(radius_m, 3.0)
    k = M.path_curvature(tr[:, 0], tr[:, 1], tr[:, 2], tr[:, 4])
    ok = np.isfinite(k)
    assert ok.mean() > 0.9
    assert np.allclose(k[ok], 1.0 / radius_m, rtol=1e-4)
    m = M.curvature_metrics(tr, LIM, k)
    assert m.max_ratio == pytest.approx(R_MIN / radius_m, rel=1e-4)
    if radius_m < R_MIN:  # tighter than the car can turn: fails
        assert m.time_over_s > 9.0
    else:
        assert m.time_over_s == 0.0


def test_curvature_comes_from_the_path_not_the_steering() -> None:
    """A 5 m circle recorded with the steering at its (clamped) limit still fails."""
    tr = circle(5.0, 3.0)
    tr[:, 5] = LIM.max_steer_rad
    m = M.curvature_metrics(tr, LIM)
    assert m.max_ratio > 1.19 and m.time_over_s > 9.0
    assert m.steer_saturated_s == pytest.approx(10.0, abs=0.03)


def test_curvature_ignores_slow_samples_and_cusps() -> None:
    fwd = line(2.0, 3.0)
    back = line(-2.0, 3.0, x0=fwd[-1, 1])
    back[:, 1] = fwd[-1, 1] - np.cumsum(np.full(len(back), 2.0)) / HZ
    tr = np.vstack([fwd, back])
    tr[:, 0] = np.arange(1, len(tr) + 1) / HZ
    k = M.path_curvature(tr[:, 0], tr[:, 1], tr[:, 2], tr[:, 4])
    assert np.nanmax(np.abs(k)) < 1e-9  # no spike at the cusp
    slow = circle(2.0, 0.2)
    assert not np.isfinite(M.path_curvature(*slow[:, [0, 1, 2, 4]].T)).any()


def test_steering_saturation_time() -> None:
    tr = line(5.0, 4.0)
    tr[:100, 5] = 0.995 * LIM.max_steer_rad  # 2 s within 1 % of the limit
    tr[100:, 5] = 0.9 * LIM.max_steer_rad
    assert M.curvature_metrics(tr, LIM).steer_saturated_s == pytest.approx(2.0, abs=1e-6)


# -- 2. the strict road ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def darpa() -> tuple[M.StrictRoad, DrivePlanner, rndf.RoadNetwork]:
    cfg = load_config().config
    net = rndf.load_builtin("darpa_sample")
    paths = DrivePlanner(net, None, adapters.vehicle_params(cfg), default_lane_width_m=3.66)
    return M.strict_road(net, paths, 3.66), paths, net


def _lane_stretch(paths: DrivePlanner, lane: str, length_m: float = 30.0
                  ) -> tuple[float, float, float]:
    """The middle of the lane's longest straight stretch: x, y, yaw."""
    p, _ = paths.lane_path(rndf.LaneId.parse(lane))
    straight = np.abs(p.kappa_1pm) < 1e-3
    best, start, run = 0, 0, 0
    for i, s in enumerate(straight):
        run = run + 1 if s else 0
        if run > best:
            best, start = run, i - run + 1
    i = start + best // 2
    assert best * 0.5 > length_m + 10
    return float(p.x_m[i]), float(p.y_m[i]), float(p.yaw_rad[i])


def _along(x: float, y: float, yaw: float, lateral_m: float, v_mps: float = 3.0,
           seconds: float = 8.0, heading: float | None = None) -> np.ndarray:
    """A straight drive centred on (x, y) along yaw, ``lateral_m`` to the left."""
    n = int(seconds * HZ)
    s = (np.arange(n) - n / 2) * v_mps / HZ
    px = x + s * math.cos(yaw) - lateral_m * math.sin(yaw)
    py = y + s * math.sin(yaw) + lateral_m * math.cos(yaw)
    h = yaw if heading is None else heading
    return trace(px, py, np.full(n, h), v_mps)


def test_centred_in_the_lane_is_on_the_road(darpa) -> None:
    road, paths, _ = darpa
    x, y, yaw = _lane_stretch(paths, "3.1")
    m, _ = M.road_metrics(_along(x, y, yaw, 0.0), road, DIMS, ["drive"])
    assert m.time_outside_s == 0.0 and m.outside_episodes == 0 and m.max_outside_area_m2 == 0.0
    assert m.opposing_lane_s == 0.0 and m.no_lane_s == 0.0


def test_past_the_kerb_fails_the_strict_road_and_passes_the_old_one(darpa) -> None:
    """0.3 m past the lane's outer edge: 0.3 m x 4.8 m of the footprint off the road. The
    in-loop region (half a lane + 0.75 m) does not see it."""
    road, paths, net = darpa
    x, y, yaw = _lane_stretch(paths, "3.1")
    half = 0.5 * 3.6576
    off = -(half - 0.5 * DIMS.width_m + 0.3)  # to the right, away from the opposing lane
    tr = _along(x, y, yaw, off)
    m, _ = M.road_metrics(tr, road, DIMS, ["drive"])
    assert m.outside_episodes == 1
    assert m.time_outside_s == pytest.approx(8.0, abs=0.03)
    assert m.max_outside_area_m2 == pytest.approx(0.3 * DIMS.length_m, rel=0.02)
    old = drivable_region(net, paths, 3.66)
    assert M.outside_areas(tr[:, 1], tr[:, 2], tr[:, 3], DIMS, old).max() < 0.01


def test_the_opposing_lane_and_its_authorisation(darpa) -> None:
    road, paths, net = darpa
    x, y, yaw = _lane_stretch(paths, "3.1")
    lid, opp = rndf.LaneId.parse("3.1"), rndf.LaneId.parse("3.2")
    offset = network_geometry(net, 3.66).neighbors(lid).offsets_m[opp]  # left positive
    tr = _along(x, y, yaw, offset, seconds=6.0)  # on 3.2's centreline, 3.1's way
    m, _ = M.road_metrics(tr, road, DIMS, ["drive", "pass"])
    assert m.opposing_lane_s == pytest.approx(6.0, abs=0.1) and m.no_lane_s == 0.0
    assert m.opposing_unauthorised_s == pytest.approx(m.opposing_lane_s)
    tr[:, 8] = 1  # the same drive during a pass
    m2, _ = M.road_metrics(tr, road, DIMS, ["drive", "pass"])
    assert m2.opposing_lane_s == m.opposing_lane_s and m2.opposing_unauthorised_s == 0.0
    tr[:, 3] += math.pi  # in 3.2 heading its way: its own lane
    tr[:, 8] = 0
    m3, _ = M.road_metrics(tr, road, DIMS, ["drive"])
    assert m3.opposing_lane_s == 0.0


def test_no_lane_at_all(darpa) -> None:
    road, _, _ = darpa
    b = road.region.bounds
    tr = line(3.0, 4.0, x0=b[2] + 100.0, y0=b[3] + 100.0)
    m, own = M.road_metrics(tr, road, DIMS, ["drive"])
    assert m.no_lane_s == pytest.approx(4.0, abs=0.03) and (own < 0).all()
    assert m.max_outside_area_m2 == pytest.approx(DIMS.length_m * DIMS.width_m, rel=1e-6)


# -- 3. clearance ----------------------------------------------------------------------------


def _static(tr: np.ndarray, oid: str, x: float, y: float, yaw: float = 0.0,
            length: float = 4.0, width: float = 2.0) -> list[tuple]:
    return [(float(t), oid, x, y, yaw, length, width) for t in tr[::5, 0]]


@pytest.mark.parametrize("gap_m, fails", [(0.2, True), (1.0, False)])
def test_clearance_below_the_safety_margin_is_a_violation(gap_m: float, fails: bool) -> None:
    tr = line(2.0, 10.0)  # x from 0 to 20 m, footprint y in [-0.95, 0.95]
    obs = _static(tr, "parked", 10.0, 0.95 + gap_m + 1.0)
    m = M.clearance_metrics(tr, obs, DIMS, LIM)
    assert m.min_clearance_m == pytest.approx(gap_m, abs=1e-6)
    assert (m.margin_violations > 0) == fails and (m.time_below_margin_s > 0) == fails
    if fails:
        assert m.margin_violations == 1
        # the footprint overlaps the box's 4 m (+ the car's 4.8 m) of x: about 4.4 s at 2 m/s
        assert m.time_below_margin_s == pytest.approx(4.4, abs=0.25)


def test_time_to_collision_to_an_obstacle_ahead() -> None:
    tr = line(10.0, 1.0)  # 10 m/s along x
    front0 = tr[0, 1] + DIMS.length_m - DIMS.rear_overhang_m
    obs = [(float(tr[0, 0]), "wall", front0 + 20.0 + 1.0, 0.0, 0.0, 2.0, 2.0)]
    m = M.clearance_metrics(tr, obs, DIMS, LIM)
    assert m.min_ttc_s == pytest.approx(2.0, abs=1e-6)
    behind = [(float(tr[0, 0]), "behind", tr[0, 1] - 10.0, 0.0, 0.0, 2.0, 2.0)]
    assert math.isinf(M.clearance_metrics(tr, behind, DIMS, LIM).min_ttc_s)
    beside = [(float(tr[0, 0]), "beside", front0 + 20.0, 5.0, 0.0, 2.0, 2.0)]
    assert math.isinf(M.clearance_metrics(tr, beside, DIMS, LIM).min_ttc_s)


def test_time_to_collision_closed_form() -> None:
    """Boxes (x, y, yaw, length, width): one 10 m ahead closing at 5 m/s; one crossing 1 m
    ahead of the bumper (it passes); one beside, turned 45 deg and drifting in at 1 m/s (its
    corner leads); one overlapping now."""
    ego = np.tile([0.0, 0.0, 0.0, 4.0, 2.0], (4, 1))  # x in +-2, y in +-1
    obs = np.array([[13.0, 0.0, 0.0, 2.0, 2.0], [4.0, -10.0, math.pi / 2, 2.0, 2.0],
                    [0.0, 4.0, math.pi / 4, 2.0, 2.0], [1.0, 0.5, 0.0, 2.0, 2.0]])
    rel = np.array([[-5.0, 0.0], [0.0, 8.0], [0.0, -1.0], [0.0, 0.0]])
    t = M.sat_ttc(ego, obs, rel)
    assert t[0] == pytest.approx((12.0 - 2.0) / 5.0)
    assert math.isinf(t[1])
    assert t[2] == pytest.approx(4.0 - math.sqrt(2.0) - 1.0)
    assert t[3] == 0.0


def test_cut_in_severity(darpa) -> None:
    """The ego enters lane 3.1 at 5 m/s with a mover 10 m behind its rear bumper at 15 m/s:
    the mover needs (15 - 5)^2 / (2 * 10) = 5 m/s^2. A slower mover needs nothing."""
    road, paths, _ = darpa
    x, y, yaw = _lane_stretch(paths, "3.1")
    tr = _along(x, y, yaw, 0.0, v_mps=5.0, seconds=2.0)
    _, own = M.road_metrics(tr, road, DIMS, ["drive"])
    assert (own >= 0).all()
    t0 = float(tr[0, 0])
    rear = np.array([tr[0, 1], tr[0, 2]]) - DIMS.rear_overhang_m * np.array(
        [math.cos(yaw), math.sin(yaw)])

    ahead = np.array([math.cos(yaw), math.sin(yaw)])

    def mover(speed: float) -> list[tuple]:
        """Its front 10 m behind the ego's rear bumper at t0, then 0.1 s later."""
        c0 = rear - (10.0 + 2.25) * ahead
        return [(t0 + dt, "m", *map(float, c0 + speed * dt * ahead), yaw, 4.5, 1.8)
                for dt in (0.0, 0.1)]

    fast = M.clearance_metrics(tr, mover(15.0), DIMS, LIM, road, own)
    # the largest at the second tick: the mover gained 1 m on the ego, gap 9 m
    assert fast.max_cut_in_decel_mps2 == pytest.approx(10.0 ** 2 / (2 * 9.0), rel=1e-3)
    slow = M.clearance_metrics(tr, mover(4.0), DIMS, LIM, road, own)
    assert slow.max_cut_in_decel_mps2 == 0.0


# -- 4. tracking and comfort -----------------------------------------------------------------


def test_tracking_error() -> None:
    tr = line(5.0, 4.0)
    assert M.tracking_metrics(tr) == M.TrackingMetrics(0.0, 0.0)
    tr[:, 9] = np.where(np.arange(len(tr)) % 2, 0.4, -0.4)
    m = M.tracking_metrics(tr)
    assert m.max_lateral_error_m == pytest.approx(0.4) and m.rms_lateral_error_m == \
        pytest.approx(0.4)


def test_a_straight_line_at_constant_speed_has_no_jerk() -> None:
    tr = line(8.0)
    c = M.comfort_metrics(tr, M.path_curvature(*tr[:, [0, 1, 2, 4]].T))
    assert c.max_long_accel_mps2 < 1e-9 and c.max_long_jerk_mps3 < 1e-9
    assert c.max_lat_accel_mps2 < 1e-9 and c.max_lat_jerk_mps3 < 1e-9


def test_comfort_fails_on_a_speed_step_and_a_tight_fast_circle() -> None:
    v = np.where(np.arange(500) < 250, 5.0, 7.0)  # +2 m/s in one tick
    tr = line(v)
    c = M.comfort_metrics(tr, M.path_curvature(*tr[:, [0, 1, 2, 4]].T))
    assert c.max_long_accel_mps2 == pytest.approx(2.0 * HZ)
    assert c.max_long_jerk_mps3 == pytest.approx(2.0 * HZ * HZ)
    ramp = line(np.linspace(1.0, 11.0, 500))  # 2 m/s^2 for 10 s: no jerk inside
    cr = M.comfort_metrics(ramp, M.path_curvature(*ramp[:, [0, 1, 2, 4]].T))
    assert cr.max_long_accel_mps2 == pytest.approx(10.0 / 499 * HZ, rel=1e-6)
    assert cr.max_long_jerk_mps3 < 1e-6
    circ = circle(20.0, 10.0)
    cc = M.comfort_metrics(circ, M.path_curvature(*circ[:, [0, 1, 2, 4]].T))
    assert cc.max_lat_accel_mps2 == pytest.approx(10.0 ** 2 / 20.0, rel=1e-3)
    assert cc.rms_lat_accel_mps2 == pytest.approx(5.0, rel=1e-3)
    assert cc.max_lat_jerk_mps3 < 1e-2


# -- 5. plant physics ------------------------------------------------------------------------


def test_a_gear_change_while_moving_is_counted() -> None:
    tr = line(np.concatenate([np.full(100, 1.0), np.full(100, 0.0), np.full(100, -1.0)]), 6.0)
    tr[150:, 7] = -1.0  # reverse at standstill: fine
    assert M.physics_metrics(tr, LIM).gear_changes_moving == 0
    tr[50:, 7] = -1.0  # reverse engaged at 1 m/s forward
    assert M.physics_metrics(tr, LIM).gear_changes_moving == 1


def test_accel_and_speed_limits() -> None:
    tr = line(np.linspace(0.0, 10.0, 500))
    tr[:, 6] = 1.0
    p = M.physics_metrics(tr, LIM)
    assert (p.accel_over_limit_samples, p.speed_change_over_limit_samples,
            p.speed_over_limit_samples) == (0, 0, 0)
    tr[10, 6] = 4.93  # the plant reported more than max_accel
    tr[300:, 4] = 25.0  # a jump in speed beyond the limit
    p = M.physics_metrics(tr, LIM)
    assert p.accel_over_limit_samples == 1
    assert p.speed_change_over_limit_samples == 1
    assert p.speed_over_limit_samples == 200 and p.max_speed_mps == 25.0
    rev = line(-3.0, 1.0)
    assert M.physics_metrics(rev, LIM).speed_over_limit_samples == 50


# -- the run ---------------------------------------------------------------------------------


def test_run_metrics_json_has_no_infinities() -> None:
    tr = line(5.0, 2.0)
    road_m = M.RoadMetrics(0.0, 0.0, 0, 0.0, 0.0, 0.0)
    m = M.RunMetrics(M.curvature_metrics(tr, LIM), road_m,
                     M.clearance_metrics(tr, [], DIMS, LIM), M.tracking_metrics(tr),
                     M.comfort_metrics(tr, M.path_curvature(*tr[:, [0, 1, 2, 4]].T)),
                     M.physics_metrics(tr, LIM))
    doc = m.to_json()
    assert doc["clearance"]["min_clearance_m"] is None and doc["clearance"]["min_ttc_s"] is None
    json.dumps(doc, allow_nan=False)


def test_a_closed_loop_run_reports_the_metrics() -> None:
    """The metrics are computed at the end of Simulation.run, in run.json and the summary."""
    from ssti_plan.config import default_config
    from ssti_plan.sim.record import timeline
    from ssti_plan.sim.scenario import parse_scenario
    from ssti_plan.sim.simulator import Simulation

    sc = parse_scenario("name: short\nmap: darpa_sample\nmission: [1, 2]\n"
                        "end: {time_limit_s: 20}\n")
    res = Simulation(sc, default_config()).run()
    assert isinstance(res.metrics, M.RunMetrics)
    doc = json.loads(json.dumps(res.to_json(), allow_nan=False))
    assert set(doc["metrics"]) == {"curvature", "road", "clearance", "tracking", "comfort",
                                   "physics"}
    assert doc["metrics"]["clearance"]["safety_margin_m"] == 0.3
    assert doc["metrics"]["physics"]["gear_changes_moving"] == 0
    assert "strict: curvature ratio" in timeline(res)
