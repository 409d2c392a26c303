"""A crafted link cannot take over a review (issue 20, point 1), in a real browser.

The attack: the presenter of a review room opens `/r/<id>/?websocket=ws://<another viser>`.
Before, viser's page connected to that server and rendered its GUI inside the lab's origin;
its HTML widget's `<img onerror=...>` then PUT a new design with the presenter's editor
cookie. Here the other server is a real viser server on loopback carrying that widget.
Now: the lab redirects the link to the plain room address, its page strips the parameter
itself, and the page's Content-Security-Policy refuses any foreign socket and every inline
handler, so the design stays and the other server sees no connection.
"""

from __future__ import annotations

import contextlib
import io
import socket
from collections.abc import Iterator

import pytest
import viser
from browser_helpers import open_lab
from web_helpers import EDITOR_TOKEN, Lab, running_lab, wait_for

from app.web.review import editor_cookie

pytestmark = pytest.mark.browser

#: Collects every CSP violation of a page into window.__violations.
RECORD_VIOLATIONS = """
window.__violations = [];
document.addEventListener("securitypolicyviolation", (e) => window.__violations.push(
  {directive: e.effectiveDirective, blocked: e.blockedURI, source: e.sourceFile}));
"""


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture
def review_lab() -> Iterator[Lab]:
    with running_lab(review=True) as lab:
        yield lab


@pytest.fixture
def foreign_viser(review_lab: Lab) -> Iterator[tuple[viser.ViserServer, int]]:
    """Another viser server on loopback whose GUI holds the attack: an HTML widget whose
    image handler PUTs a new design into the presenter's room."""
    port = _free_port()
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    room = review_lab.rooms.default
    put = (f"fetch('/api/rooms/{room.id}/design',{{method:'PUT',headers:{{'content-type':"
           "'application/json'}},body:JSON.stringify({crank_radius_mm:2.5})});"
           "window.__pwned=true")
    server.gui.add_html(f'<img src="/nothing.png" onerror="{put}">')
    try:
        yield server, port
    finally:
        server.stop()


def _own_sockets_only(urls: list[str], lab: Lab) -> bool:
    return all(url.startswith(f"ws://{lab.host}/") for url in urls)


def test_a_crafted_link_changes_nothing_and_opens_no_foreign_socket(browser, review_lab,
                                                                    foreign_viser):
    lab, (other, port) = review_lab, foreign_viser
    room = lab.rooms.default
    start, errors, sockets = room.design, [], []
    context = browser.new_context()
    try:
        context.add_init_script(RECORD_VIOLATIONS)
        open_lab(context, f"{lab.room_url(room)}?editor={EDITOR_TOKEN}", errors).close()
        (cookie,) = [c for c in context.cookies() if c["name"] == editor_cookie(room.id)]
        assert cookie["path"] == f"/r/{room.id}" and cookie["httpOnly"]
        assert cookie["sameSite"] == "Strict"

        page = context.new_page()
        page.on("websocket", lambda ws: sockets.append(ws.url))
        page.goto(f"{lab.room_url(room)}?websocket=ws://127.0.0.1:{port}",
                  wait_until="domcontentloaded")
        page.wait_for_selector('[role="slider"]', state="attached", timeout=30_000)
        assert f"websocket=ws://127.0.0.1:{port}" not in page.url
        wait_for(lambda: sockets, "the page's own socket")
        assert _own_sockets_only(sockets, lab), sockets

        # Even a script of the page itself could not reach the other server or run a handler
        # from HTML: the policy refuses both.
        page.evaluate(f"""() => {{
            try {{ new WebSocket("ws://127.0.0.1:{port}/"); }} catch (e) {{}}
            const div = document.createElement("div");
            div.innerHTML = '<img src="/nothing.png" onerror="window.__pwned=true">';
            document.body.appendChild(div);
        }}""")
        wait_for(lambda: any(v["directive"] == "connect-src"
                             for v in page.evaluate("window.__violations")),
                 "the policy to refuse the foreign socket")
        wait_for(lambda: any(v["directive"] == "script-src-attr"
                             for v in page.evaluate("window.__violations")),
                 "the policy to refuse the inline handler")
        assert page.evaluate("window.__pwned === undefined")
        assert len(other.get_clients()) == 0
        assert room.design == start and room.snapshot.generation == 0
    finally:
        context.close()


def test_the_viewer_page_runs_under_its_policy(browser):
    """Every GUI element of the lab renders under the viewer's policy, the map's declared
    inline handler runs (its read-out under the pointer): the only violation is viser's
    splat sorter asking for eval at load (FlapLab shows no splats)."""
    errors = []
    with running_lab() as lab:
        viewer = lab.rooms.create().face
        viewer.gui.playing.value = False
        context = browser.new_context()
        try:
            context.add_init_script(RECORD_VIOLATIONS)
            page = open_lab(context, lab.room_url(viewer.room), errors)
            for name in ("Forces", "Analysis", "Plots", "Map"):     # every panel shown once
                page.get_by_role("tab", name=name).click()
                page.wait_for_timeout(300)
            page.get_by_role("button", name="Compute map").click()
            image = page.locator("img.flaplab-map")
            image.wait_for(state="visible", timeout=60_000)
            image.hover()
            page.locator(".flaplab-map-tip").wait_for(state="visible", timeout=10_000)
            violations = page.evaluate("window.__violations")
            assert [v for v in violations if v["blocked"] != "eval"] == [], violations
            assert all(v["source"].endswith("/client.js") for v in violations), violations
            assert errors == [], errors
        finally:
            context.close()
