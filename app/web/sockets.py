"""Admission of viewer sockets: who may open one, how many, and who gives a room back.

Bounds (all on the event loop): new sockets are admitted at `ADMISSIONS_PER_S` on average (a
burst of `ADMISSION_BURST`; beyond, 429 `busy` at the handshake, the cheapest answer to a
flood), and `OPENING_AT_ONCE` are set up at a time, first come first served; at most
`max_per_room` sockets are in a room and `max_total` in all: past either, and when no room
can be opened (`RoomsFull`), the socket is accepted, shown a notification that says why, and
closed with code 1013 and the same reason (viser's page then retries).

Rooms are held by people, not sockets: each socket's last input (any message from its
browser) is kept, and when the lab is full a room whose sockets have all sent nothing for
`idle_reclaim_s` is given back (`idle_room` / `evict`, called by the room registry before it
turns anyone away): its pages are told why, and their sockets closed.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import TYPE_CHECKING

from fastapi import WebSocket
from fastapi.responses import JSONResponse

from .. import compat
from ..rooms import DEFAULT_MAX_BROWSERS, DEFAULT_MAX_BROWSERS_PER_ROOM
from .errors import error_body
from .pacing import ROOM_INPUT_BURST, ROOM_INPUTS_PER_S, TokenBucket
from .viser_frames import notification_frame

if TYPE_CHECKING:
    from .proxy import Conn

TRY_AGAIN = 1013                 # websocket close code: try again later
RECLAIMED = 4001                 # websocket close code: the room was given to someone else
ADMISSIONS_PER_S = 20.0
ADMISSION_BURST = 40
OPENING_AT_ONCE = 4
#: A room whose sockets have all sent nothing for this long may be reclaimed when the lab
#: is full (`create_app(idle_reclaim_s=...)`).
DEFAULT_IDLE_RECLAIM_S = 5 * 60.0
EVICT_WAIT_S = 2.0               # how long a reclaim waits for its pages to be told
RECLAIMED_NOTE = ("This room was closed to make room for someone else: the lab was full and "
                  "nobody had used this page for {minutes}. Reload the page for a new room.")
log = logging.getLogger(__name__)


class SocketBook:
    """The proxied viewer sockets, per room and in all (used on the event loop only, except
    `idle_room` and `evict`, which a worker thread may call).

    A socket is counted from `reserve` (before the room is opened, so that concurrent
    handshakes cannot pass a cap together) until `release`.
    """

    def __init__(self, max_per_room: int = DEFAULT_MAX_BROWSERS_PER_ROOM,
                 max_total: int = DEFAULT_MAX_BROWSERS, rate: float = ADMISSIONS_PER_S,
                 burst: int = ADMISSION_BURST, clock=time.monotonic,
                 idle_reclaim_s: float = DEFAULT_IDLE_RECLAIM_S):
        self.max_per_room = max_per_room
        self.max_total = max_total
        self.idle_reclaim_s = idle_reclaim_s
        self.total = 0
        self._clock = clock
        self._admissions = TokenBucket(rate, burst, clock)
        self.opening = asyncio.Semaphore(OPENING_AT_ONCE)
        self.loop: asyncio.AbstractEventLoop | None = None
        self._counts: dict[str, int] = {}
        self._conns: dict[str, dict[Conn, None]] = {}
        self._paces: dict[str, TokenBucket] = {}

    def count(self, room_id: str) -> int:
        return self._counts.get(room_id, 0)

    def admit(self) -> bool:
        """Whether a new socket may be looked at now (a token bucket of `rate` per second,
        `burst` deep)."""
        return self._admissions.take()

    def room_pace(self, room_id: str) -> TokenBucket:
        """The bucket all GUI input of room `room_id` shares (while it has sockets)."""
        pace = self._paces.get(room_id)
        if pace is None:
            pace = self._paces[room_id] = TokenBucket(ROOM_INPUTS_PER_S, ROOM_INPUT_BURST)
        return pace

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
            self._paces.pop(conn.room.id, None)

    def conns(self, room_id: str) -> list[Conn]:
        return list(self._conns.get(room_id, ()))

    # ------------------------------------------------------------------ reclaiming

    def idle_room(self, candidates: list[str]) -> str | None:
        """Of `candidates` (rooms that may be reclaimed), the one whose sockets have all
        been silent for `idle_reclaim_s`, silent the longest; None if there is none."""
        now = self._clock()
        best: tuple[float, str] | None = None
        for room_id in candidates:
            conns = self.conns(room_id)
            if not conns:
                continue
            last = max(c.last_input for c in conns)
            if now - last >= self.idle_reclaim_s and (best is None or last < best[0]):
                best = (last, room_id)
        return best[1] if best else None

    def evict(self, room_id: str) -> None:
        """Tell the pages of a reclaimed room why, and close their sockets (from any thread;
        waits at most `EVICT_WAIT_S`)."""
        if self.loop is None:
            return
        minutes = f"{self.idle_reclaim_s / 60:g} minutes"
        note = RECLAIMED_NOTE.format(minutes=minutes)
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is self.loop:            # called on the loop itself: do not wait
            self.loop.create_task(self._evict(room_id, note))
        else:
            job = asyncio.run_coroutine_threadsafe(self._evict(room_id, note), self.loop)
            with contextlib.suppress(Exception):
                job.result(EVICT_WAIT_S)
        log.info("rooms: reclaimed idle room %s (no input for %s)", room_id, minutes)

    async def _evict(self, room_id: str, note: str) -> None:
        for conn in self.conns(room_id):
            with contextlib.suppress(Exception):
                await conn.send(notification_frame("This room closed", note, "red", None))
                await conn.ws.close(code=RECLAIMED, reason=close_reason(note))


class TurnedAway(Exception):
    """A socket that cannot go on: closed with `code` after a notification of `reason`."""

    def __init__(self, code: int, reason: str):
        super().__init__(reason)
        self.code, self.reason = code, reason


async def turn_away(ws: WebSocket, code: int, reason: str) -> None:
    """Accept, show the browser why in a notification, and close with that reason."""
    offered = viser_subprotocols(ws)
    with contextlib.suppress(Exception):
        await ws.accept(subprotocol=offered[0] if offered else None)
        await ws.send_bytes(notification_frame("FlapLab", reason, "red", None))
        await ws.close(code=code, reason=close_reason(reason))


async def deny(ws: WebSocket, status: int, reason: str, message: str) -> None:
    """Refuse at the handshake, without a websocket (the cheapest answer to a flood)."""
    with contextlib.suppress(Exception):
        if "websocket.http.response" in ws.scope.get("extensions", {}):
            await ws.send_denial_response(JSONResponse(error_body(reason, message), status))
        else:
            await ws.close(code=TRY_AGAIN, reason=close_reason(message))


def close_reason(text: str) -> str:
    """A websocket close reason: at most 123 bytes of UTF-8."""
    encoded = text.encode()
    return text if len(encoded) <= 123 else encoded[:120].decode(errors="ignore") + "..."


def viser_subprotocols(ws: WebSocket) -> list[str]:
    return [p for p in ws.scope.get("subprotocols", []) if p.startswith(compat.SUBPROTOCOL_PREFIX)]
