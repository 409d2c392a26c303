"""The design-tool panels in a real browser (Debian Chromium, software WebGL, 1100x700 pages).

What a person sees: "Compute map" draws a map (progress reaches done), a download button
delivers its file, pinning a reference adds the reference curves, and a widget the server
re-syncs snaps back to the server's value. One page serves the whole module (opening one
costs seconds of software rendering); each test touches different widgets.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from browser_helpers import open_lab
from PIL import Image
from web_helpers import running_lab, wait_for

from app.export.report import cycle_csv
from app.viewer.panels import MAP_DEFAULT

pytestmark = pytest.mark.browser

WAIT_S = 20.0


@pytest.fixture(scope="module")
def shown(chromium):
    """(viewer, page, console errors): one room's viewer and one page for this module."""
    errors: list[str] = []
    with running_lab() as lab:
        viewer = lab.rooms.create().face
        radius = viewer.gui.params["crank_radius_mm"]._impl.uuid
        page = open_lab(chromium, lab.room_url(viewer.room), errors, radius)
        try:
            yield viewer, page, errors
        finally:
            page.close()


def test_compute_map_shows_progress_and_a_map(shown, dom_id):
    viewer, page, page_errors = shown
    page.get_by_role("tab", name="Map").click()
    m = viewer.gui.map
    cells = page.locator(f'[id="{dom_id(m.x.cells)}"]')
    cells.fill("80")
    cells.press("Enter")
    wait_for(lambda: m.x.cells.value == 80, what="the server to get 80 x cells")
    page.get_by_role("button", name="Compute map").click()
    status = page.get_by_text("Done:", exact=False)
    status.wait_for(timeout=WAIT_S * 1000)
    assert f"Done: {80 * MAP_DEFAULT[2]} designs" in status.inner_text()
    bar = page.locator('[role="progressbar"]')       # the map's, the page's only one
    assert bar.count() == 1
    assert float(bar.get_attribute("aria-valuenow")) == 100.0
    image = page.locator("img.flaplab-map")
    image.wait_for(state="visible", timeout=WAIT_S * 1000)
    box = image.bounding_box()
    assert box["width"] > 200 and box["height"] > 200
    pixels = np.asarray(Image.open(io.BytesIO(image.screenshot())).convert("RGB"), float)
    assert pixels.std() > 20.0                       # a map, not a blank rectangle
    # The stroke-exceeded region (pink) and the yellow high end of the ramp are both drawn.
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    assert ((r > 220) & (g > 140) & (g < 190) & (b > 160) & (b < 200)).mean() > 0.05
    assert ((r > 200) & (g > 200) & (b < 90)).sum() > 20
    assert page.locator(".flaplab-map-marker").count() == 1
    assert page_errors == []


def test_download_button_delivers_the_cycle_csv(shown, tmp_path):
    viewer, page, page_errors = shown
    page.get_by_text("Share and export", exact=True).click()
    button = page.get_by_role("button", name="Cycle CSV")
    button.wait_for(state="visible", timeout=WAIT_S * 1000)
    with page.expect_download(timeout=WAIT_S * 1000) as info:
        button.click()
    download = info.value
    assert download.suggested_filename == "flaplab-paper-prototype-cycle.csv"
    target = tmp_path / download.suggested_filename
    download.save_as(target)
    assert Path(target).read_text() == cycle_csv(viewer.room.snapshot.cycle)
    assert page_errors == []


def test_pin_reference_adds_reference_curves(shown):
    viewer, page, page_errors = shown
    page.get_by_role("tab", name="Plots").click()
    page.get_by_role("button", name="Pin as reference").click()
    legend = page.locator(".uplot .u-series", has_text="ref flap angle (deg)")
    legend.first.wait_for(timeout=WAIT_S * 1000)
    wait_for(lambda: viewer.reference is not None, what="the reference")
    assert page.get_by_text("Current − reference", exact=False).count() == 1
    assert page_errors == []
