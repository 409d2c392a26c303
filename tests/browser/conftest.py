"""Fixtures for the real-browser tests: Debian's Chromium through Playwright, and a viewer.

The browser is required: a missing /usr/bin/chromium fails these tests, it never skips them.
Rendering is software WebGL (SwiftShader, about 9 fps at 1280x800), so pages are small.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator

import pytest

from app.viewer import Viewer

CHROMIUM = os.environ.get("FLAPLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 1100, "height": 700}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    here = os.path.dirname(__file__)
    for item in items:
        if str(item.fspath).startswith(here):
            item.add_marker(pytest.mark.browser)


def _dom_id(handle) -> str:
    """The DOM id viser gives a GUI element (its uuid; viser has no public accessor)."""
    return handle._impl.uuid


@pytest.fixture
def dom_id():
    """dom_id(handle) -> the element id of a GUI handle in the page."""
    return _dom_id


@pytest.fixture(scope="session")
def browser_context_dir() -> Iterator[str]:
    with tempfile.TemporaryDirectory(prefix="flaplab-chromium-") as path:
        yield path


@pytest.fixture(scope="session")
def chromium(browser_context_dir: str):
    """A persistent Chromium context (fresh user-data dir) for the whole session."""
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"Chromium not found at {CHROMIUM}: install it (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            browser_context_dir, executable_path=CHROMIUM, args=CHROMIUM_ARGS,
            headless=True, viewport=VIEWPORT)
        try:
            yield context
        finally:
            context.close()


@pytest.fixture(scope="session")
def viewer_page(chromium):
    """viewer_page(viewer, errors) -> a new page showing `viewer` with its GUI loaded;
    console errors and page errors are appended to `errors`."""
    def _open(viewer: Viewer, errors: list[str]):
        page = chromium.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"http://127.0.0.1:{viewer.port}/", wait_until="domcontentloaded")
        page.wait_for_selector(f'[id="{_dom_id(viewer.gui.params["crank_radius_mm"])}"]',
                               state="attached", timeout=30_000)
        return page
    return _open


@pytest.fixture
def page_errors():
    """Collects console errors and page errors of every page opened with `open_page`."""
    return []


@pytest.fixture
def open_page(viewer_page, viewer: Viewer, page_errors: list[str]):
    """open_page() -> a Playwright page showing `viewer`, with the GUI loaded."""
    pages = []

    def _open():
        page = viewer_page(viewer, page_errors)
        pages.append(page)
        return page

    yield _open
    for page in pages:
        page.close()
