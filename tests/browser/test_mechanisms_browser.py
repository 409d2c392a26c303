"""The Mechanisms tab in a real browser: a viser server with that one tab (the harness the lead
replaces by wiring the panel into the viewer), the five mechanisms drawn, the table filled in,
and a new target typed into the page resizes them."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from browser_helpers import keep_screenshot
from test_mechanisms_tab import free_port

from app.comparison.table import compare
from app.kinematics.mechanisms.sizing import PROTOTYPE_PP_DEG
from app.rooms import Room
from app.viewer.mechanisms_tab import MechanismsPanel

WAIT_MS = 60_000


@pytest.fixture
def mechanisms_tab():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)

    @server.on_client_connect
    def _(client):
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = (-110.0, -210.0, 120.0)
        client.camera.look_at = (120.0, -80.0, 0.0)

    tab = server.gui.add_tab_group().add_tab("Mechanisms")
    panel = MechanismsPanel(server, tab, Room())
    panel.on_visible(True)
    assert panel.wait_idle(60)
    yield server, panel
    panel.stop()
    server.stop()


def _scene_pixels(page) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    shot = Image.open(BytesIO(page.screenshot())).convert("L")
    width = shot.size[0]
    return np.asarray(shot)[:, : int(width * 0.6)]        # the 3-D view, left of the panel


def test_the_tab_shows_five_mechanisms_and_resizes_them(chromium, mechanisms_tab, dom_id):
    server, panel = mechanisms_tab
    page = chromium.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(f"http://127.0.0.1:{server.get_port()}/", wait_until="domcontentloaded")
        page.get_by_text("Sized to 17.95 deg:").wait_for(timeout=WAIT_MS)
        page.get_by_text("lift/weight").wait_for(timeout=WAIT_MS)
        for title in ("Four-bar crank-rocker", "Scotch yoke", "Slider-crank", "Slotted lever"):
            page.get_by_text(title, exact=True).first.wait_for(timeout=WAIT_MS)
        page.wait_for_timeout(3000)                     # software WebGL draws the meshes
        assert np.std(_scene_pixels(page)) > 5          # something is drawn, not blank
        keep_screenshot(page, "mechanisms-tab.png")
        table = panel.table.content
        for row in compare(PROTOTYPE_PP_DEG).rows:
            assert f"{row['moving_mass_mg']:.1f}" in table

        box = page.locator(f'[id="{dom_id(panel.target)}"]')
        box.fill("30")
        box.press("Enter")
        page.get_by_text("Sized to 30.00 deg:").wait_for(timeout=WAIT_MS)
        assert panel.comparison.target_pp_deg == pytest.approx(30.0)
        assert panel.table.content.count("30.00") >= 4       # every planar one resized
        page.wait_for_timeout(2000)
        keep_screenshot(page, "mechanisms-tab-30deg.png")
    finally:
        page.close()
    assert not errors
