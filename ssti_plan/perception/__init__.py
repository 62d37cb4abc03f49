"""Perception: a simulated scanning LIDAR, scan segmentation, oriented box fits, multi-object
tracking with a constant-velocity Kalman filter, and fusion of the tracked objects with the a
priori lane map (which lane, how far along it, how fast along it).

Pipeline per frame: ``LidarModel.scan`` -> ``segment`` -> ``fit_boxes`` -> ``Tracker.update``
-> ``LaneMap.world_view``. See docs/perception.md.
"""

from ssti_plan.perception.boxfit import BoxFitConfig, extend_box_center, fit_box, fit_boxes
from ssti_plan.perception.clustering import SegmenterConfig, segment
from ssti_plan.perception.lidar import LidarModel
from ssti_plan.perception.tracking import Tracker, TrackerConfig
from ssti_plan.perception.types import (
    BoxFit,
    Cluster,
    Obstacle,
    ObstacleBox,
    ObstaclePolygon,
    Pose2D,
    Scan,
    TrackedObject,
    box_corners_xy,
    wrap_angle_rad,
)

__all__ = [
    "BoxFit",
    "BoxFitConfig",
    "Cluster",
    "LidarModel",
    "Obstacle",
    "ObstacleBox",
    "ObstaclePolygon",
    "Pose2D",
    "Scan",
    "SegmenterConfig",
    "TrackedObject",
    "Tracker",
    "TrackerConfig",
    "box_corners_xy",
    "extend_box_center",
    "fit_box",
    "fit_boxes",
    "segment",
    "wrap_angle_rad",
]
