"""The simulator's drivable region (the road-edge judge) includes the ground between
neighbouring lanes of a segment, however far apart the RNDF puts their centrelines, and not a
median between the carriageways of a divided road."""

from __future__ import annotations

import pytest
from shapely.geometry import Point

import rndf
from ssti_plan.config import default_config
from ssti_plan.config.adapters import vehicle_params
from ssti_plan.drive_plan import DrivePlanner
from ssti_plan.sim.road import drivable_region


def _region(net):
    return drivable_region(net, DrivePlanner(net, None, vehicle_params(default_config())),
                           default_config().map.default_lane_width_m)


def test_victorville_between_lanes_is_road_and_the_median_is_not(shared_rndf_dir) -> None:
    from ssti_plan.sim import road

    net = rndf.load(shared_rndf_dir / "cornell_victorville_1.2.rndf")
    reg = _region(net)
    paths = DrivePlanner(net, None, vehicle_params(default_config()))
    strips = road.shapely.union_all(road.between_lanes(net, paths, 3.66))
    # segment 3: two lanes the same way, centres 5.3 m apart with 3.66 m lanes: a strip
    # between the buffered lanes that a lane change crosses
    a, b = net.waypoint("3.1.5"), net.waypoint("3.2.5")
    assert reg.contains(Point((a.x_m + b.x_m) / 2, (a.y_m + b.y_m) / 2))
    # segment 1: carriageways 14 m apart (1.2 one way, 1.3 the other): the median is not
    # filled (where it is road, a crossover's intersection hull says so)
    c, d = net.waypoint("1.2.11"), net.waypoint("1.3.32")
    assert not strips.contains(Point((c.x_m + d.x_m) / 2, (c.y_m + d.y_m) / 2))


@pytest.mark.parametrize("name", ["darpa_sample", "ucfe"])
def test_the_strips_only_fill_slivers(name, monkeypatch) -> None:
    """On the embedded maps the lanes' buffers nearly meet already: the strips add less than
    0.2 % to the region (nothing beside the road)."""
    from ssti_plan.sim import road

    net = rndf.load_builtin(name)
    full = _region(net)
    monkeypatch.setattr(road, "between_lanes", lambda *a: [])
    without = _region(net)
    assert without.area < full.area < 1.002 * without.area
    assert full.contains(without.buffer(-0.01))
