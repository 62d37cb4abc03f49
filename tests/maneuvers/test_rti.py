"""The SQP real-time iteration (``maneuvers.rti``, ``LaneChangeConfig(solver="rti")``).

Known answers: Gauss-Newton iterations from a fixed parameter vector converge to IPOPT's
optimum of the same NLP (an independent solver); in the receding loop each one-iteration tick
stays close to IPOPT's warm solution of the same tick. Failure paths: a failed QP or a
violating step falls back to IPOPT (counted), bad input and infeasible corridors are statuses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import maneuvers as mn
from maneuvers.lane_change_core import NmpcCore
from maneuvers.result import ManeuverStatus
from maneuvers.rti import RtiQp, RtiStep

VEH = mn.VehicleParams(max_speed_mps=35.0)
REF = mn.ReferencePath.straight(3000.0)
LANE_M = 3.5


def _core(m: int, solver: str = "ipopt", **kw) -> NmpcCore:
    return NmpcCore(VEH, mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1, max_obstacles=m,
                                           solver=solver, **kw))


def _request(state: mn.FrenetState, target: float, obstacles=(), start=(0.0, 0.0),
             length: float | None = None) -> mn.LaneChangeRequest:
    return mn.LaneChangeRequest(state, target, 12.0, -0.5 * LANE_M, 1.5 * LANE_M,
                             obstacles=obstacles, start_s_m=start[0], start_offset_m=start[1],
                             length_m=length)


def _gauss_newton(core: NmpcCore, req: mn.LaneChangeRequest, iterations: int,
                  start: np.ndarray | None = None):
    """Iterate RTI steps on one fixed parameter vector from ``start`` (default: the cold
    initial guess)."""
    core.reset()
    tick = core.parameters(REF, req)
    core._kappa_guess = np.concatenate([tick.kappa_1pm, tick.kappa_1pm[-1:]])
    w = core._initial_guess(req.state.as_array(), tick.d_ref_m, tick.s_pred_m, 12.0)
    if start is not None:
        w = start.copy()
    cfg = core.config
    lbg, ubg = core._lbg.copy(), core._ubg.copy()
    lbg[core._corner_rows] = np.repeat(tick.d_lo_m + cfg.corridor_margin_m, 4)
    ubg[core._corner_rows] = np.repeat(tick.d_hi_m - cfg.corridor_margin_m, 4)
    qp = core._rti_qp()
    steps: list[RtiStep] = []
    lam_g = lam_x = None
    for _ in range(iterations):
        st = qp.step(w, tick.p, lbg, ubg, lam_g, lam_x)
        assert st.ok, st.status
        steps.append(st)
        w, lam_g, lam_x = st.w, st.lam_g, st.lam_x
    return w, lam_g, steps, tick, lbg, ubg


@pytest.mark.parametrize("binding", [False, True], ids=["free", "obstacle_binding"])
def test_gauss_newton_iterations_reach_the_ipopt_optimum(binding: bool) -> None:
    # free: from the cold initial guess. binding: a parked car in the target lane 30 m ahead
    # and a 60 m reference that would drive into it, so the obstacle rows are active at the
    # optimum; from IPOPT's optimum of the neighbouring problem (the car 3 m further on: the
    # RTI's situation, a solution of the previous tick's parameters)
    def request(s_obs: float) -> mn.LaneChangeRequest:
        obs = (mn.Obstacle.from_box(s_obs, LANE_M, 4.5, 1.8),) if binding else ()
        return _request(mn.FrenetState(0.0, 0.0, 0.0, 12.0), LANE_M, obs,
                        length=60.0 if binding else None)

    req = request(30.0)
    core = _core(1 if binding else 0)
    start = None
    if binding:
        near = core.solve(REF, request(33.0), warm_start=False)
        assert near.success, near.message
        start = core._warm["x"]
    ref_res = core.solve(REF, req, warm_start=False)
    assert ref_res.success, ref_res.message
    if start is not None:
        assert np.max(np.abs(start[core._zidx] - ref_res.frenet_states)) > 0.1  # far enough
    w, y, steps, tick, lbg, ubg = _gauss_newton(core, req, 25, start)
    z = w[core._zidx]
    assert np.max(np.abs(z - ref_res.frenet_states)) < 2e-3
    assert core._rti_qp().cost(w, tick.p) == pytest.approx(ref_res.cost, rel=1e-4)
    assert steps[-1].step_inf < 1e-4 < steps[0].step_inf  # it converged, from far away
    assert core._violation(w, tick.p, lbg, ubg) < 1e-5
    obstacle_rows = np.concatenate([core.layout.path_rows(k)[5:] for k in range(41)])
    active = np.abs(y[obstacle_rows]) > 1e-6
    assert active.any() == binding


def _receding(planner: mn.LaneChangePlanner, ticks: int, obstacles=None):
    state = mn.FrenetState(0.0, 0.0, 0.0, 12.0)
    out = []
    for k in range(ticks):
        obs = obstacles(0.1 * k) if obstacles else ()
        req = _request(state, LANE_M, obs)
        res = planner.solve(REF, req)
        out.append((req, res))
        assert res.success, (k, res.message)
        z = res.frenet_states[1]
        # the measured state: the prediction plus a small disturbance
        state = mn.FrenetState(z[0], z[1] + 0.01 * math.sin(0.9 * k), z[2], z[3], z[4], z[5])
    return out


@pytest.mark.parametrize("mover", [False, True], ids=["no_obstacle", "slower_car_ahead"])
def test_receding_rti_ticks_track_the_ipopt_solution(mover: bool) -> None:
    cfg = mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1, solver="rti")
    rti = mn.LaneChangePlanner(VEH, cfg)
    ipopt = mn.LaneChangePlanner(VEH, mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1))

    def car(t: float):
        return (mn.Obstacle.from_box(25.0 + 9.0 * t, 0.0, 4.8, 1.9, vs_mps=9.0),)

    ticks = _receding(rti, 60, car if mover else None)
    kinds = [res.message.split(":")[0] for _, res in ticks]
    assert kinds[0] == "ipopt" and kinds[1:] == ["rti"] * 59  # seeded once, then RTI only
    worst = 0.0
    for req, res in ticks[5:]:
        ref = ipopt.solve(REF, req, warm_start=False)
        assert ref.success
        worst = max(worst, float(np.max(np.abs(res.frenet_states[:, 1]
                                                - ref.frenet_states[:, 1]))))
    assert worst < 0.05, f"RTI lateral plan differs from IPOPT's by {worst:.3f} m"
    # the ticks are real lane changes: the car ends in the target lane
    assert ticks[-1][1].frenet_states[-1, 1] == pytest.approx(LANE_M, abs=0.1)


def test_a_failed_qp_falls_back_to_ipopt_and_is_counted(monkeypatch) -> None:
    pl = mn.LaneChangePlanner(VEH, mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1, solver="rti"))
    _receding(pl, 3)
    fails = RtiStep(None, None, None, "max iterations", 7, float("nan"), 0.0, 0.0)
    monkeypatch.setattr(RtiQp, "step", lambda self, *a, **k: fails)
    before = sum(c.rti_fallbacks for c in pl._cores.values())
    res = pl.solve(REF, _request(mn.FrenetState(3.6, 0.02, 0.0, 12.0), LANE_M))
    assert res.success and res.message.startswith("ipopt")
    assert sum(c.rti_fallbacks for c in pl._cores.values()) == before + 1


def test_the_violation_gate_can_reject_every_rti_tick() -> None:
    pl = mn.LaneChangePlanner(VEH, mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1, solver="rti",
                                                 rti_max_iterations=1, rti_max_violation=1e-14))
    ticks = _receding(pl, 6)
    assert all(res.message.startswith("ipopt") for _, res in ticks)
    assert sum(c.rti_fallbacks for c in pl._cores.values()) == 5


def test_bad_input_and_an_infeasible_corridor_are_statuses() -> None:
    pl = mn.LaneChangePlanner(VEH, mn.LaneChangeConfig(horizon_steps=40, dt_s=0.1, solver="rti"))
    _receding(pl, 2)
    bad = pl.solve(REF, _request(mn.FrenetState(float("nan"), 0.0, 0.0, 12.0), LANE_M))
    assert bad.status is ManeuverStatus.INVALID_INPUT and not bad.success
    narrow = mn.LaneChangeRequest(mn.FrenetState(0.0, 0.0, 0.0, 12.0), 0.0, 12.0, -0.9, 0.9)
    res = pl.solve(REF, narrow)
    assert res.status is ManeuverStatus.INFEASIBLE and res.trajectory is None


@pytest.mark.parametrize("field,value", [("rti_iterations", 0), ("rti_max_violation", 0.0),
                                         ("rti_max_violation", float("nan")),
                                         ("solver", "sqp")])
def test_config_rejects_bad_rti_settings(field: str, value) -> None:
    with pytest.raises(ValueError, match=field.split("_")[0]):
        mn.LaneChangeConfig(**{field: value})
