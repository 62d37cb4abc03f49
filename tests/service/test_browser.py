"""The web map end to end in headless Chromium (Debian's ``chromium`` driven by Playwright's
Python package, never a downloaded browser): the map with its legend, scale bar and
checkpoint labels; zoom and pan (buttons, wheel, drag); a start and a goal clicked on the map
driven in closed loop with live progress to the outcome "completed"; the replay slider moving
the drawn car; a scenario with an obstacle replayed with the obstacle drawn.

Skips with the reason when chromium or playwright is missing; install with
``apt-get install -y chromium`` and ``pip install playwright`` (see docs/api.md)."""

from __future__ import annotations

import contextlib
import math
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium"
                                        if Path("/usr/bin/chromium").exists() else None)
try:
    from playwright.sync_api import Page, sync_playwright
except ImportError:  # pragma: no cover - depends on the machine
    sync_playwright = None  # type: ignore[assignment]

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed "
                       "(apt-get update && apt-get install -y chromium)"),
    pytest.mark.skipif(sync_playwright is None, reason="the playwright Python package is not "
                       "installed (pip install playwright; no 'playwright install' needed)"),
]

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]


@contextlib.contextmanager
def open_page(url: str, profile: Path) -> Iterator[Page]:
    """The web map at ``url`` in headless Chromium, once its first map is drawn; on leaving,
    no script error and no request off the server."""
    external: list[str] = []
    errors: list[str] = []
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": 1200, "height": 800})
        try:
            pg = ctx.new_page()
            pg.on("request", lambda req: external.append(req.url)
                  if not req.url.startswith((url, "data:")) else None)
            pg.on("pageerror", lambda exc: errors.append(str(exc)))
            pg.goto(url + "/")
            pg.wait_for_function("document.getElementById('status').textContent"
                                 ".startsWith('map ')", timeout=30_000)
            yield pg
        finally:
            ctx.close()
    assert not external, f"the page fetched external resources: {external[:3]}"
    assert not errors, f"script errors on the page: {errors[:3]}"


@pytest.fixture
def page(server, tmp_path: Path) -> Iterator[Page]:
    with open_page(server.url, tmp_path / "profile") as pg:
        yield pg


def _view_box(page: Page) -> list[float]:
    return [float(v) for v in (page.get_attribute("#map", "viewBox") or "").split()]


def _centre(page: Page, selector: str) -> tuple[float, float]:
    box = page.locator(selector).bounding_box()
    assert box is not None, selector
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def _car_xy(page: Page) -> tuple[float, float]:
    return (float(page.get_attribute("#car", "data-x") or "nan"),
            float(page.get_attribute("#car", "data-y") or "nan"))


def _set_slider(page: Page, frame: int) -> None:
    page.locator("#replay").fill(str(frame))  # sets the value and fires "input"


def test_map_has_legend_scale_labels_and_zooms(page: Page) -> None:
    assert page.locator("#lanes polyline").count() == 21  # darpa_sample, the first built-in
    assert page.locator("#marks circle.stop").count() > 0
    assert page.locator("#zones polygon").count() == 1
    assert page.locator("#marks circle.checkpoint").count() == 17
    labels = page.locator("#labels text.cp-label")
    assert sorted(int(t) for t in labels.all_text_contents()) == list(range(1, 18))
    assert page.locator("#legend").is_visible()
    for item in ("lane", "stop sign", "checkpoint", "route", "driven path", "car", "obstacle"):
        assert item in (page.text_content("#legend") or "")
    label = page.text_content("#scalebar-label") or ""
    assert label.endswith((" m", " km")), label
    # the bar is as long on screen as its label says at the view's metres per pixel
    x, y, w, h = _view_box(page)
    width_px = page.locator("#map").bounding_box()["width"]  # type: ignore[index]
    metres = float(page.get_attribute("#scalebar", "data-metres") or 0)
    bar_px = page.locator("#scalebar-bar").bounding_box()["width"]  # type: ignore[index]
    assert bar_px == pytest.approx(metres / (w / width_px), rel=0.05, abs=3)
    home = _view_box(page)

    page.click("#zoom-in")
    zoomed = _view_box(page)
    assert zoomed[2] == pytest.approx(home[2] / 1.5, rel=1e-6)
    assert float(page.get_attribute("#scalebar", "data-metres") or 0) <= metres
    cx, cy = _centre(page, "#map")
    page.mouse.move(cx, cy)
    page.mouse.wheel(0, 400)  # out, about the cursor
    page.wait_for_function(f"document.getElementById('map').getAttribute('viewBox')"
                           f".split(' ')[2] > {zoomed[2] * 1.01}")
    # a drag pans (the width stays) and sets no start
    before = _view_box(page)
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 120, cy + 60, steps=6)
    page.mouse.up()
    after = _view_box(page)
    assert after[2] == pytest.approx(before[2])
    metres_per_px = before[2] / width_px
    assert after[0] == pytest.approx(before[0] - 120 * metres_per_px, rel=0.02, abs=0.5)
    assert after[1] == pytest.approx(before[1] - 60 * metres_per_px, rel=0.02, abs=0.5)
    assert page.text_content("#start") == "-"
    page.click("#zoom-fit")
    assert _view_box(page) == pytest.approx(home)


def test_clicked_route_is_driven_to_completion_and_replayed(page: Page, server) -> None:
    start = page.locator("#marks circle.checkpoint[data-checkpoint='1']")
    goal = page.locator("#marks circle.checkpoint[data-checkpoint='3']")
    start_wp, goal_wp = start.get_attribute("data-waypoint"), goal.get_attribute("data-waypoint")
    for sel in ("#marks circle.checkpoint[data-checkpoint='1']",
                "#marks circle.checkpoint[data-checkpoint='3']"):
        x, y = _centre(page, sel)
        assert page.evaluate(f"document.elementFromPoint({x}, {y}).closest('#map') !== null")
        page.mouse.click(x, y)
    page.wait_for_selector("#route-line", timeout=30_000)
    assert page.text_content("#start") == start_wp and page.text_content("#goal") == goal_wp
    assert int(page.get_attribute("#route-line", "data-nodes") or 0) >= 2
    assert page.locator("#mlr polyline[data-role='route']").count() >= 1
    page.wait_for_function("!document.getElementById('drive').disabled")

    page.click("#drive")
    page.wait_for_function("['done', 'failed'].includes("
                           "document.getElementById('sim-progress').dataset.status)",
                           timeout=240_000)
    bar = page.locator("#sim-progress")
    assert bar.get_attribute("data-status") == "done"
    assert float(bar.evaluate("b => b.value")) == 1.0
    # live progress: the page heard the run running before it was done
    assert bar.get_attribute("data-saw-running") == "1"
    assert int(bar.get_attribute("data-events") or 0) >= 2
    assert "checkpoints 1/1" in (page.text_content("#sim-progress-text") or "")
    page.wait_for_function("document.getElementById('sim-info').dataset.outcome", timeout=30_000)
    assert page.get_attribute("#sim-info", "data-outcome") == "completed"
    assert "outcome completed" in (page.text_content("#sim-info") or "")
    assert len((page.get_attribute("#driven-line", "points") or "").split()) > 10

    # what the service ran: this start and goal, to the goal's checkpoint
    sim_id = bar.get_attribute("data-sim-id")
    with server.client() as c:
        st = c.get(f"/api/simulations/{sim_id}").json()
        wp = {w["id"]: (w["x_m"], w["y_m"]) for w in
              c.get(f"/api/maps/{page.get_attribute('#map', 'data-map-id')}/geometry"
                    ).json()["checkpoints"]}
    assert st["result"]["outcome"] == "completed"
    assert st["result"]["events"][0]["where"] == start_wp
    assert st["result"]["checkpoints_reached"] == [3]

    # the replay: the slider moves the drawn car, from the start to the goal
    assert page.locator("#replay-box").is_visible()
    n = int(page.get_attribute("#replay", "max") or 0)
    assert n > 50
    end_xy = _car_xy(page)
    assert math.dist(end_xy, wp[goal_wp]) < 8.0  # stopped at the goal (front past it)
    _set_slider(page, 0)
    start_xy = _car_xy(page)
    assert math.dist(start_xy, wp[start_wp]) < 1.0
    assert "t = 0.0 s" in (page.text_content("#clock") or "")
    _set_slider(page, n // 2)
    mid_xy = _car_xy(page)
    assert math.dist(mid_xy, start_xy) > 20.0 and math.dist(mid_xy, end_xy) > 20.0
    assert page.get_attribute("#car", "data-frame") == str(n // 2)
    # the car is drawn as its footprint: 4 corners, the vehicle's length apart front to back
    corners = [tuple(map(float, p.split(","))) for p in
               (page.get_attribute("#car", "points") or "").split()]
    assert len(corners) == 4
    assert math.dist(corners[0], corners[1]) == pytest.approx(4.8, abs=0.01)


def test_scenario_with_an_obstacle_is_replayed_with_it(page: Page) -> None:
    mid = page.get_attribute("#map", "data-map-id")
    page.click("#scenario-box summary")
    page.fill("#scenario", f"name: parked\nmap: {mid}\nmission: [1, 2]\n"
                           "traffic: [{kind: static, id: parked, waypoint: 9.2.2}]\n"
                           "end: {time_limit_s: 200}\n")
    page.click("#simulate")
    page.wait_for_function("document.getElementById('sim-info').dataset.outcome",
                           timeout=240_000)
    assert page.get_attribute("#sim-info", "data-outcome") == "completed"
    for frame in (0, int(page.get_attribute("#replay", "max") or 0)):
        _set_slider(page, frame)
        ob = page.locator("#obstacles polygon[data-id='parked']")
        assert ob.count() == 1
        assert len((ob.get_attribute("points") or "").split()) == 4


@pytest.fixture(scope="module")
def big_server(tmp_path_factory: pytest.TempPathFactory):
    """A server taking bodies up to 4 MB (the session's takes 200 kB): Lanelet2 and CommonRoad
    files are hundreds of kB of XML."""
    from tests.service.conftest import start_server, stop_server

    proc, srv = start_server(tmp_path_factory.mktemp("serve-big"), "--set",
                             "service.max_body_bytes=4000000")
    yield srv
    stop_server(proc)


def _screen_xy(page: Page, x_m: float, y_m: float) -> tuple[float, float]:
    """Where the map point (x_m, y_m) is on the screen (the SVG's current transform)."""
    return tuple(page.evaluate(
        "([x, y]) => { const svg = document.getElementById('map'); const p = "
        "svg.createSVGPoint(); p.x = x; p.y = -y; const q = p.matrixTransform("
        "svg.getScreenCTM()); return [q.x, q.y]; }", [x_m, y_m]))  # type: ignore[return-value]


def test_lanelet2_file_is_drawn_with_its_bounds_routed_and_driven(big_server,
                                                                   tmp_path: Path) -> None:
    """``mapping_example.osm`` chosen in the upload control: every lane drawn between its real
    bounds, a start and a goal clicked on it, the route drawn and driven to completion."""
    from ssti_plan import Planner
    from ssti_plan.service import models as M
    from ssti_plan.service.drives import snap
    from tests.interop.data import HAVE_LANELET2, LANELET2_DIR
    from tests.service.test_imported_maps import pair

    path = LANELET2_DIR / "mapping_example.osm"
    if not path.is_file():
        pytest.skip(f"{path} is missing (the shared Lanelet2 data)")
    if not HAVE_LANELET2:
        pytest.skip('needs the optional package lanelet2 of the "interop" extra')
    with open_page(big_server.url, tmp_path / "profile") as pg, big_server.client() as c:
        pg.click("#upload-box summary")
        pg.set_input_files("#map-file", str(path))
        pg.wait_for_function("document.getElementById('status').textContent"
                             ".startsWith('map mapping_example')", timeout=60_000)
        assert "(Lanelet2)" in (pg.text_content("#status") or "")
        mid = pg.get_attribute("#map", "data-map-id")
        geom = c.get(f"/api/maps/{mid}/geometry").json()
        assert pg.locator("#lanes polygon.lane-area").count() == len(geom["lanes"]) == 388
        assert pg.locator("#lanes polyline").count() == 0
        for lane in geom["lanes"][:: 50]:   # each polygon: the left bound, the right reversed
            drawn = [tuple(map(float, p.split(","))) for p in (pg.get_attribute(
                f"#lanes polygon[data-lane='{lane['id']}']", "points") or "").split()]
            ring = [*lane["left_bound_m"], *lane["right_bound_m"][::-1]]
            assert drawn == [(x, -y) for x, y in ring]
        where = {w: xy for ln in geom["lanes"] for w, xy in zip(ln["waypoints"], ln["xy"],
                                                                 strict=True)}
        net = Planner(map=str(path)).network

        def clickable(start: str, goal: str) -> bool:
            """A click there snaps to that waypoint (not to the twin of a two-way lanelet at
            the same place, which a click cannot tell apart)."""
            return all(str(snap(net, M.PointIn(x_m=where[w][0], y_m=where[w][1]), f).id) == w
                       for w, f in ((start, "start"), (goal, "goal")))

        start, goal, route = pair(c, mid, keep=clickable)
        (x0, y0), (x1, y1) = where[start], where[goal]
        w = max(2.5 * math.dist((x0, y0), (x1, y1)), 150.0)
        pg.evaluate(f"setView({{x: {(x0 + x1) / 2 - w / 2}, y: {-(y0 + y1) / 2 - w / 3}, "
                    f"w: {w}}})")
        for x, y in ((x0, y0), (x1, y1)):
            pg.mouse.click(*_screen_xy(pg, x, y))
        pg.wait_for_selector("#route-line", timeout=30_000)
        assert (pg.text_content("#start"), pg.text_content("#goal")) == (start, goal)
        assert int(pg.get_attribute("#route-line", "data-nodes") or 0) == len(route["nodes"])
        pg.wait_for_function("!document.getElementById('drive').disabled")
        pg.click("#drive")
        pg.wait_for_function("document.getElementById('sim-info').dataset.outcome",
                             timeout=240_000)
        assert pg.get_attribute("#sim-info", "data-outcome") == "completed"
        assert pg.locator("#replay-box").is_visible()
