"""HEAD answers as GET does, without the body (RFC 9110 section 9.3.2).

FastAPI's routes are declared for GET only, so HEAD on a page or an API route was 405. This
pure ASGI middleware runs a HEAD request as GET and drops the body it sends, keeping the
status and every header (Content-Length included), so a HEAD never does more than a GET.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send


class HeadAsGet:
    def __init__(self, app: ASGIApp):
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return

        async def without_body(message: Message) -> None:
            if message["type"] == "http.response.body":
                message = {**message, "body": b""}
            await send(message)

        await self.app({**scope, "method": "GET"}, receive, without_body)
