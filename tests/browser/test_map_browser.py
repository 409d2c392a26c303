"""The live sweep map in a real browser (Debian Chromium, software WebGL, 1100x700 page).

What a person does: points at a cell (the read-out shows its design and values), clicks it
(it becomes the design, the ring moves there), and drags the crank-radius slider with the
Live map open (the map repaints while the mouse button is still down). The drag's frames are
saved as live-drag-*.png under FLAPLAB_SCREENSHOTS when it is set (for people to look at).
"""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from browser_helpers import keep_screenshot, open_lab
from PIL import Image
from web_helpers import running_lab, wait_for

from app.viewer.gui import label
from app.viewer.mapview import map_quantities

pytestmark = pytest.mark.browser

WAIT_S = 30.0


@pytest.fixture(scope="module")
def shown(chromium):
    """(viewer, page, console errors) with a live map (default grid) of hinge angle x rod length,
    in one room of a running lab."""
    errors: list[str] = []
    with running_lab() as lab:
        viewer = lab.rooms.create().face
        viewer.gui.playing.value = False
        radius = viewer.gui.params["crank_radius_mm"]._impl.uuid
        page = open_lab(chromium, lab.room_url(viewer.room), errors, radius)
        page.get_by_role("tab", name="Map").click()
        m = viewer.gui.map
        m.x.param.value, m.y.param.value = label("hinge_angle_deg"), label("rod_length_mm")
        m.y.low.value, m.y.high.value = 4.0, 16.0
        page.get_by_role("button", name="Compute map").click()
        page.get_by_text("Done:", exact=False).wait_for(timeout=WAIT_S * 1000)
        page.locator("img.flaplab-map").wait_for(state="visible", timeout=WAIT_S * 1000)
        try:
            yield viewer, page, errors
        finally:
            page.close()


def _cell_point(page, viewer, ix: int, iy: int) -> tuple[float, float]:
    """Page coordinates of the centre of cell (ix, iy) of the map shown."""
    box = page.locator("img.flaplab-map").bounding_box()
    nx, ny = viewer.map_panel.map.x_values.size, viewer.map_panel.map.y_values.size
    return (box["x"] + (ix + 0.5) / nx * box["width"],
            box["y"] + (ny - 1 - iy + 0.5) / ny * box["height"])


def test_pointing_reads_out_a_cell_and_clicking_makes_it_the_design(shown):
    viewer, page, errors = shown
    sm = viewer.map_panel.map
    page.locator("img.flaplab-map").scroll_into_view_if_needed()
    accepted = np.argwhere(sm.reason == "")
    iy, ix = accepted[len(accepted) // 3]
    x, y = _cell_point(page, viewer, ix, iy)
    page.mouse.move(x, y)
    tip = page.locator(".flaplab-map-tip")
    tip.wait_for(state="visible", timeout=WAIT_S * 1000)
    lines = tip.inner_text().splitlines()
    assert lines[0] == f"{label('hinge_angle_deg')} {sm.x_values[ix]:.4g}"
    assert lines[1] == f"{label('rod_length_mm')} {sm.y_values[iy]:.4g}"
    for line, (quantity, (name, unit, fmt)) in zip(lines[2:], map_quantities(sm).items()):
        assert line == f"{name} {fmt.format(getattr(sm, quantity)[iy, ix])}{unit}"
    # Every accepted cell reads out in the page exactly as Python prints it.
    shown = page.evaluate("""() => {
        const d = document.querySelector('.flaplab-map-area')._flaplab;
        return d.v.map(f => Array.from({length: d.nx * d.ny}, (_, k) => f(k))); }""")
    for j, (quantity, (_, _, fmt)) in enumerate(map_quantities(sm).items()):
        want = [fmt.format(v) for v in getattr(sm, quantity)[::-1].ravel().tolist()]
        ok = (sm.reason[::-1].ravel() == "").tolist()
        assert [a for a, keep in zip(shown[j], ok) if keep] == [
            w for w, keep in zip(want, ok) if keep]
    # A rejected cell says why (one in the top row: on screen whatever the panel's scroll).
    ry, rx = max(np.argwhere(sm.reason != ""), key=lambda c: (c[0], -c[1]))
    page.mouse.move(*_cell_point(page, viewer, rx, ry))
    wait_for(lambda: f"rejected: {sm.reason[ry, rx]}" in tip.inner_text(),
             what="the rejected cell's reason")
    # The click: both parameters become the cell's, for every browser; the ring follows.
    page.mouse.click(x, y)
    wait_for(lambda: viewer.room.design.hinge_angle_deg == sm.x_values[ix]
             and viewer.room.design.rod_length_mm == sm.y_values[iy],
             what="the clicked cell to become the design")
    assert viewer.room.snapshot.source == "map"
    ring = page.locator(".flaplab-map-marker")
    wait_for(lambda: ring.is_visible(), what="the ring")

    def ring_on_cell() -> bool:
        box = ring.bounding_box()
        return (abs(box["x"] + box["width"] / 2 - x) < 1.5
                and abs(box["y"] + box["height"] / 2 - y) < 1.5)
    wait_for(ring_on_cell, what="the ring on the clicked cell")
    # The pick input the click went through is not shown.
    pick = viewer.gui.map.pick._impl.uuid
    height = page.evaluate(f"() => document.querySelector('label[for=\"{pick}\"]')"
                           ".getBoundingClientRect().height")
    assert height == 0
    assert errors == []


def test_dragging_crank_radius_repaints_the_live_map(shown):
    viewer, page, errors = shown
    viewer.room.propose(viewer.room.design.replace(crank_radius_mm=1.5), source="test")
    wait_for(lambda: viewer.map_panel.map.base.crank_radius_mm == 1.5, timeout=WAIT_S,
             what="the map of crank radius 1.5")
    uuid = viewer.gui.params["crank_radius_mm"]._impl.uuid
    slider = page.locator(f'[id="{uuid}"]')
    slider.scroll_into_view_if_needed()
    thumb = page.locator(f'[id="{uuid}"] [role="slider"]').bounding_box()
    image = page.locator("img.flaplab-map")
    seen = [image.get_attribute("src")]
    x0, y0 = thumb["x"] + thumb["width"] / 2, thumb["y"] + thumb["height"] / 2
    page.mouse.move(x0, y0)
    page.mouse.down()
    try:
        for i in range(1, 7):               # leftwards: 1.5 mm down towards 0.6 mm
            page.mouse.move(x0 - 4 * i, y0, steps=3)
            page.wait_for_timeout(400)
            src = image.get_attribute("src")
            if src != seen[-1]:
                seen.append(src)
            keep_screenshot(page, f"live-drag-{i}.png")
    finally:
        page.mouse.up()
    assert len(seen) >= 3, "the map repainted fewer than twice during the drag"
    radius = viewer.room.design.crank_radius_mm
    assert radius < 1.5
    wait_for(lambda: viewer.map_panel.map.base.crank_radius_mm == radius, timeout=WAIT_S,
             what="the map of the last dragged value")
    # The pictures differ: the rejected region moves as the crank radius shrinks.
    first, last = (np.asarray(Image.open(io.BytesIO(_png(s))).convert("RGB"), int)
                   for s in (seen[0], image.get_attribute("src")))
    assert (np.abs(first - last).sum(axis=2) > 0).mean() > 0.02
    assert errors == []


def _png(uri: str) -> bytes:
    import base64
    return base64.b64decode(re.sub(r"^data:image/png;base64,", "", uri))
