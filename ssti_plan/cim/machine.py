"""The CIM's state machine: its modes, the events that move it between them, and the way out
of every waiting state, in one table.

``decide`` (:mod:`ssti_plan.cim.decide`) is a pure function of the MLR, the world and the
current :class:`~ssti_plan.cim.types.CimState`; the state's ``mode`` is the machine's state.
:data:`TRANSITIONS` lists every change of mode one ``decide`` call may make (a mode staying
the same is always allowed: most ticks are that), and the Navigator's three resets
(:data:`NAVIGATOR_RESETS`: a new route adopted, a turnaround started for a route U-turn, a
reroute failure). :func:`check` compares a tick's change with the table; with
:data:`STRICT` set (the test suite sets it, see ``tests/conftest.py``, and so does
``SSTI_CIM_STRICT=1``) a change the table does not list raises :class:`IllegalTransition`, so
every closed-loop run of the suite checks the table against the code. Without it nothing is
raised: a run in the field is never stopped by its bookkeeping.

:data:`WAITING` names, for every state in which the car can stand still, what ends it and
which parameter bounds it: no wait lasts for ever (issue 15.3). :func:`mermaid` draws the
table (docs/cim.md holds its output; a test keeps them the same).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ssti_plan.cim.types import CimMode

M = CimMode

#: raise on a change of mode the table does not list (the test suite; ``SSTI_CIM_STRICT=1``)
STRICT = os.environ.get("SSTI_CIM_STRICT", "") not in ("", "0")


@dataclass(frozen=True)
class Transition:
    """One change of mode: from ``source`` to ``target`` when ``event`` happens (``where``:
    the function that makes it: a name alone for one of decide.py, else ``module.function``
    of its sibling module in ``ssti_plan.cim``)."""

    source: CimMode
    target: CimMode
    event: str
    where: str


class IllegalTransition(AssertionError):
    """A ``decide`` tick changed the mode in a way :data:`TRANSITIONS` does not list."""


def _t(source: CimMode, target: CimMode, event: str, where: str) -> Transition:
    return Transition(source, target, event, where)


# the general evaluation (decisions 1-4, 6 and the entry check) starts from ROUTE, FOLLOW and
# WAIT, and from every mode whose manoeuvre has just ended (the state is reset to ROUTE first)
_EVALUATED = (M.ROUTE, M.FOLLOW, M.WAIT, M.BACK_UP, M.RETURN, M.AVOID, M.PASS, M.ABORT)
_EVALUATION = (
    (M.ROUTE, "lane ahead clear / stop for a blockage / wait before an exit", "_evaluate"),
    (M.RETURN, "obstacle ahead and not in the exit lane: change toward it early", "_evaluate"),
    (M.AVOID, "stationary obstacle, a same-direction lane free with room (or the detour)",
     "_evaluate"),
    (M.PASS, "slower mover, room to pass and get back before the exit", "_evaluate"),
    (M.FOLLOW, "slower mover without room to pass, or waiting for a gap", "_evaluate"),
    (M.BACK_UP, "all lanes blocked, clear behind, not backed up yet", "blockage._blocked"),
    (M.WAIT, "all lanes blocked: the turn area is not clear yet", "blockage._blocked"),
    (M.TURNAROUND, "all lanes blocked, turn area clear: U-turn or K-turn",
     "blockage._blocked"),
    (M.REROUTE, "nowhere to turn / waited blocked_timeout_s / the road after the exit "
                "stayed blocked for entry_wait_s", "blockage._reroute_now"),
)

TRANSITIONS: tuple[Transition, ...] = (
    *(_t(s, t, e, w) for s in _EVALUATED for t, e, w in _EVALUATION if s is not t),
    # manoeuvres in progress
    _t(M.AVOID, M.REROUTE, "the detour has passed the obstacle: a new route from there",
       "avoid._avoiding"),
    _t(M.PASS, M.ABORT, "the mover sped up: no room to get back in front",
       "passing._passing"),
    _t(M.PASS, M.RETURN, "past the mover: change back", "passing._passing"),
    _t(M.ABORT, M.RETURN, "behind the mover again: change back", "passing._aborting"),
    _t(M.AVOID, M.RETURN, "past the obstacle: change back into the home lane",
       "avoid._avoiding"),
    _t(M.RETURN, M.ROUTE, "in the home lane / stood behind a stalled object mid-change",
       "decide"),
    _t(M.BACK_UP, M.ROUTE, "the back-up ended (done or maneuver_timeout_s)", "decide"),
    _t(M.TURNAROUND, M.REROUTE, "the turnaround ended (done or maneuver_timeout_s)",
       "turn.turnaround_progress"),
    # in a zone or an opposing lane only the route is followed
    *(_t(s, M.ROUTE, "the car is in a zone or an opposing lane", "decide")
      for s in (M.AVOID, M.PASS, M.ABORT, M.RETURN, M.FOLLOW, M.BACK_UP, M.WAIT)),
)

#: the Navigator's own resets of the CIM's state (not ``decide``'s): a new route or plan
#: adopted (a reroute, a replan from the pose, a turn given up), and a route U-turn begun
NAVIGATOR_RESETS: tuple[Transition, ...] = (
    *(_t(s, M.ROUTE, "a new route or plan adopted", "Navigator") for s in CimMode
      if s is not M.ROUTE),
    _t(M.ROUTE, M.TURNAROUND, "a route U-turn (an RNDF exit into the opposing lane) begins",
       "Navigator._start_route_turn"),
    _t(M.FOLLOW, M.TURNAROUND, "a route U-turn begins", "Navigator._start_route_turn"),
)

#: every state the car can stand still in, what ends it, and the parameter that bounds it
WAITING: dict[str, tuple[str, str]] = {
    "FOLLOW behind a stationary object": (
        "a lane with a gap, else decision 6 (back up / turn / reroute)",
        "blocked_timeout_s (and stopped_lead_timeout_s: the stalled lead is a blockage)"),
    "ROUTE, stopped before an exit": ("the road after it clears, else a reroute",
                                      "entry_wait_s"),
    "ROUTE, stopped for a blockage": ("back up, turn around or reroute (one lane and no "
                                      "opposing lane: once it has stood that long)",
                                      "stopped_lead_timeout_s"),
    "BACK_UP": ("the back-up's run ends, then the blockage is evaluated afresh",
                "maneuver_timeout_s"),
    "WAIT": ("the turn area clears: turn around; else a reroute", "blocked_timeout_s"),
    "TURNAROUND, holding at a cusp": ("the mover has passed or stopped; else go on",
                                      "turn_hold_timeout_s"),
    "TURNAROUND": ("the moves end, then a reroute", "maneuver_timeout_s"),
    "REROUTE": ("the Navigator adopts the new route, or ends the mission unreachable",
                "Navigator max_reroute_failures"),
}

_ALLOWED = frozenset((t.source, t.target) for t in TRANSITIONS + NAVIGATOR_RESETS)


def allowed(source: CimMode, target: CimMode) -> bool:
    """Whether one tick may change the mode from ``source`` to ``target``."""
    return source is target or (source, target) in _ALLOWED


def check(source: CimMode, target: CimMode, reason: str = "") -> None:
    """Raise :class:`IllegalTransition` (only with :data:`STRICT`) for a change of mode that
    is not in the table."""
    if STRICT and not allowed(source, target):
        raise IllegalTransition(f"CIM mode {source.value} -> {target.value} is not in "
                                f"ssti_plan.cim.machine.TRANSITIONS ({reason})")


def mermaid() -> str:
    """The table as a mermaid state diagram. The general evaluation is drawn once, as a
    choice (``evaluate``) that every mode it starts from enters, instead of its
    8 x 8 arrows; the other transitions are drawn one arrow per pair, events joined."""
    lines = ["stateDiagram-v2", "    state evaluate <<choice>>", "    [*] --> route"]
    for src in _EVALUATED:
        why = "every tick" if src in (M.ROUTE, M.FOLLOW, M.WAIT) else "its manoeuvre ended"
        lines.append(f"    {src.value} --> evaluate: {why}")
    for tgt, event, _ in _EVALUATION:
        lines.append(f"    evaluate --> {tgt.value}: {_short(event)}")
    events: dict[tuple[CimMode, CimMode], list[str]] = {}
    general = {(s, t) for s in _EVALUATED for t, _, _ in _EVALUATION}
    for t in TRANSITIONS:
        if t.where in ("_evaluate", "blockage._blocked", "blockage._reroute_now") \
                and (t.source, t.target) in general:
            continue
        if t.event.startswith("the car is in a zone"):
            continue
        events.setdefault((t.source, t.target), []).append(t.event)
    for (src, tgt), evs in events.items():
        lines.append(f"    {src.value} --> {tgt.value}: {_short('; '.join(dict.fromkeys(evs)))}")
    lines.append("    reroute --> [*]: new route adopted, or unreachable (Navigator)")
    return "\n".join(lines)


def _short(label: str, n: int = 64) -> str:
    label = label.replace(":", " -")
    return label if len(label) <= n else label[: n - 3] + "..."
