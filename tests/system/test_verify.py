"""The CIM's plan verification (ssti_plan/verify.py): each check rejects what it must and
passes what it must (every check shown failing on a run built to violate it)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ssti_plan.behaviors.runs import make_run
from ssti_plan.collision import VehicleDims
from ssti_plan.messages import Gear
from ssti_plan.path import ReferencePath
from ssti_plan.verify import PlanVerifier

DIMS = VehicleDims(4.8, 1.9, 1.0)
R = 6.0


def verifier() -> PlanVerifier:
    return PlanVerifier(DIMS, R, max_speed_mps=20.0, max_reverse_speed_mps=2.5)


def straight(length: float = 40.0, gear: Gear = Gear.DRIVE, cap: float = 10.0):
    sign = 1.0 if gear is Gear.DRIVE else -1.0
    path = ReferencePath.from_points(np.array([[0.0, 0.0], [sign * length, 0.0]]), ds_m=0.5)
    return make_run(path, gear, cap, 2.0)


def arc(radius: float, angle: float = math.pi / 2):
    th = np.linspace(0.0, angle, 200)
    pts = np.column_stack([radius * np.sin(th), radius * (1 - np.cos(th))])
    return make_run(ReferencePath.from_points(pts, ds_m=0.25), Gear.DRIVE, 3.0, 2.0)


def box(oid: str, x: float, y: float, moving: bool = False, length=1.0, width=1.0):
    return SimpleNamespace(id=oid, x_m=x, y_m=y, yaw_rad=0.0, length_m=length, width_m=width,
                           vx_mps=2.0 if moving else 0.0, vy_mps=0.0, is_moving=moving)


def test_curvature_beyond_the_turn_radius_is_rejected() -> None:
    v = verifier()
    assert v.check([arc(1.2 * R)]).ok
    bad = v.check([arc(0.8 * R)])
    assert not bad.ok and "curvature 1.2" in bad.reasons[0]
    assert v.log.rejected == 1 and v.log.released == 1


def test_speed_caps_beyond_the_vehicle_are_rejected() -> None:
    v = verifier()
    assert v.check([straight(cap=20.0), straight(10.0, Gear.REVERSE, cap=2.5)]).ok
    assert not v.check([straight(cap=25.0)]).ok
    bad = v.check([straight(10.0, Gear.REVERSE, cap=4.0)])
    assert not bad.ok and "reverse" in bad.reasons[0]


def test_a_run_through_a_static_obstacle_is_rejected_a_close_one_warned() -> None:
    v = verifier()
    hit = v.check([straight()], [box("cone", 20.0, 0.5)])
    assert not hit.ok and "hits cone" in hit.reasons[0]
    # 0.95 m half width + 0.5 m half box: 1.6 m off the path leaves 0.15 m: a warning only
    close = v.check([straight()], [box("cone", 20.0, 1.6)])
    assert close.ok and close.warnings and close.min_clearance_m == pytest.approx(0.15, abs=0.02)
    far = v.check([straight()], [box("cone", 20.0, 4.0)])
    assert far.ok and not far.warnings
    # movers are not static obstacles (their check needs the timed profile)
    assert v.check([straight()], [box("car", 20.0, 0.0, moving=True)]).ok


def test_reverse_runs_sweep_behind_and_a_touching_start_is_left_out() -> None:
    v = verifier()
    # reversing 10 m towards -x: a post 6 m behind the axle (5 m behind the bumper) is hit
    assert not v.check([straight(10.0, Gear.REVERSE, cap=2.0)], [box("post", -6.0, 0.0)]).ok
    # the same post ahead of the car is not on a reverse run's sweep
    assert v.check([straight(10.0, Gear.REVERSE, cap=2.0)], [box("post", 6.0, 0.0)]).ok
    # an obstacle the car touches where the run starts (after a contact) is left out
    assert v.check([straight(10.0, Gear.REVERSE, cap=2.0)], [box("touch", 4.0, 0.0)]).ok


def test_a_run_leaving_the_road_polygon_is_rejected() -> None:
    import shapely

    v = verifier()
    road = shapely.box(-5.0, -2.0, 50.0, 2.0)  # a 4 m wide strip along the run
    assert v.check([straight()], region=road).ok
    narrow = shapely.box(-5.0, -0.5, 50.0, 2.0)  # the car's right side 0.45 m outside
    bad = v.check([straight()], region=narrow)
    assert not bad.ok and "leaves the road" in bad.reasons[0]
    slight = shapely.box(-5.0, -0.87, 50.0, 2.0)  # 8 cm outside along the car: a warning
    assert v.check([straight()], region=slight).warnings


def _crosser(oid: str, x: float, y0: float, vy: float):
    """A car crossing the run's line x at ``vy`` m/s from y0 (heading along y)."""
    return SimpleNamespace(id=oid, x_m=x, y_m=y0, yaw_rad=math.pi / 2, length_m=4.5,
                           width_m=1.8, vx_mps=0.0, vy_mps=vy, is_moving=True)


def test_a_mover_meeting_the_first_run_on_its_timing_is_counted_but_not_rejected() -> None:
    # the car at 10 m/s reaches x = 30 m in about 2.5 s; a car 20 m to the side crossing at
    # 8 m/s reaches the line then: a conflict. The same car 60 m to the side does not.
    v = verifier()
    run = straight(60.0, cap=10.0)
    verdict = v.check([run], [_crosser("x", 32.0, -20.0, 8.0)], v0_mps=10.0, t0_s=5.0)
    assert verdict.ok and any("meets mover x" in w for w in verdict.warnings)
    assert v.log.mover_conflicts == 1 and "t+" in v.log.conflicts[0]
    far = v.check([run], [_crosser("y", 32.0, -60.0, 8.0)], v0_mps=10.0, t0_s=5.0)
    assert far.ok and not far.warnings and v.log.mover_conflicts == 1


def test_the_mover_check_skips_statics_reverse_runs_and_calls_without_a_speed() -> None:
    v = verifier()
    crossing = _crosser("x", 32.0, -20.0, 8.0)
    parked = box("p", 30.0, 3.0)  # static and clear of the run
    assert not v.check([straight(60.0)], [parked], v0_mps=10.0).warnings
    assert not v.check([straight(60.0)], [crossing]).warnings  # no speed: no timing
    assert not v.check([straight(20.0, Gear.REVERSE, cap=2.0)], [crossing],
                       v0_mps=1.0).warnings
    assert v.log.mover_conflicts == 0
