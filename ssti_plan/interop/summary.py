"""What an imported map holds, for ``ssti-plan map info``: counts, every lane with its
lanelet, neighbours (and whether a lane change onto them is allowed), opposing lanes, stops."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

from ssti_plan.interop.formats import load_imported
from ssti_plan.interop.lanelets import ImportedMap


def summary_of(imported: ImportedMap) -> dict[str, Any]:
    """The JSON-ready summary of an :class:`ImportedMap`."""
    from ssti_plan.routing.lanes import LaneTable

    net = imported.network
    table = LaneTable.build(net)
    allowed = {lane.id: {e.values[0] for e in lane.extensions if e.keyword == "lane_change_to"}
               for lane in net.lanes()}
    lanes: list[dict[str, Any]] = []
    opposing_pairs: set[frozenset[str]] = set()
    for lane in net.lanes():
        rel = table.relation(lane.id)

        def side(other: Any, lane_id: Any = lane.id) -> dict[str, Any] | None:
            if other is None:
                return None
            return {"lane": str(other), "lanelet": imported.lanelet_of[other],
                    "change": str(other) in allowed[lane_id]}

        for o in rel.opposing:
            opposing_pairs.add(frozenset((str(lane.id), str(o))))
        lanes.append({
            "lane": str(lane.id), "lanelet": imported.lanelet_of[lane.id],
            "waypoints": len(lane.waypoints), "width_m": lane.width_m,
            "left": side(rel.left), "right": side(rel.right),
            "opposing": [str(o) for o in rel.opposing],
            "successors": [str(e.to_id.lane_id) for e in lane.exits],
            "stops": [{"waypoint": str(w), "reason": imported.stop_reasons[w]}
                      for w in lane.stops],
        })
    c = net.counts()
    return {
        "format": "Lanelet2" if imported.source_format == "lanelet2" else "CommonRoad",
        "name": net.name, "projection": imported.projection,
        "lanelets": imported.counts.get("lanelets", 0), "lanes": c.lanes,
        "segments": c.segments, "waypoints": c.waypoints, "exits": c.exits,
        "lane_changes": sum(len(v) for v in allowed.values()),
        "opposing_pairs": len(opposing_pairs), "stops": c.stops,
        "stops_by_reason": dict(Counter(imported.stop_reasons.values())),
        "speed_limits_distinct_mps": sorted({round(v, 3)
                                             for v in imported.speed_limits_mps.values()}),
        "zones": c.zones, "checkpoints": c.checkpoints,
        "load_ms": imported.counts.get("load_ms", 0),
        "source_counts": dict(imported.counts),
        "lane_list": lanes, "warnings": [],
    }


def summary(path: str | Path) -> dict[str, Any]:
    """:func:`summary_of` the Lanelet2 or CommonRoad file ``path``."""
    return summary_of(load_imported(path))
