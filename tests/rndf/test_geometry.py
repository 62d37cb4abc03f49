"""Geometry against independent references: spherical and ellipsoidal geodesics for lengths,
shapely for point-to-polyline projection, closed-form headings and areas, and the lane
directions of DARPA's sample map."""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import rndf
from rndf import LaneId, LocalFrame, network_geometry, project_to_polyline
from rndf.frame import looks_local_xy
from tests.conftest import requires_shared

GEOD = pyproj.Geod(ellps="WGS84")
EARTH_RADIUS_M = 6371008.8  # the mean sphere (IUGG)
SPHERE = pyproj.Geod(a=EARTH_RADIUS_M, b=EARTH_RADIUS_M)


def _sphere_length(lane: rndf.Lane) -> float:
    """The great-circle length on the mean sphere (what a haversine gives)."""
    lat = [w.lat_deg for w in lane.waypoints]
    lon = [w.lon_deg for w in lane.waypoints]
    return float(SPHERE.line_length(lon, lat))


def _geodesic_length(lane: rndf.Lane) -> float:
    lat = [w.lat_deg for w in lane.waypoints]
    lon = [w.lon_deg for w in lane.waypoints]
    return float(GEOD.line_length(lon, lat))


def test_sphere_known_answer() -> None:
    # one degree of latitude on the mean sphere is 2*pi*R/360
    assert SPHERE.line_length([0.0, 0.0], [0.0, 1.0]) == pytest.approx(
        2 * math.pi * EARTH_RADIUS_M / 360, 1e-12)


def test_sample_lane_lengths_against_sphere_and_geodesic(sample_net) -> None:
    geo = network_geometry(sample_net)
    for lane in sample_net.lanes():
        length = geo.length_m(lane.id)
        assert length > 0
        # sphere vs ellipsoid: within 0.5 % at 39 deg N
        assert length == pytest.approx(_sphere_length(lane), rel=5e-3)
        # ellipsoidal geodesic (Karney) vs the projected chord: scale error < 1e-6 here
        assert length == pytest.approx(_geodesic_length(lane), rel=1e-6)


@requires_shared
@pytest.mark.parametrize("name", ["cornell_victorville_1.2.rndf", "stanford_hut.rndf",
                                  "darpa_ucfe_rndf_2007-11-02.rndf"])
def test_corpus_lane_lengths_against_geodesic(shared_rndf_dir, name: str) -> None:
    net = rndf.load(shared_rndf_dir / name)
    geo = network_geometry(net)
    for lane in net.lanes():
        ref = _geodesic_length(lane)
        # tmerc scale error grows as x^2 / (2 R^2): < 2e-7 within 3 km of the centre
        assert geo.length_m(lane.id) == pytest.approx(ref, rel=1e-6, abs=1e-6)
        assert geo.length_m(lane.id) == pytest.approx(_sphere_length(lane), rel=6e-3,
                                                      abs=1e-6)


def test_sample_lane_directions(sample_net) -> None:
    geo = network_geometry(sample_net)
    L = LaneId
    # segment 1: two lanes in the same direction (east); 1.2 is south of 1.1, i.e. on its right
    n11, n12 = geo.neighbors(L(1, 1)), geo.neighbors(L(1, 2))
    assert n11.same_direction == (L(1, 2),) and not n11.opposing
    assert n11.right == L(1, 2) and n11.left is None
    assert n12.left == L(1, 1) and n12.right is None
    # segment 6 is also a same-direction pair
    assert geo.neighbors(L(6, 1)).same_direction == (L(6, 2),)
    # the other two-lane segments are two-way roads, the opposing lane on the left
    for seg in (3, 4, 8, 9, 10, 13):
        for a, b in ((1, 2), (2, 1)):
            nb = geo.neighbors(L(seg, a))
            assert nb.opposing == (L(seg, b),), seg
            assert nb.same_direction == () and nb.left is None and nb.right is None
            assert nb.offsets_m[L(seg, b)] > 0       # right-hand traffic
    for seg in sample_net.segments:
        if len(seg.lanes) == 1:
            nb = geo.neighbors(seg.lanes[0].id)
            assert nb.same_direction == () and nb.opposing == () and nb.undetermined == ()


def test_adjacent_offset_is_about_one_lane_width(sample_net) -> None:
    geo = network_geometry(sample_net)
    off = geo.neighbors(LaneId(1, 1)).offsets_m[LaneId(1, 2)]
    assert -2 * 3.66 < off < -0.5 * 3.66


def test_headings_known_answers(tiny_net) -> None:
    geo = network_geometry(tiny_net)
    east = geo.headings_rad(LaneId(1, 1))          # along a parallel, lon increasing
    west = geo.headings_rad(LaneId(1, 2))
    north = geo.headings_rad(LaneId(2, 1))
    # grid convergence of the tmerc frame is < 1e-3 rad this close to its centre
    np.testing.assert_allclose(east, 0.0, atol=2e-3)
    np.testing.assert_allclose(np.abs(west), math.pi, atol=2e-3)
    np.testing.assert_allclose(north, math.pi / 2, atol=2e-3)


def test_polygon_area_is_length_times_width(tiny_net) -> None:
    geo = network_geometry(tiny_net)
    lg = geo.lane(LaneId(1, 1))
    assert lg.width_m == pytest.approx(12 * 0.3048)
    assert lg.width_from_file
    # a straight lane with flat end caps is a rectangle
    assert lg.polygon.area == pytest.approx(lg.length_m * lg.width_m, rel=1e-6)
    assert lg.polygon.contains(shapely.Point(lg.centerline_m[1]))


def test_default_width_and_cache(sample_net) -> None:
    lid = LaneId(2, 1)                                   # no lane_width in the sample
    assert sample_net.lane(lid).width_m is None
    g1 = network_geometry(sample_net)
    assert g1 is network_geometry(sample_net)                   # computed once
    g2 = network_geometry(sample_net, default_lane_width_m=5.0)
    assert g1.lane(lid).width_m == pytest.approx(3.66)
    assert g2.lane(lid).width_m == pytest.approx(5.0)
    assert not g1.lane(lid).width_from_file
    assert g2.polygon(lid).area == pytest.approx(g1.polygon(lid).area * 5.0 / 3.66, rel=2e-2)
    with pytest.raises(ValueError, match="default_lane_width_m"):
        rndf.NetworkGeometry(sample_net, default_lane_width_m=0.0)


def test_stations_and_readonly(sample_net) -> None:
    lg = network_geometry(sample_net).lane(LaneId(3, 1))
    assert lg.stations_m[0] == 0.0
    assert lg.stations_m[-1] == pytest.approx(lg.length_m)
    assert np.all(np.diff(lg.stations_m) >= 0)
    with pytest.raises(ValueError):
        lg.centerline_m[0, 0] = 1.0


def test_frame_round_trip_and_scale(sample_net) -> None:
    f = sample_net.frame
    assert f.kind == "tmerc" and f.is_geodetic
    lat = np.array([w.lat_deg for w in sample_net.all_points()])
    lon = np.array([w.lon_deg for w in sample_net.all_points()])
    x, y = f.to_local(lat, lon)
    lat2, lon2 = f.to_wgs84(x, y)
    np.testing.assert_allclose(lat2, lat, atol=1e-10)
    np.testing.assert_allclose(lon2, lon, atol=1e-10)
    xs = np.array([w.x_m for w in sample_net.all_points()])
    np.testing.assert_allclose(xs, x, atol=1e-9)
    # a 2 km east-west baseline through the centre: local distance vs geodesic within 1 mm
    lat0, lon0 = f.lat0_deg, f.lon0_deg
    lon_e, lat_e, _ = GEOD.fwd(lon0, lat0, 90.0, 1000.0)
    lon_w, lat_w, _ = GEOD.fwd(lon0, lat0, 270.0, 1000.0)
    xa, ya = f.to_local([lat_w, lat_e], [lon_w, lon_e])
    assert math.hypot(xa[1] - xa[0], ya[1] - ya[0]) == pytest.approx(2000.0, abs=1e-3)


def test_local_xy_detection_rule() -> None:
    rng = np.random.default_rng(1)
    lat = 34.5 + rng.uniform(-0.02, 0.02, 300)
    lon = -117.3 + rng.uniform(-0.02, 0.02, 300)
    assert not looks_local_xy(lat, lon)
    lat[:10] = 500.0                                     # a few bad points do not flip it
    assert not looks_local_xy(lat, lon)
    x = rng.uniform(-150, 150, 300)
    y = rng.uniform(-150, 150, 300)
    assert looks_local_xy(x, y)
    assert not looks_local_xy(np.zeros(0), np.zeros(0))
    with pytest.raises(ValueError, match="local x/y"):
        LocalFrame.local_xy().to_wgs84(0.0, 0.0)


@requires_shared
def test_local_xy_file_is_right_hand_traffic(shared_rndf_dir) -> None:
    """Evidence for the column order of Cornell's local files (first column = x east): with it,
    every opposing lane lies to the left, as in right-hand traffic; swapping the columns would
    mirror the map and put them all on the right."""
    net = rndf.load(shared_rndf_dir / "cornell_arbiter_sample5.rndf")
    assert net.frame.kind == "local_xy"
    geo = network_geometry(net)
    offsets = [geo.neighbors(la.id).offsets_m[o] for la in net.lanes()
               for o in geo.neighbors(la.id).opposing]
    assert len(offsets) > 50 and all(o > 0 for o in offsets)


def _view(geo, src: LaneId, dst: LaneId) -> float:
    """Mean offset of src's waypoints from dst's centreline (beside it when possible)."""
    proj = project_to_polyline(geo.lane(src).centerline_m, geo.lane(dst).centerline_m)
    m = proj.interior if proj.interior.any() else slice(None)
    return float(proj.lateral_m[m].mean())


@pytest.mark.parametrize("name", ["darpa_sample", "ucfe"])
def test_relations_agree_with_brute_force_projection(name: str) -> None:
    """The batched relation statistics equal a direct per-pair computation with the
    independent brute-force ``project_to_polyline`` (up to the 24-waypoint sampling)."""
    net = rndf.load_builtin(name)
    geo = network_geometry(net)
    checked = 0
    for seg in net.segments:
        for a in seg.lanes:
            for b in seg.lanes:
                if a.id == b.id:
                    continue
                nb = geo.neighbors(a.id)
                off = nb.offsets_m.get(b.id)
                if off is None:
                    continue
                # b seen from a, merged with a seen from b (sign flips for same direction)
                if max(len(a.waypoints), len(b.waypoints)) > 24:
                    continue                 # sampled in the geometry, not here
                b_from_a, a_from_b = _view(geo, b.id, a.id), _view(geo, a.id, b.id)
                ref = 0.5 * (b_from_a + a_from_b) if b.id in nb.opposing \
                    else 0.5 * (b_from_a - a_from_b)
                assert off == pytest.approx(ref, abs=1e-6)
                checked += 1
    assert checked >= 10


def _check_consistent(net: rndf.RoadNetwork) -> int:
    geo = network_geometry(net)
    links = 0
    for lane in net.lanes():
        nb = geo.neighbors(lane.id)
        for other in nb.same_direction_left:
            assert lane.id in geo.neighbors(other).same_direction_right
        for other in nb.same_direction_right:
            assert lane.id in geo.neighbors(other).same_direction_left
        for other in nb.opposing:
            assert lane.id in geo.neighbors(other).opposing
        for other in nb.undetermined:
            assert lane.id in geo.neighbors(other).undetermined
        for other, off in nb.offsets_m.items():
            back = geo.neighbors(other).offsets_m[lane.id]
            assert off == pytest.approx(back if other in nb.opposing else -back)
        if nb.left is not None:
            links += 1
            assert geo.neighbors(nb.left).right == lane.id
            assert nb.left in nb.same_direction_left
        if nb.right is not None:
            assert geo.neighbors(nb.right).left == lane.id
    return links


def test_relations_are_consistent_on_the_sample(sample_net) -> None:
    assert _check_consistent(sample_net) == 2          # 1.2 -> 1.1 and 6.1 -> 6.2


@requires_shared
@pytest.mark.parametrize("name", ["cornell_victorville_1.2.rndf", "stanford_vail_large_loop.rndf",
                                  "cornell_seneca_fullbase_2.4.rndf", "stanford_campus.rndf"])
def test_relations_are_consistent_on_real_maps(shared_rndf_dir, name: str) -> None:
    assert _check_consistent(rndf.load(shared_rndf_dir / name)) > 0


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-100, 100), st.floats(-100, 100)), min_size=2, max_size=12,
             unique=True),
    st.lists(st.tuples(st.floats(-150, 150), st.floats(-150, 150)), min_size=1, max_size=20),
)
def test_project_to_polyline_matches_shapely(line_pts, pts) -> None:
    line = np.array(line_pts)
    seg = np.diff(line, axis=0)
    if np.any(np.hypot(seg[:, 0], seg[:, 1]) < 1e-3):
        return
    ls = shapely.LineString(line)
    p = np.array(pts)
    proj = project_to_polyline(p, line)
    ref_d = shapely.distance(ls, shapely.points(p))
    np.testing.assert_allclose(proj.distance_m, ref_d, atol=1e-7)
    np.testing.assert_allclose(np.abs(proj.lateral_m), ref_d, atol=1e-7)
    # the station is where shapely's closest point is (ties may pick another equally close one)
    feet = shapely.line_interpolate_point(ls, proj.station_m)
    np.testing.assert_allclose(shapely.distance(feet, shapely.points(p)), ref_d, atol=1e-6)


def test_project_to_polyline_sign_convention() -> None:
    line = np.array([[0.0, 0.0], [10.0, 0.0]])
    proj = project_to_polyline(np.array([[5.0, 2.0], [5.0, -3.0], [12.0, 0.0]]), line)
    np.testing.assert_allclose(proj.lateral_m[:2], [2.0, -3.0])      # left positive
    np.testing.assert_allclose(proj.station_m, [5.0, 5.0, 10.0])
    assert proj.interior.tolist() == [True, True, False]
    with pytest.raises(ValueError, match="two points"):
        project_to_polyline(np.zeros((1, 2)), np.zeros((1, 2)))


def test_zone_polygon(sample_net) -> None:
    geo = network_geometry(sample_net)
    poly = geo.zone_polygon(14)
    assert poly.is_valid and poly.area > 1000.0
    for spot in sample_net.zone(14).spots:
        assert poly.contains(shapely.Point(spot.waypoints[1].x_m, spot.waypoints[1].y_m))
