"""Review mode in a real browser (Debian Chromium, software WebGL, 1100x700 pages).

A viewer page (no editor cookie) moves a slider: the server refuses it, the shared design
stays, and the page's slider and readout come back to the shared design. Then the editor
page (opened through the editor link) moves it: the change reaches the viewer page.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from web_helpers import serving, wait_for

from app.kinematics import solve
from app.state import SharedDesign
from app.viewer import start_viewer
from app.web import create_app
from app.web.review import Refusal, ReviewGate

pytestmark = pytest.mark.browser

TOKEN = "browser-test-editor-token-0123456789"
WAIT_S = 20.0
KEY_GAP_MS = 120      # > 50 ms: viser's page sends at most one GUI update per 50 ms


@pytest.fixture
def review_site(chromium) -> Iterator[tuple[str, SharedDesign, object, list[Refusal]]]:
    """The whole app in review mode on loopback; yields (base URL, shared, viewer, refusals).

    The Chromium context is shared by every page, so the editor cookie is cleared after."""
    shared = SharedDesign()
    viewer = start_viewer(shared, host="127.0.0.1", port=0)
    gate, refusals = ReviewGate(TOKEN), []
    gate.gui_state = viewer.gui_state
    gate.on_refused(refusals.append)
    try:
        with serving(create_app(shared, viewer.port, review=gate)) as host:
            yield f"http://{host}", shared, viewer, refusals
    finally:
        chromium.clear_cookies()
        viewer.stop()


def open_viewer(chromium, url: str, handle_id: str, errors: list[str]):
    page = chromium.new_page()
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, wait_until="domcontentloaded")
    page.wait_for_selector(f'[id="{handle_id}"]', state="attached", timeout=30_000)
    return page


def press_right(page, slider, times: int) -> None:
    slider.focus()
    for _ in range(times):
        page.keyboard.press("ArrowRight")
        page.wait_for_timeout(KEY_GAP_MS)


def readout(design, samples: int) -> str:
    return f"{solve(design, samples).summary.flap_pp_deg:.2f}°"


def test_viewer_change_is_refused_and_editor_change_reaches_the_viewer(chromium, review_site,
                                                                      dom_id):
    url, shared, viewer, refusals = review_site
    handle = viewer.gui.params["crank_radius_mm"]
    uuid, start, errors = dom_id(handle), shared.design, []
    before = readout(start, shared.samples)

    reader = open_viewer(chromium, f"{url}/viewer/", uuid, errors)
    reader_slider = reader.locator(f'[id="{uuid}"] [role="slider"]')
    press_right(reader, reader_slider, 2)
    wait_for(lambda: any(r.uuid == uuid for r in refusals), "the proxy to refuse the change")
    wait_for(lambda: reader_slider.get_attribute("aria-valuenow") == "1.5",
             "the viewer's slider to come back to 1.5 mm")
    assert shared.design == start and shared.snapshot.generation == 0
    assert handle.value == 1.5
    assert reader.get_by_text(before, exact=False).count() > 0

    editor = open_viewer(chromium, f"{url}/viewer/?editor={TOKEN}", uuid, errors)
    assert editor.url.startswith(f"{url}/viewer/") and TOKEN not in editor.url  # redirected
    editor_slider = editor.locator(f'[id="{uuid}"] [role="slider"]')
    refused_so_far = len(refusals)
    press_right(editor, editor_slider, 4)
    wait_for(lambda: abs(shared.design.crank_radius_mm - 1.7) < 1e-9,
             "the editor's 1.7 mm to reach the server")
    after = readout(shared.design, shared.samples)
    assert after != before
    wait_for(lambda: reader_slider.get_attribute("aria-valuenow") == "1.7",
             "the viewer's slider to follow the editor")
    wait_for(lambda: reader.get_by_text(after, exact=False).count() > 0,
             f"the viewer's readout {after}")
    assert len(refusals) == refused_so_far
    assert errors == []
