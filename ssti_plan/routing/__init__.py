"""Route management: the lane graph, Dijkstra routing, rerouting and the RNDF Segments.

>>> import rndf
>>> from ssti_plan.routing import RoutePlanner
>>> planner = RoutePlanner(rndf.load_builtin("darpa_sample"), mission=rndf.load_builtin("darpa_sample_mdf"))
>>> route = planner.mission()
>>> len(route.legs)
17

See docs/routing.md for the graph, the cost model and the performance work.
"""

from ssti_plan.routing.contract import ENGINES, ContractedGraph, Engine, NodePath, contracted
from ssti_plan.routing.graph import (
    DEFAULT_PARAMS,
    LaneGraph,
    RoutingParams,
    build_lane_graph,
    lane_graph,
    speed_limits_mps,
)
from ssti_plan.routing.lanes import LanePolyline, LaneRelation, LaneTable, Projection
from ssti_plan.routing.locate import LaneLocation, LocateError, LocateParams, Locator
from ssti_plan.routing.planner import DEFAULT_ENGINE, RoutePlanner
from ssti_plan.routing.segments import RndfSegments, RouteRun, SegmentVisit
from ssti_plan.routing.turns import LaneChangeGeometry, dubins_length, lane_change_geometry
from ssti_plan.routing.types import (
    NO_EXCLUSION,
    EdgeKind,
    Exclusion,
    LaneChange,
    LaneStretch,
    Leg,
    NodeId,
    NoRoute,
    Pose,
    Route,
    StartOffset,
)

__all__ = [
    "DEFAULT_ENGINE",
    "DEFAULT_PARAMS",
    "ENGINES",
    "NO_EXCLUSION",
    "ContractedGraph",
    "EdgeKind",
    "Engine",
    "Exclusion",
    "LaneChange",
    "LaneChangeGeometry",
    "LaneGraph",
    "LaneLocation",
    "LanePolyline",
    "LaneRelation",
    "LaneStretch",
    "LaneTable",
    "Leg",
    "LocateError",
    "LocateParams",
    "Locator",
    "NoRoute",
    "NodeId",
    "NodePath",
    "Pose",
    "Projection",
    "RndfSegments",
    "Route",
    "RoutePlanner",
    "RouteRun",
    "RoutingParams",
    "SegmentVisit",
    "StartOffset",
    "build_lane_graph",
    "contracted",
    "dubins_length",
    "lane_change_geometry",
    "lane_graph",
    "speed_limits_mps",
]
