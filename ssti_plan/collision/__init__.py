"""Collision checking of trajectories: vehicle footprints swept along a trajectory against
static obstacles and time-indexed predicted moving obstacles, plus a road-edge check against the
drivable region.

One module per concept:

* ``model``: the vocabulary (``VehicleDims``, ``Trajectory``, ``PredictedObstacle``,
  ``Contact``, ``CollisionResult``);
* ``sweep``: the footprints swept over each interval as oriented boxes (why no contact between
  samples is missed), obstacle inflation;
* ``sat``: the numpy separating-axis prefilter (distance lower bounds for many pairs at once);
* ``fcl_checker``: ``CollisionChecker``, python-fcl narrowphase and distances;
* ``shapely_checker``: ``ShapelyCollisionChecker``, the same check with shapely (the benchmark's
  baseline and the tests' independent reference);
* ``road_edge``: ``RoadEdgeChecker``, the swept footprints inside the drivable region.
"""

from ssti_plan.collision.fcl_checker import CollisionChecker
from ssti_plan.collision.model import (
    CollisionResult,
    Contact,
    PredictedObstacle,
    Trajectory,
    VehicleDims,
)
from ssti_plan.collision.road_edge import RoadEdgeChecker, RoadEdgeResult
from ssti_plan.collision.shapely_checker import ShapelyCollisionChecker
from ssti_plan.collision.sweep import swept_boxes

__all__ = [
    "CollisionChecker",
    "CollisionResult",
    "Contact",
    "PredictedObstacle",
    "RoadEdgeChecker",
    "RoadEdgeResult",
    "ShapelyCollisionChecker",
    "Trajectory",
    "VehicleDims",
    "swept_boxes",
]
