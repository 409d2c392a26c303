"""The security headers of every response of the public port.

- `Content-Security-Policy`: a response that sets none gets `DEFAULT_POLICY` (the lab's small
  pages: scripts from the lab only, plus the one inline line of the share page, by hash);
  the viewer page sets `VIEWER_POLICY` (`app.web.pages`), the API docs their own
  (`app.web.docs`). Every policy says `frame-ancestors 'self'` (added where missing): the
  lab's own pages may embed the viewer, other origins may not.
- `X-Frame-Options: SAMEORIGIN` (the same rule, for browsers without frame-ancestors),
  `X-Content-Type-Options: nosniff`, `Referrer-Policy: same-origin` (a room's address, which
  is its invitation, never leaves in a Referer to another site).

`VIEWER_POLICY` is what viser 1.1.1's client needs, measured in Chromium with every GUI
element the lab uses (tests/browser/test_crafted_link_browser.py fails on any violation):
its script and wasm from the lab (`'wasm-unsafe-eval'` compiles its zstd decoder; no
`'unsafe-eval'`, so viser's `RunJavascriptMessage` cannot run; inline handlers only those
the viewer declares, by hash: `viewer_policy`), inline styles (Mantine and
the lab's HTML widgets set them), images and workers from data: and blob: URLs that the client
makes itself, and sockets and fetches to the lab only. No `'unsafe-inline'` script: HTML in a
widget cannot run an `onerror=` handler.
"""

from __future__ import annotations

import base64
import hashlib

from .. import guarded_viser
from .html import post_page
from .limits import ASGIApp, Message, Receive, Scope, Send

FRAME_ANCESTORS = "frame-ancestors 'self'"


def _inline_script_hash() -> str:
    """The CSP hash of the share page's one inline script (it submits its form)."""
    page = post_page("", [], "/", "").body.decode()
    script = page.split("<script>", 1)[1].split("</script>", 1)[0]
    return "'sha256-" + base64.b64encode(hashlib.sha256(script.encode()).digest()).decode() + "'"


DEFAULT_POLICY = "; ".join([
    "default-src 'self'", f"script-src 'self' {_inline_script_hash()}",
    "style-src 'self' 'unsafe-inline'", "img-src 'self' data:", "object-src 'none'",
    "base-uri 'none'", "form-action 'self'", FRAME_ANCESTORS])
VIEWER_POLICY = "; ".join([
    "default-src 'self'", "script-src 'self' 'wasm-unsafe-eval'",
    "style-src 'self' 'unsafe-inline'", "img-src 'self' data: blob:", "font-src 'self' data:",
    "connect-src 'self' data: blob:", "worker-src 'self' blob: data:", "object-src 'none'",
    "base-uri 'none'", "form-action 'self'", FRAME_ANCESTORS])


def viewer_policy() -> str:
    """`VIEWER_POLICY`, allowing also the inline handlers the viewer declared (the map's,
    `app.guarded_viser.allow_page_handler`) by their hash, and no other."""
    hashes = guarded_viser.page_handler_hashes()
    if not hashes:
        return VIEWER_POLICY
    allowed = "script-src 'self' 'wasm-unsafe-eval' 'unsafe-hashes' " + " ".join(hashes)
    return VIEWER_POLICY.replace("script-src 'self' 'wasm-unsafe-eval'", allowed, 1)


FIXED_HEADERS = ((b"x-frame-options", b"SAMEORIGIN"), (b"x-content-type-options", b"nosniff"),
                 (b"referrer-policy", b"same-origin"))
_CSP = b"content-security-policy"


def with_headers(headers: list[tuple[bytes, bytes]]) -> list[tuple[bytes, bytes]]:
    """A response's headers with the security headers (an existing policy gets
    frame-ancestors if it lacks it)."""
    names = {name.lower() for name, _ in headers}
    out = []
    for name, value in headers:
        if name.lower() == _CSP and b"frame-ancestors" not in value:
            value = value + b"; " + FRAME_ANCESTORS.encode()
        out.append((name, value))
    if _CSP not in names:
        out.append((_CSP, DEFAULT_POLICY.encode()))
    out.extend((name, value) for name, value in FIXED_HEADERS if name not in names)
    return out


class SecurityHeaders:
    """Pure ASGI middleware: the headers above on every HTTP response (and websocket
    denial responses)."""

    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] in ("http.response.start", "websocket.http.response.start"):
                message = {**message, "headers": with_headers(list(message.get("headers", [])))}
            await send(message)

        await self.app(scope, receive, send_with_headers)
