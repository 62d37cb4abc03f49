"""Perception: a simulated scanning LIDAR, scan segmentation, oriented box fits, multi-object
tracking with a constant-velocity Kalman filter, and fusion of the tracked objects with the a
priori lane map (which lane, how far along it, how fast along it).

Pipeline per frame: ``LidarModel.scan`` -> ``segment`` -> ``fit_boxes`` -> ``Tracker.update``
-> ``LaneMap.world_view``. See docs/perception.md.
"""

from ssti_plan.perception.boxfit import BoxFitConfig, extend_box_center, fit_box, fit_boxes
from ssti_plan.perception.clustering import SegmenterConfig, segment
from ssti_plan.perception.fusion import (
    EgoState,
    LaneContext,
    LaneMap,
    LaneObject,
    LanePlacement,
    ObjectOnMap,
    PathObject,
    WorldView,
)
from ssti_plan.perception.lanes import LaneShape, lane_from_centerline
from ssti_plan.perception.lidar import LidarModel
from ssti_plan.perception.map_adapter import (
    MapLanes,
    lane_map_from_network,
    lane_shapes_from_network,
)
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
)

__all__ = [
    "BoxFit",
    "BoxFitConfig",
    "Cluster",
    "EgoState",
    "LaneContext",
    "LaneMap",
    "LaneObject",
    "LanePlacement",
    "LaneShape",
    "LidarModel",
    "MapLanes",
    "ObjectOnMap",
    "PathObject",
    "WorldView",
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
    "lane_from_centerline",
    "lane_map_from_network",
    "lane_shapes_from_network",
    "segment",
]
