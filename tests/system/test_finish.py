"""Finish targets respect the road (issue 15.6): at a dead end the front bumper stops short
of the lane's end; behind a stop line at the final checkpoint it stops at the line; where the
road goes on, the finish is past the checkpoint as before. Run from three starts."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ssti_plan.config import load_config
from ssti_plan.drive_plan import DriveRun
from ssti_plan.nodes.basic_mobility import BasicMobility, MobilityParams
from ssti_plan.sim.scenario import load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"


@pytest.mark.parametrize("start", ["3.1.3", "3.1.1", "3.1.5"])
def test_the_last_checkpoint_at_a_dead_end_finishes_on_the_road(start: str) -> None:
    scenario, base = load_scenario(SCENARIOS / "finish_ucfe_dead_end.yaml")
    scenario = scenario.model_copy(
        update={"start": scenario.start.model_copy(update={"waypoint": start})})
    res = Simulation(scenario, load_config().config, base).run()
    assert res.completed and res.checkpoints_reached == ["75"]
    assert res.road_violations == 0 and res.collisions == 0
    assert res.plan.runs[-1].room_after_m < 1.0  # the plan knows the lane ends there


def test_room_after_the_end_is_known_to_the_plan() -> None:
    """A dead end has (almost) no room after the path; a lane going on through an exit has
    unbounded room; the finish target follows."""
    from ssti_plan.api import Planner

    p = Planner(map="ucfe")
    dead = p.route("4.1.2", start="3.1.3")
    assert dead.ok
    p.start_drive(dead.route)
    assert p._drive is not None
    assert p._drive.plan.runs[-1].room_after_m < 1.0
    p2 = Planner(map="ucfe")
    on = p2.route("3.1.5", start="3.1.1")
    assert on.ok
    p2.start_drive(on.route)
    assert p2._drive is not None
    assert p2._drive.plan.runs[-1].room_after_m > 1.0


def _target(run: DriveRun, front_m: float = 3.8) -> float:
    from ssti_plan.drive_plan import DrivePlan

    plan = DrivePlan((run,), None)  # type: ignore[arg-type]
    bm = BasicMobility(plan, front_m, MobilityParams())
    # the stop signs already served (the car stood at them): what is left is the finish
    bm._state.served_stops.update(k for k, m in enumerate(run.marks) if m.kind == "stop_sign")
    st = bm.stop_target(0.0)
    assert st is not None and st.kind == "finish"
    return st.s_m


def test_finish_target_caps() -> None:
    """The finish target: 1 m past the checkpoint where the road goes on, short of a dead
    end's end, and at the stop line where the final checkpoint has one."""
    import dataclasses

    import numpy as np

    from ssti_plan.drive_plan import Mark
    from ssti_plan.messages import Gear
    from ssti_plan.path import ReferencePath

    path = ReferencePath.through(np.array([[0.0, 0.0], [50.0, 0.0]]), ds_m=0.5)[0]
    end = path.length_m
    cp = Mark(end, "checkpoint", "1", None, None, None)
    run = DriveRun(path, Gear.DRIVE, np.full(len(path.s_m), 5.0), (cp,))
    front, p = 3.8, MobilityParams()
    assert math.isinf(run.room_after_m)
    # the road goes on: the front bumper 1 m past the checkpoint, as before
    assert _target(run, front) == pytest.approx(end - front + p.finish_past_m)
    dead = dataclasses.replace(run, room_after_m=0.0)
    assert _target(dead, front) == pytest.approx(end - front - p.end_margin_m)
    stop = Mark(end, "stop_sign", "1.1.2", None, None, None)
    at_stop = dataclasses.replace(run, marks=(cp, stop))
    assert _target(at_stop, front) == pytest.approx(end - front - p.end_margin_m)
