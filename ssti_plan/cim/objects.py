"""The objects a decision looks at: one by id on an RNDF lane, the nearest ahead within view,
the first in a window of stations (route coordinates, :mod:`ssti_plan.cim.types`)."""

from __future__ import annotations

from ssti_plan.cim.lanes import same_lane
from ssti_plan.cim.params import CimParams
from ssti_plan.cim.types import CimWorld, SeenObject
from ssti_plan.mlr import MultiLaneRoute


def _find(mlr: MultiLaneRoute, world: CimWorld, lane: int, obj_id: str | None
          ) -> SeenObject | None:
    """The object ``obj_id`` as placed on RNDF lane ``lane`` (any group's entry of it)."""
    return next((o for o in world.objects if o.id == obj_id and same_lane(mlr, o.lane, lane)),
                None)


def _nearest_ahead(objs: tuple[SeenObject, ...], p: CimParams) -> SeenObject | None:
    ahead = [o for o in objs if o.s_back_m > 0.0 and o.s_back_m - p.front_m <= p.view_range_m]
    return min(ahead, key=lambda o: o.s_back_m, default=None)


def _first_in(objs: tuple[SeenObject, ...], lo_m: float, hi_m: float) -> SeenObject | None:
    hits = [o for o in objs if o.s_front_m > lo_m and o.s_back_m < hi_m]
    return min(hits, key=lambda o: o.s_back_m, default=None)
