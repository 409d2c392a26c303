"""The viewer websockets, each proxied to its room's internal viser server.

viser's page derives its websocket URL from its own address: the page `/r/<id>/` opens
`ws://<host>/r/<id>`. This endpoint accepts that socket, brings the browser into room <id>
(opening the room, on the start design, if it is not open: this is how a room comes into
being), opens a socket to the room's viser server through its door (`app.guarded_viser`),
offering the same `viser-v<version>` subprotocol, and copies frames both ways until either
side closes. `ws://<host>/viewer` (pages opened before rooms existed) joins the default room.

Before anything is opened, the `Doors` middleware has checked Host and Origin. Then the
bounds: new sockets are admitted at `ADMISSIONS_PER_S` on average (a burst of
`ADMISSION_BURST`; beyond, 429 `busy` at the handshake, the cheapest answer to a flood), and
`OPENING_AT_ONCE` are set up at a time; at most `max_per_room` sockets are in a room and
`max_total` in all: past either, and when no room can be opened (`RoomsFull`), the socket is
accepted, shown a notification that says why, and closed with code 1013 and the same reason
(viser's page then retries).

Review rooms (`app.web.review`): a socket without the room's editor cookie (or bearer token)
is read-only. Its browser's messages pass only if `viser_wire.allowed_read_only` says so
(camera and replies) or they press a button that acts for that browser only
(`Face.personal_ids`: its downloads); a dropped GUI update is answered, to that browser
only, with the current state of the element (`Face.gui_state`) and a notification that
says why, and the app's refusal listeners run. Each browser of a review room sees the
shared GUI through its own `GuiRewrite`: the room's controls arrive disabled for a read-only
browser, and the notice line says "view only, following the presenter", or to the editor,
"presenting, N following".
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from dataclasses import dataclass, field

import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse
from websockets.asyncio.client import ClientConnection

from .. import guarded_viser
from ..rooms import (
    DEFAULT_MAX_BROWSERS,
    DEFAULT_MAX_BROWSERS_PER_ROOM,
    Room,
    RoomRegistry,
    RoomsBusy,
    RoomsFull,
    valid_room_id,
)
from .errors import error_body
from .review import Refusal, is_editor
from .viser_frames import GuiRewrite, markdown_props, notification_frame
from .viser_wire import (
    allowed_read_only,
    gui_update_frame,
    read_client_message,
    screen_client_message,
)

ROOM_SOCKET_PATH = "/r/{room_id}"
LEGACY_SOCKET_PATH = "/viewer"
TRY_AGAIN = 1013                 # websocket close code: try again later
#: New viewer sockets: at most this many per second on average, in bursts of at most
#: ADMISSION_BURST (a class opening the presenter's link at once), and OPENING_AT_ONCE being
#: set up (room opened, viewer connected) at a time; beyond the rate, 429 at the handshake.
ADMISSIONS_PER_S = 20.0
ADMISSION_BURST = 40
OPENING_AT_ONCE = 4
REFUSAL_NOTE_EVERY_S = 4.0       # at most one "view only" notification per browser per 4 s
FOLLOWER_NOTICE = ("**View only**, following the presenter: the design and the playback "
                   "are the presenter's, so these controls are disabled.")
REOPENED_NOTE = ("This room had closed (no browser was in it for a while): this is a new "
                 "room with the start design.")
log = logging.getLogger(__name__)


def presenter_notice(followers: int) -> str:
    """The editor's line in a review room."""
    who = "nobody follows yet" if followers == 0 else \
        f"{followers} following" if followers > 1 else "1 following"
    return f"**Presenting**: {who} (view only). Your changes show in every browser here."


@dataclass(eq=False)
class Conn:
    """One browser's proxied socket."""

    ws: WebSocket
    room: Room
    editor: bool
    rewrite: GuiRewrite | None = None
    lock: asyncio.Lock = field(default_factory=asyncio.Lock)   # pumps and notes both send
    noted_at: float = -1e9
    replayed: bool = False          # the browser has the GUI (viser's first frame holds it)

    async def send(self, frame: bytes) -> None:
        async with self.lock:
            await self.ws.send_bytes(frame)

    def widget_state(self, uuid: str) -> dict | None:
        """The server's current properties of one of the room's GUI elements (or None)."""
        face = self.room.face
        return None if face is None else _state_of(face, uuid)


class SocketBook:
    """The proxied viewer sockets, per room and in all (used on the event loop only).

    A socket is counted from `reserve` (before the room is opened, so that concurrent
    handshakes cannot pass a cap together) until `release`.
    """

    def __init__(self, max_per_room: int = DEFAULT_MAX_BROWSERS_PER_ROOM,
                 max_total: int = DEFAULT_MAX_BROWSERS, rate: float = ADMISSIONS_PER_S,
                 burst: int = ADMISSION_BURST, clock=time.monotonic):
        self.max_per_room = max_per_room
        self.max_total = max_total
        self.total = 0
        self.rate, self.burst, self._clock = rate, burst, clock
        self._tokens, self._stamp = float(burst), clock()
        self.opening = asyncio.Semaphore(OPENING_AT_ONCE)
        self._counts: dict[str, int] = {}
        self._conns: dict[str, dict[Conn, None]] = {}

    def count(self, room_id: str) -> int:
        return self._counts.get(room_id, 0)

    def admit(self) -> bool:
        """Whether a new socket may be looked at now (a token bucket of `rate` per second,
        `burst` deep)."""
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._stamp) * self.rate)
        self._stamp = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def refusal(self, room_id: str) -> str | None:
        """Why another socket for `room_id` may not open now (None: it may)."""
        if self.total >= self.max_total:
            return (f"FlapLab is at its limit of {self.max_total} connected browsers. "
                    "Try again in a moment.")
        if self.count(room_id) >= self.max_per_room:
            return (f"This room is full: {self.max_per_room} browsers are in it, its limit. "
                    "Open FlapLab's address for a room of your own.")
        return None

    def reserve(self, room_id: str) -> None:
        self.total += 1
        self._counts[room_id] = self.count(room_id) + 1

    def release(self, room_id: str) -> None:
        self.total -= 1
        left = self.count(room_id) - 1
        if left > 0:
            self._counts[room_id] = left
        else:
            self._counts.pop(room_id, None)

    def add(self, conn: Conn) -> None:
        self._conns.setdefault(conn.room.id, {})[conn] = None

    def discard(self, conn: Conn) -> None:
        conns = self._conns.get(conn.room.id, {})
        conns.pop(conn, None)
        if not conns:
            self._conns.pop(conn.room.id, None)

    def conns(self, room_id: str) -> list[Conn]:
        return list(self._conns.get(room_id, ()))


async def room_socket(ws: WebSocket, room_id: str) -> None:
    """Proxy one browser's viser websocket to room `room_id`'s viewer."""
    await _serve(ws, room_id)


async def legacy_socket(ws: WebSocket) -> None:
    """`/viewer`: pages opened before rooms existed join the default room."""
    rooms: RoomRegistry = ws.app.state.rooms
    await _serve(ws, rooms.default.id)


class _TurnedAway(Exception):
    """A socket that cannot go on: closed with `code` after a notification of `reason`."""

    def __init__(self, code: int, reason: str):
        super().__init__(reason)
        self.code, self.reason = code, reason


async def _serve(ws: WebSocket, room_id: str) -> None:
    book: SocketBook = ws.app.state.sockets
    if not book.admit():
        await _deny(ws, 429, "busy", "Many viewer pages are opening at once; this page "
                    "connects again in a moment.")
        return
    try:
        if not valid_room_id(room_id):
            raise _TurnedAway(1008, "This is not the address of a FlapLab room.")
        reason = book.refusal(room_id) or _review_refusal(ws, room_id)
        if reason:
            raise _TurnedAway(TRY_AGAIN, reason)
        book.reserve(room_id)
        try:
            await _enter(ws, room_id)
        finally:
            book.release(room_id)
    except _TurnedAway as away:
        await _turn_away(ws, away.code, away.reason)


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
        raise _TurnedAway(TRY_AGAIN, str(err)) from None
    return room, reopened


async def _upstream(room: Room, ws: WebSocket) -> ClientConnection:
    """A websocket to the room's viser server, through its door."""
    face = room.face
    if face is None:
        raise _TurnedAway(1011, "The viewer of this room is not available.")
    try:
        return await guarded_viser.connect(face.address, _viser_subprotocols(ws))
    except (OSError, asyncio.TimeoutError, websockets.WebSocketException) as err:
        log.warning("viewer of room %s unreachable: %s", room.id, err)
        raise _TurnedAway(1011, "The viewer of this room is not available.") from None


async def _run(ws: WebSocket, room: Room, upstream: ClientConnection, reopened: bool) -> None:
    """The accepted socket: banners, the reopened note, then frames both ways."""
    conn = Conn(ws, room, is_editor(room, ws.cookies, ws.headers))
    if room.review and room.face is not None:
        conn.rewrite = _review_rewrite(conn, room.face)
    book: SocketBook = ws.app.state.sockets
    book.add(conn)
    try:
        await _refresh_banners(book, room)
        if reopened:
            await conn.send(notification_frame("A new room", REOPENED_NOTE, "blue"))
        await _pump_both(conn, upstream)
    finally:
        book.discard(conn)
        with contextlib.suppress(Exception):
            await _refresh_banners(book, room)


def _review_rewrite(conn: Conn, face) -> GuiRewrite:
    """This browser's view of a review room's GUI: its notice line, and for a read-only
    browser every control disabled."""
    text = presenter_notice(0) if conn.editor else FOLLOWER_NOTICE
    disabled = () if conn.editor else face.control_ids()
    return GuiRewrite(disabled, {face.notice_id: markdown_props(text)})


async def _refresh_banners(book: SocketBook, room: Room) -> None:
    """Tell the editors of a review room how many browsers follow them."""
    if not room.review or room.face is None:
        return
    conns = book.conns(room.id)
    props = markdown_props(presenter_notice(sum(not c.editor for c in conns)))
    for conn in conns:
        if conn.editor and conn.rewrite is not None:
            conn.rewrite.override(room.face.notice_id, props)   # for the replay, if to come
            if conn.replayed:
                with contextlib.suppress(Exception):
                    await conn.send(gui_update_frame(room.face.notice_id, props))


async def _pump_both(conn: Conn, upstream: ClientConnection) -> None:
    """Copy frames both ways; a read-only browser's frames are filtered."""
    tasks = [asyncio.create_task(_browser_to_viser(conn, upstream)),
             asyncio.create_task(_viser_to_browser(upstream, conn))]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        with contextlib.suppress(Exception):
            await conn.ws.close()


async def _browser_to_viser(conn: Conn, upstream: ClientConnection) -> None:
    ws = conn.ws
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            data = data if data is not None else message.get("text", "")
            if not screen_client_message(data, conn.widget_state):
                continue   # malformed: viser would log a traceback (one line logged instead)
            if not conn.editor and not await _admit(data, conn):
                continue
            await upstream.send(data)


async def _admit(data: bytes | str, conn: Conn) -> bool:
    """Whether a read-only browser's frame may pass; if not, snap its widget back, say why
    (at most every few seconds) and tell the refusal listeners."""
    decoded = read_client_message(data)
    if allowed_read_only(decoded) or _personal_press(decoded, conn):
        return True
    refusal = Refusal(decoded.type if decoded else "undecodable",
                      decoded.uuid if decoded else None, decoded.updates if decoded else {})
    face = conn.room.face
    if face is not None and refusal.uuid is not None \
            and refusal.message_type == "GuiUpdateMessage":
        state = await asyncio.to_thread(_state_of, face, refusal.uuid)
        if state:
            await conn.send(gui_update_frame(refusal.uuid, state))
    now = time.monotonic()
    if now - conn.noted_at >= REFUSAL_NOTE_EVERY_S:
        conn.noted_at = now
        await conn.send(notification_frame("View only", (
            "You are following the presenter: only the presenter's link can change this "
            "room, so your change was not applied."), auto_close_seconds=6.0))
    listeners = list(conn.ws.app.state.refusal_listeners)
    if listeners:
        await asyncio.to_thread(_tell, listeners, conn.room.id, refusal)
    return False


def _personal_press(decoded, conn: Conn) -> bool:
    """A press of a button that acts for this browser only (a download): exactly
    {"value": true}, so that no other property of the shared element can change."""
    face = conn.room.face
    return (decoded is not None and face is not None and decoded.type == "GuiUpdateMessage"
            and decoded.updates == {"value": True} and decoded.uuid in face.personal_ids())


def _state_of(face, uuid: str) -> dict | None:
    try:
        return face.gui_state(uuid)
    except Exception:
        log.exception("review: gui_state failed")
        return None


def _tell(listeners, room_id: str, refusal: Refusal) -> None:
    for listener in listeners:
        try:
            listener(room_id, refusal)
        except Exception:
            log.exception("review: refusal listener failed")


async def _viser_to_browser(upstream: ClientConnection, conn: Conn) -> None:
    ws, rewrite = conn.ws, conn.rewrite
    with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
        async for data in upstream:
            async with conn.lock:
                if isinstance(data, bytes):
                    await ws.send_bytes(rewrite(data) if rewrite is not None else data)
                else:
                    await ws.send_text(data)
                conn.replayed = True


async def _turn_away(ws: WebSocket, code: int, reason: str) -> None:
    """Accept, show the browser why in a notification, and close with that reason."""
    offered = _viser_subprotocols(ws)
    with contextlib.suppress(Exception):
        await ws.accept(subprotocol=offered[0] if offered else None)
        await ws.send_bytes(notification_frame("FlapLab", reason, "red", None))
        await ws.close(code=code, reason=_close_reason(reason))


async def _deny(ws: WebSocket, status: int, reason: str, message: str) -> None:
    """Refuse at the handshake, without a websocket (the cheapest answer to a flood)."""
    with contextlib.suppress(Exception):
        if "websocket.http.response" in ws.scope.get("extensions", {}):
            await ws.send_denial_response(JSONResponse(error_body(reason, message), status))
        else:
            await ws.close(code=TRY_AGAIN, reason=_close_reason(message))


def _close_reason(text: str) -> str:
    """A websocket close reason: at most 123 bytes of UTF-8."""
    encoded = text.encode()
    return text if len(encoded) <= 123 else encoded[:120].decode(errors="ignore") + "..."


def _viser_subprotocols(ws: WebSocket) -> list[str]:
    return [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]


def build_router() -> APIRouter:
    router = APIRouter()
    router.add_api_websocket_route(ROOM_SOCKET_PATH, room_socket)
    router.add_api_websocket_route(LEGACY_SOCKET_PATH, legacy_socket)
    return router
