"""The viewer's websocket, proxied to the internal viser port so one public port suffices.

viser's page at /viewer/ derives its websocket URL from its own address: ws://<host>/viewer.
This endpoint accepts that socket, opens one to ws://127.0.0.1:<viewer_port> offering the same
`viser-v<version>` subprotocol, and then copies frames both ways (binary and text) until either
side closes; the other side is then closed too. A socket whose Origin is another site is
refused at the handshake (HTTP 403), so a foreign web page cannot drive the shared design
through a visitor's browser. If the viewer is down, the socket is accepted and closed with
1011 (viser's page then retries).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from urllib.parse import urlsplit

import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from websockets.asyncio.client import ClientConnection, connect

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
    async with upstream:
        await ws.accept(subprotocol=upstream.subprotocol)
        await _pump_both(ws, upstream)


async def _pump_both(ws: WebSocket, upstream: ClientConnection) -> None:
    tasks = [asyncio.create_task(_browser_to_viser(ws, upstream)),
             asyncio.create_task(_viser_to_browser(upstream, ws))]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        with contextlib.suppress(Exception):
            await ws.close()


async def _browser_to_viser(ws: WebSocket, upstream: ClientConnection) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed):
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))


async def _viser_to_browser(upstream: ClientConnection, ws: WebSocket) -> None:
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        async for data in upstream:
            if isinstance(data, bytes):
                await ws.send_bytes(data)
            else:
                await ws.send_text(data)


def build_router() -> APIRouter:
    router = APIRouter()
    router.add_api_websocket_route(VIEWER_SOCKET_PATH, viewer_socket)
    return router
