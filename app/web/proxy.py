"""The viewer's websocket, proxied to the internal viser port so one public port suffices.

viser's page at /viewer/ derives its websocket URL from its own address: ws://<host>/viewer.
This endpoint accepts that socket, opens one to ws://127.0.0.1:<viewer_port> offering the same
`viser-v<version>` subprotocol, and then copies frames both ways (binary and text) until either
side closes; the other side is then closed too. A socket whose Origin is another site is
refused at the handshake (HTTP 403), so a foreign web page cannot drive the shared design
through a visitor's browser. If the viewer is down, the socket is accepted and closed with
1011 (viser's page then retries).

Review mode (`app.web.review`): a socket without the editor cookie (or bearer token) is
read-only. Its browser's messages pass only if `viser_wire.allowed_read_only` says so (camera
and replies); a dropped GUI update is answered, to that browser only, with the server's
current state of the element (`ReviewGate.state_of`), and the gate's refusal listeners run.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from urllib.parse import urlsplit

import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from websockets.asyncio.client import ClientConnection, connect

from .review import Refusal, ReviewGate
from .viser_wire import (
    allowed_read_only,
    gui_update_frame,
    read_client_message,
    screen_client_message,
)

VIEWER_SOCKET_PATH = "/viewer"
MAX_MESSAGE_BYTES = 64 * 1024 * 1024   # viser allows 50 MB messages
log = logging.getLogger(__name__)


def same_origin(ws: WebSocket) -> bool:
    """True when the browser sent no Origin or its host is the one it connected to."""
    origin = ws.headers.get("origin")
    if origin is None:
        return True
    return urlsplit(origin).netloc.lower() == ws.headers.get("host", "").lower()


async def viewer_socket(ws: WebSocket) -> None:
    """Proxy one browser's viser websocket to the viewer's internal port."""
    if not same_origin(ws):
        await ws.close(code=1008, reason="cross-origin viewer connections are refused")
        return
    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
    url = f"ws://127.0.0.1:{ws.app.state.viewer_port}"
    try:
        upstream = await connect(url, subprotocols=offered or None, compression=None,
                                 max_size=MAX_MESSAGE_BYTES, open_timeout=5)
    except (OSError, asyncio.TimeoutError, websockets.WebSocketException) as err:
        log.warning("viewer unreachable at %s: %s", url, err)
        await ws.accept(subprotocol=offered[0] if offered else None)
        await ws.close(code=1011, reason="viewer unavailable")
        return
    review: ReviewGate = ws.app.state.review
    gate = None if review.is_editor(ws.cookies, ws.headers) else review
    async with upstream:
        await ws.accept(subprotocol=upstream.subprotocol)
        await _pump_both(ws, upstream, gate)


async def _pump_both(ws: WebSocket, upstream: ClientConnection,
                     read_only: ReviewGate | None) -> None:
    """Copy frames both ways; with a `read_only` gate, filter the browser's frames."""
    lock = asyncio.Lock()   # the pump and a re-sync may both send to the browser
    tasks = [asyncio.create_task(_browser_to_viser(ws, upstream, read_only, lock)),
             asyncio.create_task(_viser_to_browser(upstream, ws, lock))]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        with contextlib.suppress(Exception):
            await ws.close()


async def _browser_to_viser(ws: WebSocket, upstream: ClientConnection,
                            read_only: ReviewGate | None, lock: asyncio.Lock) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            data = data if data is not None else message.get("text", "")
            if not screen_client_message(data, ws.app.state.review.state_of):
                continue   # malformed: viser would log a traceback (one line logged instead)
            if read_only is not None and not await _admit(data, ws, read_only, lock):
                continue
            await upstream.send(data)


async def _admit(data: bytes | str, ws: WebSocket, gate: ReviewGate,
                 lock: asyncio.Lock) -> bool:
    """Whether a read-only browser's frame may pass; if not, re-sync and tell the gate."""
    decoded = read_client_message(data)
    if allowed_read_only(decoded):
        return True
    refusal = Refusal(decoded.type if decoded else "undecodable",
                      decoded.uuid if decoded else None, decoded.updates if decoded else {})
    if refusal.uuid is not None and refusal.message_type == "GuiUpdateMessage":
        state = await asyncio.to_thread(gate.state_of, refusal.uuid)
        if state:
            async with lock:
                await ws.send_bytes(gui_update_frame(refusal.uuid, state))
    await asyncio.to_thread(gate.refused, refusal)
    return False


async def _viser_to_browser(upstream: ClientConnection, ws: WebSocket,
                            lock: asyncio.Lock) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        async for data in upstream:
            async with lock:
                if isinstance(data, bytes):
                    await ws.send_bytes(data)
                else:
                    await ws.send_text(data)


def build_router() -> APIRouter:
    router = APIRouter()
    router.add_api_websocket_route(VIEWER_SOCKET_PATH, viewer_socket)
    return router
