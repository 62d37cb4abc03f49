"""RNDF/MDF maps of the DARPA Urban Challenge: parsing, typed immutable model, local metric
geometry, writer. Imports only numpy, shapely, pyproj and the standard library.

>>> import rndf
>>> net = rndf.load_builtin("darpa_sample")
>>> net.waypoint(rndf.WaypointId.parse("1.1.1")).lat_deg
38.875413
"""

from rndf.builtin import builtin_names, load_builtin
from rndf.errors import ParseError, ParseWarning
from rndf.frame import LocalFrame
from rndf.geometry import (
    LaneGeometry,
    LaneNeighbors,
    NetworkGeometry,
    PolylineProjection,
    network_geometry,
    project_to_polyline,
)
from rndf.ids import CheckpointId, LaneId, PerimeterPointId, SegmentId, SpotId, WaypointId, ZoneId
from rndf.mission import MissionCheck, check_mission
from rndf.model import (
    BOUNDARY_TYPES,
    FEET_TO_M,
    MPH_TO_MPS,
    Checkpoint,
    Exit,
    Extension,
    Lane,
    Mission,
    NetworkCounts,
    Perimeter,
    RoadNetwork,
    Segment,
    SpeedLimit,
    Spot,
    Waypoint,
    Zone,
)
from rndf.parser import load, parse, parse_mdf, parse_rndf
from rndf.writer import write_mdf, write_rndf

__all__ = [
    "BOUNDARY_TYPES",
    "FEET_TO_M",
    "MPH_TO_MPS",
    "Checkpoint",
    "CheckpointId",
    "Exit",
    "Extension",
    "Lane",
    "LaneGeometry",
    "LaneId",
    "LaneNeighbors",
    "LocalFrame",
    "Mission",
    "MissionCheck",
    "NetworkCounts",
    "NetworkGeometry",
    "ParseError",
    "ParseWarning",
    "Perimeter",
    "PerimeterPointId",
    "PolylineProjection",
    "RoadNetwork",
    "Segment",
    "SegmentId",
    "SpeedLimit",
    "Spot",
    "SpotId",
    "Waypoint",
    "WaypointId",
    "Zone",
    "ZoneId",
    "builtin_names",
    "check_mission",
    "load",
    "load_builtin",
    "network_geometry",
    "parse",
    "parse_mdf",
    "parse_rndf",
    "project_to_polyline",
    "write_mdf",
    "write_rndf",
]
