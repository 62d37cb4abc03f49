"""A CommonRoad scenario that is not one of the project's files, built with commonroad-io from
a seed: a road of 2 or 3 same-direction lanes, straight or curved either way, each lane two
lanelets long (successors), dashed markings between the lanes (lane changes allowed) and solid
ones at the edges; a planning problem (the car at rest-to-cruise speed near the start of its
lane, a goal rectangle across the road near the end); a 50 km/h speed limit; a parked car in the car's lane and a car
with a recorded trajectory in the lane to its left (non-reactive, as in recorded data).

Nothing here is tuned to the planner: the layout is drawn from the seed and the test reports
what happens (docs/interop.md, "A scenario from elsewhere")."""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

LANE_WIDTH_M = 3.5
ROAD_LENGTH_M = 260.0
STEP_M = 2.0
DT_S = 0.1
EGO_START_S_M = 12.0
EGO_SPEED_MPS = 8.0
GOAL_S_M = 225.0
TIME_LIMIT_S = 60.0
SPEED_LIMIT_MPS = 13.89
"""50 km/h, a MAX_SPEED sign on every lanelet."""
SIGN_ID = 900


@dataclass(frozen=True)
class Layout:
    """What a seed chose: lanes, the car's lane (0 = rightmost), the reference line's
    curvature [1/m] (0: straight; > 0 turns left), the parked car's station [m], the moving
    car's start station [m] and speed [m/s]."""

    seed: int
    lanes: int
    ego_lane: int
    curvature_pm: float
    parked_s_m: float
    mover_s_m: float
    mover_speed_mps: float

    def describe(self) -> str:
        bend = ("straight" if self.curvature_pm == 0 else
                f"curved R {1 / abs(self.curvature_pm):.0f} m "
                f"{'left' if self.curvature_pm > 0 else 'right'}")
        return (f"seed {self.seed}: {self.lanes} lanes, {bend}, car in lane {self.ego_lane}, "
                f"parked car at {self.parked_s_m:.0f} m, mover from {self.mover_s_m:.0f} m at "
                f"{self.mover_speed_mps:.1f} m/s")


def layout(seed: int) -> Layout:
    """The layout of ``seed``: lane count and bend cycle with the seed (2 / 3 lanes; straight,
    left, right), the positions and speeds are drawn."""
    rng = np.random.default_rng(1800 + seed)
    lanes = 2 + seed % 2
    radius = float(rng.uniform(120.0, 300.0))
    curvature = (0.0, 1.0 / radius, -1.0 / radius)[seed % 3]
    return Layout(seed=seed, lanes=lanes, ego_lane=int(rng.integers(0, lanes - 1)),
                  curvature_pm=curvature, parked_s_m=float(rng.uniform(70.0, 130.0)),
                  mover_s_m=float(rng.uniform(EGO_START_S_M - 10.0, EGO_START_S_M + 40.0)),
                  mover_speed_mps=float(rng.uniform(6.0, 11.0)))


def reference(s_m: np.ndarray | float, curvature_pm: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, heading) of the road's reference line (the right edge) at stations ``s_m``."""
    s = np.asarray(s_m, dtype=float)
    if curvature_pm == 0.0:
        return s, np.zeros_like(s), np.zeros_like(s)
    th = s * curvature_pm
    return np.sin(th) / curvature_pm, (1.0 - np.cos(th)) / curvature_pm, th


def offset_line(s_m: np.ndarray | float, d_m: float, curvature_pm: float) -> np.ndarray:
    """Points (N, 2) at lateral offset ``d_m`` (left positive) of the reference line."""
    x, y, th = reference(s_m, curvature_pm)
    return np.column_stack([x - d_m * np.sin(th), y + d_m * np.cos(th)])


def lane_centre_d(lane: int) -> float:
    return (lane + 0.5) * LANE_WIDTH_M


def heading_at(s_m: float, curvature_pm: float) -> float:
    return float(s_m * curvature_pm)


def build(lay: Layout) -> tuple[object, object]:
    """(commonroad-io scenario, planning-problem set) of a layout."""
    from commonroad.common.util import Interval
    from commonroad.geometry.shape import Rectangle
    from commonroad.planning.goal import GoalRegion
    from commonroad.planning.planning_problem import PlanningProblem, PlanningProblemSet
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.lanelet import Lanelet, LaneletNetwork, LaneletType, LineMarking
    from commonroad.scenario.obstacle import DynamicObstacle, ObstacleType, StaticObstacle
    from commonroad.scenario.scenario import Scenario, ScenarioID
    from commonroad.scenario.state import CustomState, InitialState
    from commonroad.scenario.traffic_sign import (
        TrafficSign,
        TrafficSignElement,
        TrafficSignIDZamunda,
    )
    from commonroad.scenario.trajectory import Trajectory

    k = lay.curvature_pm
    half = ROAD_LENGTH_M / 2.0
    parts = (np.arange(0.0, half + 1e-9, STEP_M), np.arange(half, ROAD_LENGTH_M + 1e-9, STEP_M))
    lanelets = []

    def lid(lane: int, part: int) -> int:
        return 100 * (lane + 1) + part + 1

    for lane in range(lay.lanes):
        for part, s in enumerate(parts):
            kw: dict[str, object] = {}
            if lane + 1 < lay.lanes:
                kw.update(adjacent_left=lid(lane + 1, part), adjacent_left_same_direction=True)
            if lane > 0:
                kw.update(adjacent_right=lid(lane - 1, part), adjacent_right_same_direction=True)
            lanelets.append(Lanelet(
                offset_line(s, (lane + 1) * LANE_WIDTH_M, k),
                offset_line(s, lane_centre_d(lane), k),
                offset_line(s, lane * LANE_WIDTH_M, k), lid(lane, part),
                predecessor=[lid(lane, 0)] if part == 1 else [],
                successor=[lid(lane, 1)] if part == 0 else [],
                line_marking_left_vertices=(LineMarking.DASHED if lane + 1 < lay.lanes
                                            else LineMarking.SOLID),
                line_marking_right_vertices=LineMarking.DASHED if lane > 0 else LineMarking.SOLID,
                lanelet_type={LaneletType.URBAN}, **kw))
    cr = Scenario(DT_S, scenario_id=ScenarioID(country_id="ZAM", map_name="Ssti18",
                                               map_id=lay.seed + 1))
    network = LaneletNetwork.create_from_lanelet_list(lanelets)
    # an urban speed limit on every lanelet (without one the planner drives at 10 mph)
    sign = TrafficSign(SIGN_ID, [TrafficSignElement(TrafficSignIDZamunda.MAX_SPEED,
                                                    [str(SPEED_LIMIT_MPS)])],
                       {ll.lanelet_id for ll in lanelets}, offset_line(0.0, -1.0, k)[0])
    network.add_traffic_sign(sign, {ll.lanelet_id for ll in lanelets})
    cr.add_objects(network)
    # the planning problem: the car's centre in its lane, a goal across the road
    d_ego = lane_centre_d(lay.ego_lane)
    p0 = offset_line(EGO_START_S_M, d_ego, k)[0]
    init = InitialState(time_step=0, position=p0, orientation=heading_at(EGO_START_S_M, k),
                        velocity=EGO_SPEED_MPS, acceleration=0.0, yaw_rate=0.0, slip_angle=0.0)
    g = offset_line(GOAL_S_M, lay.lanes * LANE_WIDTH_M / 2.0, k)[0]
    goal_box = Rectangle(10.0, lay.lanes * LANE_WIDTH_M, center=g,
                         orientation=heading_at(GOAL_S_M, k))
    steps = int(round(TIME_LIMIT_S / DT_S))
    goal = GoalRegion([CustomState(time_step=Interval(0, steps), position=goal_box)])
    problems = PlanningProblemSet([PlanningProblem(1, init, goal)])
    # a parked car in the car's lane
    car = Rectangle(4.5, 1.8)
    pp = offset_line(lay.parked_s_m, d_ego, k)[0]
    cr.add_objects(StaticObstacle(
        cr.generate_object_id(), ObstacleType.PARKED_VEHICLE, car,
        InitialState(time_step=0, position=pp, orientation=heading_at(lay.parked_s_m, k),
                     velocity=0.0, acceleration=0.0, yaw_rate=0.0, slip_angle=0.0)))
    # a car driving its lane (left of the car's) at a constant speed, recorded every step
    d_mov = lane_centre_d(lay.ego_lane + 1)
    states = []
    for step in range(steps + 1):
        s = lay.mover_s_m + lay.mover_speed_mps * step * DT_S
        if s > ROAD_LENGTH_M - 3.0:
            break
        states.append((step, offset_line(s, d_mov, k)[0], heading_at(s, k)))
    (t0, q0, h0), rest = states[0], states[1:]
    traj = Trajectory(1, [CustomState(time_step=t, position=q, orientation=h,
                                      velocity=lay.mover_speed_mps) for t, q, h in rest])
    cr.add_objects(DynamicObstacle(
        cr.generate_object_id(), ObstacleType.CAR, car,
        InitialState(time_step=t0, position=q0, orientation=h0, velocity=lay.mover_speed_mps,
                     acceleration=0.0, yaw_rate=0.0, slip_angle=0.0),
        TrajectoryPrediction(traj, car)))
    return cr, problems


def write(lay: Layout, path: Path) -> Path:
    """The layout's scenario as a CommonRoad XML file at ``path``."""
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile

    cr, problems = build(lay)
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        CommonRoadFileWriter(cr, problems, author="tests/interop/external.py",
                             affiliation="ssti-plan tests", source=lay.describe(),
                             tags=set()).write_to_file(str(path), OverwriteExistingFile.ALWAYS)
    return path
