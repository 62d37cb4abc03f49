"""Checking a run against a scenario's expectations."""

from __future__ import annotations

from ssti_plan.sim.result import RunResult
from ssti_plan.sim.scenario import Expectations


def check_expectations(expect: Expectations, result: RunResult) -> list[str]:
    """The expectations that do not hold, as readable sentences (empty: all met)."""
    fails: list[str] = []
    if expect.completed is not None and result.completed != expect.completed:
        fails.append(f"completed is {result.completed}, expected {expect.completed}")
    if expect.outcome is not None and result.outcome != expect.outcome:
        fails.append(f"outcome is {result.outcome}, expected {expect.outcome}")
    kinds = [e.kind for e in result.events]
    pos = 0
    for want in expect.events_in_order:
        try:
            pos = kinds.index(want, pos) + 1
        except ValueError:
            fails.append(f"event {want!r} missing (in order {list(expect.events_in_order)})"
                         + _follow_hint(want, result))
            break
    for absent in expect.events_absent:
        if absent in kinds:
            first = next(e for e in result.events if e.kind == absent)
            fails.append(f"event {absent!r} happened at t={first.t_s:.1f} s ({first.where})")
    if expect.min_checkpoints is not None and \
            len(result.checkpoints_reached) < expect.min_checkpoints:
        fails.append(f"{len(result.checkpoints_reached)} checkpoints reached, expected at "
                     f"least {expect.min_checkpoints}")
    if result.collisions > expect.max_collisions:
        fails.append(f"{result.collisions} collisions (at most {expect.max_collisions})")
    if result.road_violations > expect.max_road_violations:
        fails.append(f"{result.road_violations} road-edge violations "
                     f"(at most {expect.max_road_violations})")
    return fails


def _follow_hint(want: str, result: RunResult) -> str:
    """For a missing ``follow`` when the ACC engaged: the two are different events now."""
    acc = next((e for e in result.events if e.kind == "acc.engaged"), None)
    if want != "follow" or acc is None:
        return ""
    return (f"; the ACC engaged at t={acc.t_s:.1f} s, but 'follow' is the CIM's decision "
            "and 'acc.engaged' the controller's")
