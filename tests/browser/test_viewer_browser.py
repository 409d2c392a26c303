"""The viewer in a real browser (Debian Chromium, software WebGL, 1100x700 pages).

What a person sees: the page loads without console errors, the 3D canvas draws the mechanism,
dragging a slider in the page changes the readouts and the plotted data, and a second page
looking at the same design sees the change.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image
from web_helpers import wait_for

from app.kinematics import solve

pytestmark = pytest.mark.browser

WAIT_S = 20.0


def _canvas_png(page) -> np.ndarray:
    canvas = page.locator("canvas").first
    canvas.wait_for(state="visible", timeout=30_000)
    return np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB"), dtype=float)


def _legend_value(page, plot_title: str, series: int) -> str:
    """Hover the middle of a uPlot chart and read one series' value from its legend."""
    chart = page.locator(".uplot", has=page.get_by_text(plot_title, exact=True))
    over = chart.locator(".u-over")
    box = over.bounding_box()
    page.mouse.move(box["x"] + box["width"] * 0.25, box["y"] + box["height"] / 2)
    value = chart.locator(".u-series").nth(series).locator(".u-value")
    wait_for(lambda: value.inner_text().strip() not in ("", "--"), what="uPlot legend value")
    return value.inner_text().strip()


def test_page_draws_the_mechanism(open_page, page_errors):
    page = open_page()
    page.wait_for_timeout(1500)     # a few software-rendered frames
    pixels = _canvas_png(page)
    assert pixels.shape[0] > 200 and pixels.shape[1] > 200
    # Not blank: a white background with coloured parts gives a wide spread of colours.
    assert pixels.std() > 10.0
    background = np.array([255.0, 255.0, 255.0])
    coloured = np.linalg.norm(pixels - background, axis=2) > 60
    assert coloured.mean() > 0.02
    # The crank's orange and the frame's green are both on screen.
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    assert ((r > 180) & (g > 90) & (g < 190) & (b < 110)).sum() > 20, "no orange crank"
    assert ((g > 120) & (r < 110) & (b < 130) & (g > r + 40)).sum() > 20, "no green frame"
    assert page_errors == []


def test_slider_in_the_page_updates_readouts_plots_and_a_second_page(viewer, open_page,
                                                                    page_errors, dom_id):
    first, second = open_page(), open_page()
    handle = viewer.gui.params["crank_radius_mm"]
    title = "Flapping angle vs crank angle"
    flap_before = _legend_value(first, title, 1)
    slider = first.locator(f'[id="{dom_id(handle)}"] [role="slider"]')
    slider.focus()
    for _ in range(4):               # 4 steps of 0.05 mm; >50 ms apart (browser throttle)
        first.keyboard.press("ArrowRight")
        first.wait_for_timeout(120)
    shown = float(wait_for(lambda: slider.get_attribute("aria-valuenow"), what="slider"))
    assert shown == pytest.approx(1.7)
    wait_for(lambda: abs(viewer.room.design.crank_radius_mm - 1.7) < 1e-9,
              what="the server to receive 1.7 mm")
    expected = solve(viewer.room.design, viewer.room.samples).summary
    text = f"{expected.flap_pp_deg:.2f}°"
    for page in (first, second):
        wait_for(lambda p=page: p.get_by_text(text, exact=False).count() > 0,
                  what=f"readout {text}")
    flap_after = _legend_value(first, title, 1)
    assert flap_after != flap_before
    assert abs(float(flap_after)) > abs(float(flap_before))   # a larger swing at 1.7 mm
    other = second.locator(f'[id="{dom_id(handle)}"] [role="slider"]')
    wait_for(lambda: other.get_attribute("aria-valuenow") == slider.get_attribute(
        "aria-valuenow"), what="the second page's slider")
    assert page_errors == []
