"""Advanced Navigation: the Central Intelligence Module (CIM).

A pure decision function over the Multi-Lane Route (its only view of the roads) and the fused
LIDAR objects placed on the MLR's lanes (its view of the world). See docs/cim.md.
"""

from ssti_plan.cim.candidate import Candidate, candidates
from ssti_plan.cim.decide import decide
from ssti_plan.cim.gap import GapCheck, braking_needed_mps2, check_gap, lane_change_gap
from ssti_plan.cim.lanes import lane_room_m, reroute_request, room_to_exit, same_lane, station_on
from ssti_plan.cim.locate import Located, locate_ego
from ssti_plan.cim.observe import observe
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.turn import turn_area_mover
from ssti_plan.cim.types import (
    BackupOrder,
    CimEgo,
    CimMode,
    CimState,
    CimWorld,
    Decision,
    LaneChangeOrder,
    PassPlan,
    RerouteRequest,
    SeenObject,
    TurnaroundRequest,
)

__all__ = [
    "BackupOrder",
    "Candidate",
    "CimEgo",
    "CimMode",
    "CimParams",
    "CimState",
    "CimWorld",
    "Decision",
    "GapCheck",
    "LaneChangeOrder",
    "PassPlan",
    "RerouteRequest",
    "SeenObject",
    "TurnaroundRequest",
    "braking_needed_mps2",
    "candidates",
    "check_gap",
    "decide",
    "lane_change_gap",
    "lane_room_m",
    "Located",
    "locate_ego",
    "observe",
    "reroute_request",
    "room_to_exit",
    "same_lane",
    "station_on",
    "turn_area_mover",
]
