"""Helpers for the browser tests: open the lab in a page, find its room, read and move its
sliders, keep a screenshot.

Set FLAPLAB_SCREENSHOTS=DIR to keep the screenshots the tests take (`keep_screenshot`); unset,
none is written.
"""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import urlsplit

WAIT_MS = 30_000
KEY_GAP_MS = 120      # > 50 ms: viser's page sends at most one GUI update per 50 ms
#: The one environment variable naming the folder for the tests' screenshots.
SCREENSHOTS_ENV = "FLAPLAB_SCREENSHOTS"


def keep_screenshot(page, name: str) -> None:
    """Save a screenshot of `page` as DIR/name (PNG) when FLAPLAB_SCREENSHOTS=DIR is set."""
    folder = os.environ.get(SCREENSHOTS_ENV)
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(folder) / name))


def open_lab(context, url: str, errors: list[str] | None = None,
             ready_id: str | None = None):
    """A new page of `context` at `url`, once the lab's GUI is there (the element `ready_id`,
    or any slider)."""
    page = context.new_page()
    if errors is not None:
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url, wait_until="domcontentloaded")
    selector = f'[id="{ready_id}"]' if ready_id else '[role="slider"]'
    page.wait_for_selector(selector, state="attached", timeout=WAIT_MS)
    return page


def room_id_of(page) -> str:
    """The id of the room a page shows (its address is /r/<id>/)."""
    parts = urlsplit(page.url).path.strip("/").split("/")
    assert parts[0] == "r" and len(parts) == 2, page.url
    return parts[1]


def slider(page, handle):
    """The slider thumb of a GUI handle in a page."""
    return page.locator(f'[id="{handle._impl.uuid}"] [role="slider"]')


def press(page, locator, key: str, times: int) -> None:
    """Focus `locator` and press `key` `times` times, slower than viser's throttle."""
    locator.focus()
    for _ in range(times):
        page.keyboard.press(key)
        page.wait_for_timeout(KEY_GAP_MS)


def link_field(page, label: str) -> str:
    """The value of a link field of the "Share and export" folder (opened if closed), by
    its label (viser gives text inputs no id of their own)."""
    name = page.get_by_text(label, exact=True)
    if name.count() == 0:
        page.get_by_text("Share and export", exact=True).click()
        name.wait_for(state="attached", timeout=WAIT_MS)
    field = name.locator("xpath=ancestor::div[.//input][1]//input").first
    return field.input_value()
