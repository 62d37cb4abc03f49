"""Decision events and controller events are told apart (issue 16.1): ``follow`` is the CIM's
decision to follow a slower vehicle, once per decision; ``acc.engaged`` / ``acc.released`` are
the controller's ACC starting and stopping to cap the speed on whatever is on the path."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest

from ssti_plan.config import load_config
from ssti_plan.messages import Event
from ssti_plan.sim.expect import check_expectations
from ssti_plan.sim.scenario import Expectations, load_scenario
from ssti_plan.sim.simulator import RunResult, Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


def _run(name: str) -> RunResult:
    sc, base = load_scenario(SCENARIOS / f"{name}.yaml")
    cfg = load_config(None, dict(sc.config) or None).config
    return Simulation(sc, cfg, base).run()


@pytest.fixture(scope="module")
def follow_lead() -> RunResult:
    return _run("follow_lead")


def _kinds(res: RunResult, kind: str) -> list[Event]:
    return [e for e in res.events if e.kind == kind]


def test_the_cim_decides_to_follow_once(follow_lead: RunResult) -> None:
    res = follow_lead
    assert res.completed and res.expectations_met, res.expectation_failures
    follows = _kinds(res, "follow")
    assert len(follows) == 1, [(e.t_s, e.detail) for e in follows]
    assert "follow it" in follows[0].detail and "no room to pass" in follows[0].detail


def test_the_acc_engages_with_its_gap(follow_lead: RunResult) -> None:
    res = follow_lead
    acc = [e for e in res.events if e.kind.startswith("acc.")]
    assert acc and acc[0].kind == "acc.engaged"
    assert acc[0].detail.startswith("gap ") and "lead " in acc[0].detail
    # engaged and released alternate, starting with engaged
    assert [e.kind for e in acc] == [("acc.engaged", "acc.released")[i % 2]
                                     for i in range(len(acc))]


def test_the_acc_brakes_for_a_barrier_without_a_follow_decision() -> None:
    """All lanes closed ahead: the ACC engages on the barrier (a stopped 'lead'), the CIM
    reports the blockage; it never decides to follow."""
    res = _run("block_closure_unreachable")
    engaged = _kinds(res, "acc.engaged")
    assert engaged
    lead_mps = float(engaged[0].detail.split("lead ")[1].split(" m/s")[0])
    assert lead_mps < 0.5  # a barrier, tracked
    assert _kinds(res, "blocked")
    assert not _kinds(res, "follow")


def _result(*events: Event) -> SimpleNamespace:
    return SimpleNamespace(completed=True, outcome="completed", events=list(events),
                           checkpoints_reached=[], collisions=0, road_violations=0)


def test_an_expected_follow_is_not_met_by_the_acc_alone() -> None:
    want = Expectations(events_in_order=("follow",))
    fails = check_expectations(want, _result(Event(0.1, "acc.engaged", "4.1", "gap 9.0 m")))
    assert len(fails) == 1 and "'follow' missing" in fails[0]
    assert "the ACC engaged at t=0.1 s" in fails[0]
    ok = _result(Event(0.1, "acc.engaged", "4.1"), Event(1.0, "follow", "4.1"))
    assert check_expectations(want, ok) == []
    assert check_expectations(Expectations(events_in_order=("acc.engaged",)), ok) == []
