"""/docs and /redoc in a real browser with no network: only the test server answers.

Every request to another host is aborted (Playwright route interception) and recorded, so the
pages must come up, interactive, from the app's own assets, and must not even try elsewhere.
Set FLAPLAB_SCREENSHOTS=DIR to keep a screenshot of each page.
"""

from __future__ import annotations

import re
from urllib.parse import urlsplit

import pytest
from browser_helpers import keep_screenshot
from web_helpers import serving

from app.rooms import Room
from app.web import create_app

pytestmark = pytest.mark.browser
WAIT_MS = 30_000


@pytest.fixture(scope="module")
def host():
    with serving(create_app(Room())) as address:
        yield address


@pytest.fixture
def offline_page(chromium, host):
    """A page on which anything but `host` is unreachable; yields (page, foreign requests,
    page errors, what the page's Content-Security-Policy refused)."""
    page = chromium.new_page()
    foreign: list[str] = []
    errors: list[str] = []
    refused: list[str] = []

    def only_the_test_server(route):
        if urlsplit(route.request.url).netloc == host:
            route.continue_()
        else:
            foreign.append(route.request.url)
            route.abort("internetdisconnected")

    page.route("**/*", only_the_test_server)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: console_error(m, errors, refused))
    yield page, foreign, errors, refused
    page.close()


def console_error(message, errors: list[str], refused: list[str]) -> None:
    if message.type != "error":
        return
    blocked = re.match(r"Loading the \w+ '([^']+)' violates .*Content Security Policy",
                       message.text)
    if blocked:
        refused.append(blocked.group(1))
    else:
        errors.append(message.text)


def test_swagger_ui_is_interactive_offline(offline_page, host):
    page, foreign, errors, refused = offline_page
    page.goto(f"http://{host}/docs", wait_until="load")
    health = page.locator(".opblock-get", has=page.locator('[data-path="/api/health"]'))
    health.wait_for(timeout=WAIT_MS)
    operations = page.locator(".opblock").count()
    # The error body in the API description is a markdown code span, rendered as <code>.
    description = page.locator(".information-container .renderedMarkdown")
    assert '{"reason", "message", "parameter"}' in description.locator("code").all_inner_texts()
    assert "`" not in description.inner_text()
    # Interactive: open GET /api/health, try it out, execute, read the live response.
    health.locator(".opblock-summary").click()
    health.get_by_role("button", name="Try it out").click()
    health.get_by_role("button", name="Execute").click()
    body = health.locator(".live-responses-table .response-col_description pre").first
    body.wait_for(timeout=WAIT_MS)
    assert '"status": "ok"' in body.inner_text()
    body.scroll_into_view_if_needed()
    keep_screenshot(page, "docs-swagger.png")
    assert operations >= 15
    assert foreign == [] and errors == [] and refused == []


def test_redoc_renders_offline(offline_page, host):
    page, foreign, errors, refused = offline_page
    page.goto(f"http://{host}/redoc", wait_until="load")
    title = page.locator(".api-info h1")
    title.wait_for(timeout=WAIT_MS)
    assert title.inner_text().startswith("FlapLab")
    assert '{"reason", "message", "parameter"}' in page.locator(".api-info code").all_inner_texts()
    keep_screenshot(page, "docs-redoc.png")
    # ReDoc's sidebar asks Redocly's CDN for its logo; the page's policy refuses it before any
    # request leaves (the logo hides itself), and nothing else is refused.
    assert foreign == [] and errors == []
    assert {urlsplit(url).netloc for url in refused} <= {"cdn.redoc.ly"}
