"""The viewer websockets, each relayed to its room's internal viser server.

viser's page derives its websocket URL from its own address: the page `/r/<id>/` opens
`ws://<host>/r/<id>`. This endpoint accepts that socket, brings the browser into room <id>
(opening the room, on the start design, if it is not open: this is how a room comes into
being), opens a socket to the room's viser server through its door (`app.guarded_viser`),
offering the same `viser-v<version>` subprotocol, and copies frames both ways until either
side closes. `ws://<host>/viewer` (pages opened before rooms existed) joins the default room.

Before anything is opened, the `Doors` middleware has checked Host and Origin, and
`app.web.sockets` admits the socket (rates, caps, reclaiming idle rooms). Review rooms are
filtered by `app.web.review_gate`.

What one browser's socket may cost (the relay's own bounds):
- its first camera message (viser's page sends one as soon as it connects) must arrive
  within `first_camera_s`, else the socket is closed: it does not act like a page;
- each frame at most `MAX_FRAME_BYTES`, and at most `BYTES_PER_S` / `FRAMES_PER_S` on
  average (bursts of `BYTES_BURST` / `FRAMES_BURST`), else it is closed (1008): no buffer
  of the relay grows with what a browser sends;
- every frame is screened (`viser_wire.screen_client_message`): uploads and share-tunnel
  requests never pass, a widget's value must fit the widget;
- its GUI updates and camera messages are paced, newest-wins (`app.web.pacing.InputPacer`);
- a browser that reads nothing for `SEND_TIMEOUT_S` is closed, so frames for it do not pile
  up.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass, field

import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from websockets.asyncio.client import ClientConnection

from .. import guarded_viser
from ..rooms import Room, RoomRegistry, RoomsBusy, RoomsFull, made_here, valid_room_id
from .limits import WS_MAX_BYTES
from .pacing import CAMERA_BURST, CAMERAS_PER_S, InputPacer, TokenBucket
from .review import is_editor
from .review_gate import admit_read_only, refresh_banners, review_rewrite
from .sockets import (
    TRY_AGAIN,
    SocketBook,
    TurnedAway,
    close_reason,
    deny,
    turn_away,
    viser_subprotocols,
)
from .viser_frames import GuiRewrite, notification_frame
from .viser_wire import read_client_message, screen_client_message

ROOM_SOCKET_PATH = "/r/{room_id}"
LEGACY_SOCKET_PATH = "/viewer"
TOO_MUCH = 1008                  # websocket close code: policy violation
DEFAULT_FIRST_CAMERA_S = 10.0
MAX_FRAME_BYTES = WS_MAX_BYTES       # uvicorn already refuses larger ones (1009)
BYTES_PER_S, BYTES_BURST = 256 * 1024, 1024 * 1024
FRAMES_PER_S, FRAMES_BURST = 120.0, 240
SEND_TIMEOUT_S = 30.0
CANCEL_WAIT_S = 2.0
NOT_A_ROOM = ("This is not the address of a room of this lab: room addresses are made by the "
              "lab (open its address for a room of your own).")
REOPENED_NOTE = ("This room had closed (no browser was in it for a while): this is a new "
                 "room with the start design.")
log = logging.getLogger(__name__)


@dataclass(eq=False)
class Conn:
    """One browser's relayed socket."""

    ws: WebSocket
    room: Room
    editor: bool
    rewrite: GuiRewrite | None = None
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)   # pumps and notes both send
    noted_at: float = -1e9
    replayed: bool = False          # the browser has the GUI (viser's first frame holds it)
    last_input: float = field(default_factory=time.monotonic)
    bytes_in: TokenBucket = field(default_factory=lambda: TokenBucket(BYTES_PER_S, BYTES_BURST))
    frames_in: TokenBucket = field(
        default_factory=lambda: TokenBucket(FRAMES_PER_S, FRAMES_BURST))

    async def send(self, frame: bytes) -> None:
        async with self.lock:
            await asyncio.wait_for(self.ws.send_bytes(frame), SEND_TIMEOUT_S)

    def widget_state(self, uuid: str) -> dict | None:
        """What one of the room's GUI inputs holds and accepts (or None)."""
        face = self.room.face
        return None if face is None else guarded_viser.widget(face.address, uuid)


class _Closed(Exception):
    """The relay closes a browser's socket: `code`, `reason`."""

    def __init__(self, code: int, reason: str):
        super().__init__(reason)
        self.code, self.reason = code, reason


async def room_socket(ws: WebSocket, room_id: str) -> None:
    """Relay one browser's viser websocket to room `room_id`'s viewer."""
    await _serve(ws, room_id)


async def legacy_socket(ws: WebSocket) -> None:
    """`/viewer`: pages opened before rooms existed join the default room."""
    rooms: RoomRegistry = ws.app.state.rooms
    await _serve(ws, rooms.default.id)


async def _serve(ws: WebSocket, room_id: str) -> None:
    book: SocketBook = ws.app.state.sockets
    book.loop = asyncio.get_running_loop()
    if not book.admit():
        await deny(ws, 429, "busy", "Many viewer pages are opening at once; this page "
                   "connects again in a moment.")
        return
    try:
        if not valid_room_id(room_id) or (room_id not in ws.app.state.rooms
                                          and not made_here(room_id)):
            raise TurnedAway(1008, NOT_A_ROOM)
        reason = book.refusal(room_id) or _review_refusal(ws, room_id)
        if reason:
            raise TurnedAway(TRY_AGAIN, reason)
        book.reserve(room_id)
        try:
            await _enter(ws, room_id)
        finally:
            book.release(room_id)
    except TurnedAway as away:
        await turn_away(ws, away.code, away.reason)


def _review_refusal(ws: WebSocket, room_id: str) -> str | None:
    """In review mode rooms are opened by the presenter only, not by a socket."""
    rooms: RoomRegistry = ws.app.state.rooms
    if ws.app.state.review_mode and room_id not in rooms:
        return "This FlapLab runs a review: open the presenter's room (FlapLab's address)."
    return None


async def _enter(ws: WebSocket, room_id: str) -> None:
    """Join (or open) the room and connect to its viewer, a few sockets at a time; then
    pump until either side closes."""
    book: SocketBook = ws.app.state.sockets
    rooms: RoomRegistry = ws.app.state.rooms
    async with contextlib.AsyncExitStack() as stack:
        async with book.opening:
            room, reopened = await _join(rooms, room_id)
            stack.callback(rooms.leave, room)
            upstream = await stack.enter_async_context(await _upstream(room, ws))
            await ws.accept(subprotocol=upstream.subprotocol)
        await _run(ws, room, upstream, reopened)


async def _join(rooms: RoomRegistry, room_id: str) -> tuple[Room, bool]:
    """(room, reopened): the browser is counted in the room, which is opened if needed."""
    room = rooms.join_existing(room_id)
    if room is not None:
        return room, False
    try:
        room, _, reopened = await asyncio.to_thread(rooms.join, room_id)
    except (RoomsFull, RoomsBusy) as err:
        raise TurnedAway(TRY_AGAIN, str(err)) from None
    return room, reopened


async def _upstream(room: Room, ws: WebSocket) -> ClientConnection:
    """A websocket to the room's viser server, through its door."""
    face = room.face
    if face is None:
        raise TurnedAway(1011, "The viewer of this room is not available.")
    try:
        return await guarded_viser.connect(face.address, viser_subprotocols(ws))
    except (OSError, asyncio.TimeoutError, websockets.WebSocketException) as err:
        log.warning("viewer of room %s unreachable: %s", room.id, err)
        raise TurnedAway(1011, "The viewer of this room is not available.") from None


async def _run(ws: WebSocket, room: Room, upstream: ClientConnection, reopened: bool) -> None:
    """The accepted socket: banners, the reopened note, then frames both ways."""
    conn = Conn(ws, room, is_editor(room, ws.cookies, ws.headers))
    if room.review and room.face is not None:
        conn.rewrite = review_rewrite(conn.editor, room.face)
    book: SocketBook = ws.app.state.sockets
    book.add(conn)
    try:
        await refresh_banners(book, room)
        if reopened:
            await conn.send(notification_frame("A new room", REOPENED_NOTE, "blue"))
        await _pump_both(conn, upstream)
    finally:
        book.discard(conn)
        with contextlib.suppress(Exception):
            await refresh_banners(book, room)


async def _pump_both(conn: Conn, upstream: ClientConnection) -> None:
    """Copy frames both ways; a read-only browser's frames are filtered."""
    pacer = InputPacer(upstream.send, conn.ws.app.state.sockets.room_pace(conn.room.id))
    camera = InputPacer(upstream.send, None, TokenBucket(CAMERAS_PER_S, CAMERA_BURST))
    tasks = [asyncio.create_task(_browser_to_viser(conn, upstream, pacer, camera)),
             asyncio.create_task(_viser_to_browser(upstream, conn))]
    try:
        done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        await _close_browser(conn, done)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.wait(tasks, timeout=CANCEL_WAIT_S)
        await pacer.close()
        await camera.close()


async def _close_browser(conn: Conn, done: set[asyncio.Task]) -> None:
    """Close the browser's socket: with the relay's reason if it closes it (`_Closed`), before
    the other pump is stopped (which may be waiting on that very socket)."""
    closed = next((t.exception() for t in done if not t.cancelled()
                   and isinstance(t.exception(), _Closed)), None)
    with contextlib.suppress(Exception):
        if isinstance(closed, _Closed):
            log.warning("viewer: closed a socket of room %s: %s", conn.room.id, closed.reason)
            await asyncio.wait_for(conn.ws.close(code=closed.code,
                                                 reason=close_reason(closed.reason)),
                                   CANCEL_WAIT_S)
        else:
            await asyncio.wait_for(conn.ws.close(), CANCEL_WAIT_S)


async def _browser_to_viser(conn: Conn, upstream: ClientConnection, pacer: InputPacer,
                            camera: InputPacer) -> None:
    ws = conn.ws
    deadline = time.monotonic() + ws.app.state.first_camera_s
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        while True:
            message = await _receive(ws, deadline)
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            data = data if data is not None else message.get("text", "")
            _charge(conn, data)
            if not screen_client_message(data, conn.widget_state):
                continue   # malformed: viser would log a traceback (one line logged instead)
            decoded = read_client_message(data)
            if deadline and decoded is not None and decoded.type == "ViewerCameraMessage":
                deadline = 0.0
            if not conn.editor and not await admit_read_only(data, conn):
                continue
            if decoded is not None and decoded.type == "GuiUpdateMessage" and decoded.uuid:
                await pacer.offer(decoded.uuid, data)
            elif decoded is not None and decoded.type == "ViewerCameraMessage":
                await camera.offer("camera", data)
            else:
                await upstream.send(data)


async def _receive(ws: WebSocket, deadline: float) -> dict:
    """The next message; until the first camera message, by `deadline` at the latest."""
    if not deadline:
        return await ws.receive()
    try:
        return await asyncio.wait_for(ws.receive(), max(deadline - time.monotonic(), 0.0))
    except asyncio.TimeoutError:
        raise _Closed(TOO_MUCH, "This socket sent no camera message: it does not act like "
                      "a viewer page.") from None


def _charge(conn: Conn, data: bytes | str) -> None:
    """Count a frame against the socket's budget; over it, the socket is closed."""
    size = len(data)
    conn.last_input = time.monotonic()
    if size > MAX_FRAME_BYTES:
        raise _Closed(1009, f"A message of {size} bytes: a viewer page sends small ones.")
    if not conn.frames_in.take() or not conn.bytes_in.take(size):
        raise _Closed(TOO_MUCH, "This socket sent more than a viewer page does.")


async def _viser_to_browser(upstream: ClientConnection, conn: Conn) -> None:
    ws, rewrite = conn.ws, conn.rewrite
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        async for data in upstream:
            async with conn.lock:
                try:
                    if isinstance(data, bytes):
                        frame = rewrite(data) if rewrite is not None else data
                        await asyncio.wait_for(ws.send_bytes(frame), SEND_TIMEOUT_S)
                    else:
                        await asyncio.wait_for(ws.send_text(data), SEND_TIMEOUT_S)
                except asyncio.TimeoutError:
                    raise _Closed(TOO_MUCH, "This page read nothing for "
                                  f"{SEND_TIMEOUT_S:g} s.") from None
                conn.replayed = True


def build_router() -> APIRouter:
    router = APIRouter()
    router.add_api_websocket_route(ROOM_SOCKET_PATH, room_socket)
    router.add_api_websocket_route(LEGACY_SOCKET_PATH, legacy_socket)
    return router
