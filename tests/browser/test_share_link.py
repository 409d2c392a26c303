"""A share link in a real browser: it opens the proxied viewer on the design it names.

Everything goes through the one public port (FastAPI serving viser's page and proxying its
websocket), as a reviewer who receives the link would use it. Chromium, software WebGL.
"""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest
from web_helpers import public_lab

from app.kinematics import PRESETS
from app.state import SharedDesign
from app.web import share_path

pytestmark = pytest.mark.browser
WAIT_MS = 30_000


@pytest.fixture
def served():
    with public_lab(SharedDesign(PRESETS["paper-prototype"])) as pair:
        yield pair


def slider_value(page, dom_id, handle) -> float:
    slider = page.locator(f'[id="{dom_id(handle)}"] [role="slider"]')
    slider.wait_for(state="attached", timeout=WAIT_MS)
    return float(slider.get_attribute("aria-valuenow"))


def test_share_link_opens_the_proxied_viewer_on_that_design(chromium, served, dom_id):
    base, viewer = served
    design = PRESETS["figure-eight"].replace(wing_span_mm=50.0, crank_radius_mm=2.0)
    link = share_path(design)
    assert link == ("/share?preset=figure-eight&crank_radius_mm=2.0&wing_span_mm=50.0")
    page = chromium.new_page()
    errors: list[str] = []
    sockets: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("websocket", lambda ws: sockets.append(ws.url))
    try:
        page.goto(base + link, wait_until="domcontentloaded")
        assert urlsplit(page.url).path == "/viewer/"        # redirected to the plain viewer
        params = viewer.gui.params
        page.wait_for_function(
            f"""() => document.querySelector('[id="{dom_id(params["wing_span_mm"])}"] '
                + '[role="slider"]')?.getAttribute("aria-valuenow") === "50" """,
            timeout=WAIT_MS)
        assert slider_value(page, dom_id, params["crank_radius_mm"]) == 2.0
        assert slider_value(page, dom_id, params["hinge_offset_mm"]) == 2.0  # the preset's
        assert slider_value(page, dom_id, params["c2_offset_mm"]) == 0.0     # the preset's
        assert viewer.shared.design == design
        assert sockets and all(url == base.replace("http", "ws") + "/viewer" for url in sockets)
        assert errors == []
    finally:
        page.close()
