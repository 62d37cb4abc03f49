"""The web map end to end in headless Chromium (Debian's ``chromium`` driven by Playwright's
Python package, never a downloaded browser): load the page, click a start and a destination,
see the route and the MLR lanes drawn; run a simulation and see the driven path.

Skips with the reason when chromium or playwright is missing; install with
``apt-get install -y chromium`` and ``pip install playwright`` (see docs/api.md)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium"
                                        if Path("/usr/bin/chromium").exists() else None)
try:
    from playwright.sync_api import sync_playwright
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


def test_click_destination_draws_route_and_simulation_path(server, tmp_path: Path) -> None:
    external: list[str] = []
    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": 1200, "height": 800})
        try:
            page = ctx.new_page()
            page.on("request", lambda req: external.append(req.url)
                    if not req.url.startswith(server.url) else None)
            page.goto(server.url + "/")
            page.wait_for_function("document.getElementById('status').textContent"
                                   ".startsWith('map ')", timeout=30_000)
            lanes = page.locator("#lanes polyline")
            assert lanes.count() == 21  # darpa_sample, the first built-in
            assert page.locator("#marks circle.stop").count() > 0
            assert page.locator("#zones polygon").count() == 1
            cps = page.locator("#marks circle.checkpoint")
            assert cps.count() == 17
            # click near checkpoint 0 (start) and checkpoint 10 (destination)
            for k in (0, 10):
                box = cps.nth(k).bounding_box()
                assert box is not None
                page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            page.wait_for_selector("#route-line", timeout=30_000)
            assert int(page.get_attribute("#route-line", "data-nodes") or 0) >= 2
            assert page.locator("#mlr polyline[data-role='route']").count() >= 1
            assert page.text_content("#start") != "-" and page.text_content("#goal") != "-"
            assert "route" in (page.text_content("#route-info") or "")
            # a short simulation (the prefilled scenario: checkpoints 1 and 2)
            page.click("#simulate")
            page.wait_for_selector("#driven-line", timeout=120_000)
            pts = page.get_attribute("#driven-line", "points") or ""
            assert len(pts.split()) > 10
            assert "completed true" in (page.text_content("#sim-info") or "")
        finally:
            ctx.close()
    assert not external, f"the page fetched external resources: {external[:3]}"
