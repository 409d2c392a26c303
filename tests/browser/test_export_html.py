"""The exported HTML cycle in a real browser, from file:// with no server: it renders the
mechanism and plays (Chromium, software WebGL)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from app.kinematics import PRESETS
from app.turn_recorder import cycle_html

pytestmark = pytest.mark.browser
WAIT_MS = 30_000


def canvas_pixels(page) -> np.ndarray:
    """The canvas as RGB pixels (a page screenshot clipped to it: an element screenshot
    waits for the animation to hold still, which it never does)."""
    canvas = page.locator("canvas").first
    canvas.wait_for(state="visible", timeout=WAIT_MS)
    png = page.screenshot(clip=canvas.bounding_box())
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)


def _coloured_share(pixels: np.ndarray) -> float:
    return float((np.linalg.norm(pixels - 255.0, axis=2) > 60).mean())


def _rendered_canvas(page, at_least: float = 0.02) -> np.ndarray:
    """The canvas once the scene has streamed in (the file's scene loads after the page)."""
    pixels = canvas_pixels(page)
    for _ in range(40):
        if _coloured_share(pixels) > at_least:
            break
        page.wait_for_timeout(500)
        pixels = canvas_pixels(page)
    return pixels


def test_exported_cycle_plays_offline_and_shows_the_mechanism(chromium, tmp_path):
    path = tmp_path / "flaplab-cycle.html"
    path.write_text(cycle_html(PRESETS["paper-prototype"], seconds=2.0))
    page = chromium.new_page()
    page.set_viewport_size({"width": 640, "height": 480})   # software WebGL: keep it small
    remote: list[str] = []
    errors: list[str] = []
    page.on("request", lambda r: remote.append(r.url)
            if not r.url.startswith(("file:", "data:", "blob:")) else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(path.as_uri(), wait_until="load")
        page.wait_for_function("() => document.querySelector('canvas') !== null",
                               timeout=WAIT_MS)
        first = _rendered_canvas(page)
        page.wait_for_timeout(700)                # about a third of the slowed turn later
        later = canvas_pixels(page)
    finally:
        page.close()
    assert _coloured_share(first) > 0.02, "blank canvas"
    r, g, b = first[..., 0], first[..., 1], first[..., 2]
    assert ((r > 180) & (g > 90) & (g < 190) & (b < 110)).sum() > 20, "no orange crank"
    moved = np.abs(later - first).max(axis=2) > 40
    assert moved.sum() > 50, "the mechanism does not move"
    assert remote == [] and errors == []
