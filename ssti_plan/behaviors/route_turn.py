"""Route U-turns the car cannot drive as one curve (issue 15.2).

A turn back through a zone (the route leaves a lane for a zone and comes out on an opposing
lane of the same road: the drive plan marks it ``zone_u_turn`` when its path leaves the
ground) is handled the same way: a turnaround on the road before the zone.

An RNDF exit from a lane into the opposing lane of its own segment (a dead end's U-turn,
``EdgeKind.U_TURN``) is planned by the drive plan as one curve between the two lane ends.
Where the road is narrower than twice the minimum turning radius that curve is tighter than
the car can steer (Stanford 5.1.3 -> 5.2.2 and 6.1.3 -> 6.2.2, UT Austin 4.2.9 -> 4.1.1 and
6.1.19 -> 6.2.1: 3 to 5.5 times the car's curvature limit), and the car left the road on it
in every run.

Such a U-turn becomes a turnaround: the plan is cut before it, the car stops with its front
bumper ``stop_short_m`` before the exit's first waypoint (the end of the lane), and the
Navigator plans the multi-point turn there with the same planner, region and turn-area
checks as the turnaround of a blockage; the rest of the mission is planned from the lane
the car turned into. Before turning it waits for a mover closing in (``closing_mover``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssti_plan.drive_plan import DrivePlan, DriveRun, Mark
from ssti_plan.messages import EgoState, Gear

#: a route U-turn waits for a mover that comes within CLOSING_WITHIN_M [m] of the car within
#: CLOSING_HORIZON_S [s] at constant velocity
CLOSING_HORIZON_S = 15.0
CLOSING_WITHIN_M = 7.0
#: ... and for a mover in no lane (a zone, an intersection) within this of the car [m]
UNLANED_NEAR_M = 40.0

#: a U-turn curve is driven as planned up to this multiple of the car's curvature limit
#: (the drive plan's smoothing leaves a few per cent on curves the car can drive)
TIGHT_RATIO = 1.1
#: the cut plan ends with the front bumper this far before the exit's first waypoint [m]
#: (less than the half metre from which a checkpoint there counts)
STOP_SHORT_M = 0.3
#: the shortest cut run [m] (the car already stands at the turn: it holds there)
MIN_RUN_M = 0.2


@dataclass(frozen=True)
class RouteTurn:
    """A route U-turn to make as a turnaround: the exit (``label``, "a.b.c->d.e.f"), the
    lane it leaves and the lane it enters (RNDF lane ids as strings "a.b"), and why it is
    not driven as planned."""

    label: str
    from_lane: str
    to_lane: str
    why: str


def tight_u_turn(plan: DrivePlan, min_turn_radius_m: float, ratio: float = TIGHT_RATIO
                 ) -> tuple[int, Mark, str] | None:
    """The first forward run's U-turn that cannot be driven as planned, with why: a
    ``u_turn`` mark whose curve needs more than ``ratio`` times the car's curvature limit,
    or a ``zone_u_turn`` (a turn back through a zone whose path leaves the ground: the drive
    plan marks it); (run index, mark, why); None when every U-turn of the plan can be
    driven as planned."""
    for i, run in enumerate(plan.runs):
        if run.gear is not Gear.DRIVE:
            continue
        for m in run.marks:
            if m.kind == "zone_u_turn":
                return i, m, (f"its path through the zone leaves the road "
                              f"({m.value or 0.0:.1f} m2 swept outside)")
            if m.kind != "u_turn":
                continue
            s = np.asarray(run.path.s_m)
            lo, hi = m.s_m, m.end_s_m if m.end_s_m is not None else m.s_m
            sel = (s >= lo - 1e-6) & (s <= hi + 1e-6)
            if not sel.any():
                continue
            r = float(np.abs(np.asarray(run.path.kappa_1pm)[sel]).max()) * min_turn_radius_m
            if r > ratio:
                return i, m, f"it needs {r:.1f} x the car's curvature limit"
    return None


#: marks the front bumper reaches (Basic Mobility measures these from it, a checkpoint from
#: half a metre before it)
FRONT_MARKS = ("checkpoint", "stop_sign", "spot")


def truncate_run(run: DriveRun, s_end_m: float, front_m: float = 0.0) -> DriveRun:
    """``run`` up to station ``s_end_m`` of the rear axle (at least ``MIN_RUN_M``): the
    marks that begin before it (a spanning mark's end clipped), a checkpoint or stop line
    within reach of the front bumper there (``front_m`` ahead, and the half metre from which
    a checkpoint counts), its nodes and lanes there."""
    s_end = float(min(max(s_end_m, MIN_RUN_M), run.path.length_m))
    path = run.path.slice(0.0, s_end)
    v_cap = np.interp(path.s_m, run.path.s_m, run.v_cap_mps)
    reach = s_end + front_m + 0.5

    def kept(m: Mark) -> bool:
        return m.s_m <= (reach if m.kind in FRONT_MARKS else s_end) + 1e-6

    marks = tuple(Mark(m.s_m, m.kind, m.label,
                       None if m.end_s_m is None else min(m.end_s_m, s_end), m.side, m.value)
                  for m in run.marks if kept(m))
    nodes = tuple((w, s) for w, s in run.nodes if s <= s_end + 1e-6)
    lanes = tuple((s0, min(s1, s_end), ln) for s0, s1, ln in run.lanes if s0 <= s_end + 1e-6)
    return DriveRun(path, run.gear, v_cap, marks, nodes, lanes, room_after_m=0.0)


def cut_before_u_turn(plan: DrivePlan, min_turn_radius_m: float, front_m: float,
                      stop_short_m: float = STOP_SHORT_M, ratio: float = TIGHT_RATIO
                      ) -> tuple[DrivePlan, RouteTurn] | None:
    """The plan up to its first U-turn the car cannot drive (``tight_u_turn``), ending with
    the front bumper ``stop_short_m`` before the exit's first waypoint, and the U-turn; None
    when the plan has none."""
    hit = tight_u_turn(plan, min_turn_radius_m, ratio)
    if hit is None:
        return None
    i, m, why = hit
    run = plan.runs[i]
    cut = truncate_run(run, m.s_m - front_m - stop_short_m, front_m)
    a, _, b = m.label.partition("->")
    turn = RouteTurn(m.label, a.rsplit(".", 1)[0], b.rsplit(".", 1)[0], why)
    return DrivePlan(plan.runs[:i] + (cut,), plan.route), turn


def closing_mover(tracks: Sequence[Any], ego: EgoState, static_mps: float,
                   horizon_s: float = CLOSING_HORIZON_S, within_m: float = CLOSING_WITHIN_M,
                   in_lane: Any = None, unlaned_m: float = UNLANED_NEAR_M
                   ) -> tuple[str, float, float] | None:
    """A moving track (faster than ``static_mps``, classified moving) that comes within
    ``within_m`` of the car within ``horizon_s`` at constant velocity, wherever it drives,
    or that moves in no lane (``in_lane(x, y)`` False: a zone, an intersection, where
    neither the MLR nor a straight line tells where it goes) within ``unlaned_m``: (id,
    closest distance [m], when [s]); the soonest. UT Austin: a slow car looping in zone 7
    came out of it into the route U-turn's moves and drove into the car (seed 2116)."""
    best: tuple[str, float, float] | None = None
    for tr in tracks:
        vx, vy = float(getattr(tr, "vx_mps", 0.0)), float(getattr(tr, "vy_mps", 0.0))
        v2 = vx * vx + vy * vy
        if not getattr(tr, "is_moving", True) or v2 < static_mps * static_mps:
            continue
        rx, ry = ego.x_m - tr.x_m, ego.y_m - tr.y_m
        if in_lane is not None and math.hypot(rx, ry) < unlaned_m \
                and not in_lane(tr.x_m, tr.y_m):
            best = (str(tr.id), math.hypot(rx, ry), 0.0)
            continue
        t = min(max((rx * vx + ry * vy) / v2, 0.0), horizon_s)
        d = math.hypot(rx - vx * t, ry - vy * t)
        if d < within_m and (best is None or t < best[2]):
            best = (str(tr.id), d, t)
    return best
