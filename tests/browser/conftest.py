"""Fixtures for the real-browser tests: Debian's Chromium through Playwright, and a lab.

The browser is required: a missing /usr/bin/chromium fails these tests, it never skips them.
Rendering is software WebGL (SwiftShader, about 9 fps at 1280x800), so pages are small.
Pages open the lab as a person would, through the one public port (the viewers' own servers
take no other connection).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator

import pytest
from browser_helpers import open_lab
from web_helpers import Lab, running_lab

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
def playwright_session():
    if not os.path.exists(CHROMIUM):
        pytest.fail(f"Chromium not found at {CHROMIUM}: install it (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        yield pw


@pytest.fixture(scope="session")
def chromium(playwright_session, browser_context_dir: str):
    """A persistent Chromium context (fresh user-data dir) for the whole session."""
    context = playwright_session.chromium.launch_persistent_context(
        browser_context_dir, executable_path=CHROMIUM, args=CHROMIUM_ARGS,
        headless=True, viewport=VIEWPORT)
    try:
        yield context
    finally:
        context.close()


@pytest.fixture(scope="session")
def browser(playwright_session):
    """A Chromium browser for tests that need separate contexts (separate people)."""
    launched = playwright_session.chromium.launch(executable_path=CHROMIUM,
                                                  args=CHROMIUM_ARGS, headless=True)
    try:
        yield launched
    finally:
        launched.close()


@pytest.fixture
def new_context(browser):
    """new_context() -> a fresh browser context (no shared cookies), closed after the test."""
    contexts = []

    def _new():
        contexts.append(browser.new_context(viewport=VIEWPORT))
        return contexts[-1]

    yield _new
    for context in contexts:
        context.close()


@pytest.fixture
def lab() -> Iterator[Lab]:
    """The whole lab on a free loopback port (a real viewer per room)."""
    with running_lab() as site:
        yield site


@pytest.fixture
def viewer(lab: Lab) -> Viewer:
    """The viewer of a fresh room on the paper prototype."""
    return lab.rooms.create().face


@pytest.fixture
def page_errors():
    """Collects console errors and page errors of every page opened with `open_page`."""
    return []


@pytest.fixture
def open_page(chromium, lab: Lab, viewer: Viewer, page_errors: list[str]):
    """open_page() -> a Playwright page in `viewer`'s room, with the GUI loaded."""
    pages = []

    def _open():
        pages.append(open_lab(chromium, lab.room_url(viewer.room), page_errors,
                              _dom_id(viewer.gui.params["crank_radius_mm"])))
        return pages[-1]

    yield _open
    for page in pages:
        page.close()
