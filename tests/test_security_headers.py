"""The security headers of every response, and viser's client served as files under a policy
without inline scripts (app.web.headers, app.web.viser_client)."""

from __future__ import annotations

import base64
import hashlib
import re

import pytest
import viser
from fastapi.testclient import TestClient

from app.rooms import new_room_id
from app.web.headers import DEFAULT_POLICY, VIEWER_POLICY, viewer_policy
from app.web.viser_client import CLIENT_PATCHES, FOREIGN_SOURCE_QUERIES, client_files

PATHS = ["/", "/about", "/api/health", "/api/design", "/api/nothing", "/static/style.css",
         "/docs", "/favicon.ico", "/share?crank_radius_mm=abc"]


def directives(policy: str) -> dict[str, set[str]]:
    return {d.split()[0]: set(d.split()[1:]) for d in policy.split(";") if d.strip()}


@pytest.fixture
def client(lab_client) -> TestClient:
    return lab_client


@pytest.mark.parametrize("path", PATHS)
def test_every_response_carries_the_security_headers(client, path):
    response = client.get(path, follow_redirects=False)
    assert response.headers["x-content-type-options"] == "nosniff"
    assert response.headers["x-frame-options"] == "SAMEORIGIN"
    assert response.headers["referrer-policy"] == "same-origin"
    policy = directives(response.headers["content-security-policy"])
    assert policy["frame-ancestors"] == {"'self'"}


def test_a_refused_host_still_gets_the_headers(client):
    response = client.get("/", headers={"Host": "evil.example"})
    assert response.status_code == 400 and response.headers["x-frame-options"] == "SAMEORIGIN"


def test_the_viewer_page_allows_only_the_labs_own_scripts_and_sockets(client):
    page = client.get(f"/r/{new_room_id()}/")
    import app.viewer.mapscript  # noqa: F401  (the viewer declares the map's handler)

    assert page.headers["content-security-policy"] == viewer_policy() != VIEWER_POLICY
    policy = directives(viewer_policy())
    # No inline script, no eval: inline handlers only the viewer's own, by hash.
    assert {"'self'", "'wasm-unsafe-eval'", "'unsafe-hashes'"} <= policy["script-src"]
    hashes = policy["script-src"] - {"'self'", "'wasm-unsafe-eval'", "'unsafe-hashes'"}
    assert hashes and all(h.startswith("'sha256-") for h in hashes)
    assert policy["connect-src"] <= {"'self'", "data:", "blob:"}      # no other host
    assert "<script>" not in page.text and " on" not in re.sub(r"<noscript>.*?</noscript>",
                                                                  "", page.text)
    for src in re.findall(r'(?:src|href)="(/[^"]+)"', page.text):
        assert client.get(src).status_code == 200, src


def test_the_share_page_script_is_the_one_the_policy_allows(client):
    page = client.get("/share?crank_radius_mm=1.6")
    assert page.status_code == 200
    (script,) = re.findall(r"<script>(.*?)</script>", page.text, re.S)
    digest = base64.b64encode(hashlib.sha256(script.encode()).digest()).decode()
    assert f"'sha256-{digest}'" in directives(DEFAULT_POLICY)["script-src"]
    assert "'unsafe-inline'" not in directives(DEFAULT_POLICY)["script-src"]


def test_viser_client_is_unpacked_from_the_installed_package():
    files = client_files()
    assert files.version == viser.__version__
    assert files.wasm[:4] == b"\0asm" and files.css and b"__viserZstdWasm" in files.js
    for text, patched in CLIENT_PATCHES:
        assert files.js.count(patched.encode()) == 1 and text != patched
    assert b"getAll(d7)" in files.js         # where viser reads its `websocket` parameter


def test_client_files_are_cached_by_version_and_others_are_404(client):
    version = viser.__version__
    for name, kind in [("client.js", "javascript"), ("client.css", "css"),
                       ("zstd.wasm", "wasm"), ("boot.js", "javascript")]:
        response = client.get(f"/viser-client/{version}/{name}")
        assert response.status_code == 200 and kind in response.headers["content-type"]
        assert "immutable" in response.headers["cache-control"]
    assert client.get("/viser-client/0.0.0/client.js").status_code == 404
    assert client.get(f"/viser-client/{version}/index.html").status_code == 404


def test_the_loader_strips_every_foreign_source_parameter(client):
    boot = client.get(f"/viser-client/{viser.__version__}/boot.js").text
    for name in FOREIGN_SOURCE_QUERIES:
        assert f'"{name}"' in boot
    assert boot.index("searchParams.delete") < boot.index('import(base + "client.js")')
