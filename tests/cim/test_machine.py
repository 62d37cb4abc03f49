"""The CIM's state machine table (ssti_plan.cim.machine): complete, drawn in docs/cim.md, and
enforced. The suite runs strict (tests/conftest.py), so every closed-loop test also checks
that the code makes no change of mode the table does not list."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path

import pytest

from ssti_plan.cim import CimParams, machine
from ssti_plan.cim.types import CimMode

DOCS = Path(__file__).resolve().parents[2] / "docs" / "cim.md"


def test_the_suite_runs_strict() -> None:
    assert machine.STRICT


def test_an_unlisted_change_of_mode_raises_in_strict_mode_only(monkeypatch) -> None:
    assert not machine.allowed(CimMode.REROUTE, CimMode.PASS)
    with pytest.raises(machine.IllegalTransition, match="reroute -> pass"):
        machine.check(CimMode.REROUTE, CimMode.PASS, "made up")
    machine.check(CimMode.ROUTE, CimMode.ROUTE)  # staying is always allowed
    machine.check(CimMode.PASS, CimMode.ABORT)
    monkeypatch.setattr(machine, "STRICT", False)
    machine.check(CimMode.REROUTE, CimMode.PASS)  # the field: never stopped by bookkeeping


def test_every_mode_is_reachable_from_route_and_has_a_way_out() -> None:
    edges = {(t.source, t.target) for t in machine.TRANSITIONS}
    seen, todo = {CimMode.ROUTE}, [CimMode.ROUTE]
    while todo:
        m = todo.pop()
        for s, t in edges:
            if s is m and t not in seen:
                seen.add(t)
                todo.append(t)
    assert seen == set(CimMode)
    for m in CimMode:
        if m is CimMode.REROUTE:
            continue  # left by the Navigator (the new route, or the mission's end)
        assert any(s is m and t is not m for s, t in edges), m
    assert any(t.source is CimMode.REROUTE and t.target is CimMode.ROUTE
               for t in machine.NAVIGATOR_RESETS)


def test_every_waiting_state_names_a_parameter_that_bounds_it() -> None:
    names = {f.name for f in fields(CimParams)} | {
        n for n in vars(CimParams) if n.endswith("_s")} | {"max_reroute_failures"}
    for state, (way_out, bound) in machine.WAITING.items():
        assert way_out, state
        params = re.findall(r"[a-z_]+_(?:s|failures)\b", bound)
        assert params and all(p in names for p in params), (state, bound)


def test_the_diagram_in_docs_is_the_table() -> None:
    text = DOCS.read_text()
    assert machine.mermaid() in text, "regenerate docs/cim.md's diagram from machine.mermaid()"
    for state in machine.WAITING:
        assert state in text
