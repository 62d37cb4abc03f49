"""Perception: a simulated scanning LIDAR, scan segmentation, oriented box fits and
multi-object tracking with a constant-velocity Kalman filter.

Pipeline per frame: ``LidarModel.scan`` -> ``segment`` -> ``fit_boxes`` -> ``Tracker.update``;
the tracked objects are then placed on the Multi-Lane Route's lanes by
``ssti_plan.cim.observe`` (which lane, how far along it, how fast along it). See
docs/perception.md.
"""

from ssti_plan.perception.boxfit import BoxFitConfig, extend_box_center, fit_box, fit_boxes
from ssti_plan.perception.clustering import SegmenterConfig, segment
from ssti_plan.perception.lidar import LidarModel
from ssti_plan.perception.tracking import Tracker, TrackerConfig
from ssti_plan.perception.types import (
    BoxFit,
    BoxLike,
    Cluster,
    Obstacle,
    ObstacleBox,
    ObstaclePolygon,
    Pose2D,
    Scan,
    TrackedObject,
    box_corners_xy,
)

__all__ = [
    "BoxFit",
    "BoxFitConfig",
    "BoxLike",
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
]
