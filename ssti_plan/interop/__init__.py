"""Maps and scenarios beyond RNDF: Lanelet2 OSM maps and CommonRoad scenarios into the
planner's road-network model (:class:`rndf.RoadNetwork`) and scenarios.

The readers need the optional packages of the ``interop`` extra (``pip install
".[interop]"``: ``lanelet2``, ``commonroad-io``, ``commonroad-drivability-checker``); without
them they raise :class:`MissingExtraError` naming the extra. Importing this package needs none
of them. See docs/interop.md.
"""

from ssti_plan.interop.errors import EXTRA, ImportFileError, MissingExtraError
from ssti_plan.interop.formats import (
    MapFormat,
    content_format,
    imported_of,
    load_imported,
    load_network,
    map_format,
    xml_root,
)
from ssti_plan.interop.lanelets import (
    AreaSpec,
    ImportedMap,
    LaneBounds,
    LaneletKey,
    LaneletSpec,
    build_network,
)

__all__ = [
    "EXTRA",
    "AreaSpec",
    "ImportFileError",
    "ImportedMap",
    "LaneBounds",
    "LaneletKey",
    "LaneletSpec",
    "MapFormat",
    "MissingExtraError",
    "build_network",
    "content_format",
    "imported_of",
    "load_imported",
    "load_network",
    "map_format",
    "xml_root",
]
