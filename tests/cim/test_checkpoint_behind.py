"""A mission checkpoint on the opposing lane between the car and the blockage (campaign seed
3146, NQE): the car came down 1.2 to a closure at the corner 1.2.2 / 1.1.4; the checkpoint 1.1.5
lies on the opposing lane 18 m before it. The CIM backed up 11.3 m "to see all lanes and gain
room", which carried the car past 1.1.5; turned around beyond it, no route led back to it but
through the closure, and the mission ended "unreachable" although turning where the car stood
reaches it. Now the back-up and the turnaround's room behind the car stop short of such a
checkpoint (``CimWorld.room_behind_m``): the car turns in the room there is (as many moves as
it needs) and drives on to the checkpoint."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ssti_plan.cim import CimEgo, CimParams, CimState, CimWorld, SeenObject, decide
from ssti_plan.cim.lanes import CHECKPOINT_ROOM_MARGIN_M, checkpoint_room_behind_m
from ssti_plan.config import load_config
from ssti_plan.messages import BehaviorKind
from ssti_plan.sim.scenario import parse_scenario
from ssti_plan.sim.simulator import Simulation
from tests.cim.conftest import LANE_W

P = CimParams()


def _box(id_: str, lane: int, s_back: float) -> SeenObject:
    return SeenObject(id_, lane, s_back, s_back + 1.0, 0.0, False)


@pytest.mark.parametrize("x_m,room", [
    (40.0, 50.0 - 40.0 - P.rear_m - CHECKPOINT_ROOM_MARGIN_M),   # behind, on the opposing lane
    (49.5, 0.0),                                                  # beside the rear bumper
    (70.0, math.inf),                                             # ahead: not behind the car
])
def test_the_room_behind_ends_short_of_a_checkpoint_on_the_opposing_lane(road, x_m: float,
                                                                       room: float) -> None:
    mlr = road(1, n_opp=1)
    got = checkpoint_room_behind_m(mlr, CimEgo(0, 50.0, 0.0), (x_m, LANE_W), P.rear_m)
    assert got == pytest.approx(room)


def test_a_checkpoint_on_the_cars_own_lane_or_off_the_road_sets_no_bound(road) -> None:
    mlr = road(1, n_opp=1)
    assert checkpoint_room_behind_m(mlr, CimEgo(0, 50.0, 0.0), (40.0, 0.0), P.rear_m) \
        == math.inf
    assert checkpoint_room_behind_m(mlr, CimEgo(0, 50.0, 0.0), (40.0, 30.0), P.rear_m) \
        == math.inf


@pytest.mark.parametrize("room", [math.inf, 8.0, 3.0])
def test_the_back_up_and_the_turnaround_keep_to_the_room_behind(road, room: float) -> None:
    """Both lanes blocked 15 m ahead, the opposing lane clear: with room behind the car backs
    up first; with the room bounded by a checkpoint it backs up no further than that, or not
    at all, and the turnaround's room behind is no more than that (less its margin)."""
    objs = CimWorld((_box("b0", 0, 15.0), _box("b1", 1, 15.0)), 10.0, room_behind_m=room)
    d = decide(road(1, n_opp=1), CimEgo(0, 60.0, 0.0), objs, CimState())
    if d.kind is BehaviorKind.BACK_UP:
        assert d.backup is not None
        assert d.backup.distance_m <= room - P.backup_clear_m + 1e-9
        assert d.backup.distance_m >= P.backup_distance_m - 1e-9
    else:
        assert room - P.backup_clear_m < P.backup_distance_m
        assert d.kind in (BehaviorKind.K_TURN, BehaviorKind.U_TURN), d.reason
        assert d.turnaround is not None
        assert d.turnaround.space_behind_m <= room + P.rear_m - P.turn_margin_m + 1e-9
    if room == math.inf:
        assert d.kind is BehaviorKind.BACK_UP


SCENARIO = """\
name: checkpoint-before-a-corner-closure
map: {map}
mission: [1]
start: {{waypoint: 41.2.5}}
end: {{time_limit_s: 300.0}}
seed: {seed}
traffic:
  - {{kind: static, id: closure_1.1, x_m: {x1}, y_m: {y1}, yaw_rad: 1.08874, length_m: 1.0,
     width_m: 3.958}}
  - {{kind: static, id: closure_1.2, x_m: {x2}, y_m: {y2}, yaw_rad: -1.95104, length_m: 1.0,
     width_m: 3.958}}
"""


@pytest.mark.parametrize("seed,shift_m", [(3146, 0.0), (1, 1.2), (2, -0.8)])
def test_the_checkpoint_before_the_closure_is_reached_by_turning_there(
        shared_rndf_dir: Path, seed: int, shift_m: float) -> None:
    """Campaign seed 3146's closure at NQE's corner 1.2.2 / 1.1.4, moved along the road
    (north, +y) by ``shift_m``."""
    nqe = shared_rndf_dir / "darpa_nqe_rndf.rndf"
    sc = parse_scenario(SCENARIO.format(map=nqe, seed=seed, x1=-282.674,
                                        y1=780.623 + shift_m, x2=-285.993,
                                        y2=781.965 + shift_m))
    res = Simulation(sc, load_config().config).run()
    kinds = [e.kind for e in res.events]
    assert res.completed and res.checkpoints_reached == ["1"], res.events
    assert res.collisions == 0 and res.road_violations == 0, res.events
    assert "k_turn" in kinds or "u_turn" in kinds, kinds
