"""/docs and /redoc work without a network: every asset they load is served by the app itself."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest

from app.web.docs import ASSETS_URL, CONTENT_SECURITY_POLICY

#: page -> what its assets must include (the UI's own script).
PAGES = {"/docs": "swagger-ui-bundle.js", "/redoc": "redoc.standalone.js"}


class References(HTMLParser):
    """Every URL a page makes the browser load: src, href and ReDoc's spec-url attributes."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.urls += [v for k, v in attrs if k in ("src", "href", "spec-url") and v]


def references(page: str) -> list[str]:
    parser = References()
    parser.feed(page)
    # Swagger UI's configuration script names the schema: `url: '/openapi.json'`.
    return parser.urls + re.findall(r"\burl:\s*'([^']*)'", page)


@pytest.mark.parametrize("path, script", PAGES.items())
def test_docs_pages_reference_only_assets_of_this_server(client, path, script):
    page = client.get(path)
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    assert page.headers["content-security-policy"] == \
        CONTENT_SECURITY_POLICY + "; frame-ancestors 'self'"   # app.web.headers adds it
    urls = references(page.text)
    assert f"{ASSETS_URL}/{script}" in urls and "/openapi.json" in urls
    assert not re.search(r"https?:|//[a-z]", page.text), "the page names another host"
    for url in urls:
        assert url.startswith("/") and not url.startswith("//"), url
        served = client.get(url)
        assert served.status_code == 200, url
        assert len(served.content) > 100, url


def test_docs_assets_are_the_real_user_interfaces(client):
    swagger = client.get(f"{ASSETS_URL}/swagger-ui-bundle.js")
    assert "javascript" in swagger.headers["content-type"]
    assert len(swagger.content) > 500_000 and b"SwaggerUIBundle" in swagger.content
    assert "text/css" in client.get(f"{ASSETS_URL}/swagger-ui.css").headers["content-type"]
    assert len(client.get(f"{ASSETS_URL}/redoc.standalone.js").content) > 500_000


def test_the_policy_allows_this_server_only():
    sources = CONTENT_SECURITY_POLICY.split()
    assert sources[:2] == ["default-src", "'self'"] and not any("." in s for s in sources)


def test_swagger_ui_sends_nothing_to_the_online_validator(client):
    assert '"validatorUrl": null' in client.get("/docs").text


def test_the_offline_fallback_is_gone(client):
    assert client.get("/static/docs-fallback.js").status_code == 404


def test_descriptions_are_markdown_in_the_schema(client):
    """Swagger UI and ReDoc render markdown: the API's description uses code spans for its
    error body, which the browser test sees rendered."""
    info = client.get("/openapi.json").json()["info"]
    assert '`{"reason", "message", "parameter"}`' in info["description"]
