"""What one connection may cost the public server: body size, and time to send a request.

    config = uvicorn_config(app)            # app.server serves with it; tests do too
    uvicorn.Server(config).run(sockets=[sock])

- A request body over `MAX_BODY_BYTES` is refused with 413 before it is parsed (`BodyLimit`).
- A request's head (request line and headers) must arrive within `HEADER_TIMEOUT_S` of the
  connection opening, or of its first byte on a kept-alive connection; otherwise the
  connection is closed (with 408 if some of it had arrived): `TimedH11Protocol`. A slow-loris
  client that trickles headers, or a half-open connection that never sends, is dropped.
- A request's body must arrive within `BODY_TIMEOUT_S` of the app asking for it, or the answer
  is 408 `request-timeout` and the connection is closed (`BodyLimit`).
- An idle kept-alive connection is closed after `KEEP_ALIVE_S`; a viewer websocket that
  stops answering pings for `WS_PING_S` is closed by uvicorn.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

import h11
import uvicorn

from ..compat import H11Protocol, set_config_extra

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

MAX_BODY_BYTES = 64 * 1024
HEADER_TIMEOUT_S = 10.0
BODY_TIMEOUT_S = 10.0
KEEP_ALIVE_S = 5
WS_PING_S = 20.0
WS_MAX_BYTES = 64 * 1024       # a viewer page sends small frames (app.web.proxy); larger: 1009


def error_bytes(reason: str, message: str) -> bytes:
    return json.dumps({"reason": reason, "message": message, "parameter": None}).encode()


def uvicorn_config(app: ASGIApp, header_timeout_s: float = HEADER_TIMEOUT_S,
                   **overrides: Any) -> uvicorn.Config:
    """uvicorn's settings for the public port: the timeouts above, quiet logs.

    Args:
        app: the ASGI app (`app.web.create_app(...)`).
        header_timeout_s: time for a request's head to arrive.
        overrides: any other `uvicorn.Config` argument.
    """
    settings: dict[str, Any] = {
        "log_level": "warning", "timeout_keep_alive": KEEP_ALIVE_S, "ws_max_size": WS_MAX_BYTES,
        "ws_ping_interval": WS_PING_S, "ws_ping_timeout": WS_PING_S, **overrides}
    config = uvicorn.Config(app, http=TimedH11Protocol, **settings)
    set_config_extra(config, "header_timeout_s", header_timeout_s)   # read by TimedH11Protocol
    return config


class TimedH11Protocol(H11Protocol):
    """uvicorn's HTTP/1.1 protocol with a deadline for each request's head.

    uvicorn starts no timer on a new connection, and its keep-alive timer stops at the first
    byte of the next request, so a client that sends nothing, or a few header bytes now and
    then, holds the connection (and its memory) forever. Here the head of every request must
    be complete within `header_timeout_s`, counted from the connection (or, on a kept-alive
    one, from the request's first byte).
    """

    def __init__(self, config: uvicorn.Config, *args: Any, **kwargs: Any):
        super().__init__(config, *args, **kwargs)
        self.header_timeout_s = getattr(config, "header_timeout_s", HEADER_TIMEOUT_S)
        self._head_timer: asyncio.TimerHandle | None = None
        self._head_bytes = 0

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._watch_head(0)

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        self._watch_head(len(data))

    def connection_lost(self, exc: Exception | None) -> None:
        self._stop_head_timer()
        super().connection_lost(exc)

    def _watch_head(self, received: int) -> None:
        """Time the head while h11 still waits for one; stop once it has arrived."""
        waiting = self.conn.their_state is h11.IDLE and not self.transport.is_closing()
        if not waiting:
            self._stop_head_timer()
            self._head_bytes = 0
            return
        self._head_bytes += received
        if self._head_timer is None and (received or self._head_bytes == 0):
            self._head_timer = self.loop.call_later(self.header_timeout_s, self._head_late)

    def _stop_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_late(self) -> None:
        self._head_timer = None
        if self.transport.is_closing() or self.conn.their_state is not h11.IDLE:
            return
        if self._head_bytes:     # a partial request: say why before closing
            body = error_bytes("request-timeout", "The request's headers did not arrive "
                               f"within {self.header_timeout_s:g} s.")
            self.transport.write(b"HTTP/1.1 408 Request Timeout\r\ncontent-type: "
                                 b"application/json\r\nconnection: close\r\ncontent-length: "
                                 + str(len(body)).encode() + b"\r\n\r\n" + body)
        self.transport.close()


class BodyLimit:
    """Pure ASGI middleware: buffer at most `limit` bytes of an HTTP body, else answer 413;
    a body that takes longer than `timeout_s` to arrive is answered 408.

    A declared Content-Length over the limit is refused without reading; a chunked body is
    counted as it arrives. The buffered body is replayed to the app unchanged.
    """

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES,
                 timeout_s: float = BODY_TIMEOUT_S):
        self.app = app
        self.limit = limit
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self._declared_length(scope) > self.limit:
            await self._refuse(send, 413, "body-too-large",
                               f"The request body is larger than {self.limit // 1024} KiB.")
            return
        try:
            body = await asyncio.wait_for(self._read(receive), self.timeout_s)
        except asyncio.TimeoutError:
            await self._refuse(send, 408, "request-timeout", "The request body did not "
                               f"arrive within {self.timeout_s:g} s.")
            return
        if body is None:
            await self._refuse(send, 413, "body-too-large",
                               f"The request body is larger than {self.limit // 1024} KiB.")
            return
        await self.app(scope, _replay(body, receive), send)

    async def _read(self, receive: Receive) -> bytes | None:
        """The whole body (None when over the limit); what arrived before a disconnect."""
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                break  # disconnect: let the app see it
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.limit:
                return None
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        return b"".join(chunks)

    @staticmethod
    def _declared_length(scope: Scope) -> int:
        for key, value in scope.get("headers", ()):
            if key == b"content-length":
                try:
                    return int(value)
                except ValueError:
                    return 0
        return 0

    @staticmethod
    async def _refuse(send: Send, status: int, reason: str, message: str) -> None:
        body = error_bytes(reason, message)
        await send({"type": "http.response.start", "status": status, "headers": [
            (b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
            (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def _replay(body: bytes, receive: Receive) -> Receive:
    """A `receive` that yields the buffered body once, then defers to the real one."""
    sent = False

    async def replayed() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replayed
