"""A worker's door in workers mode (`app.workers`): only the reverse proxy may come in, and
the rooms a restart lost say so.

- `ProxyDoor` (pure ASGI, outside everything else): a request or websocket handshake must
  carry the per-launch secret header the proxy adds (`X-FlapLab-Proxy`, compared in constant
  time), else 403 `proxy-only`; the header is then removed, and the proxy's
  `X-Forwarded-Proto` sets the scheme (TLS ends at the proxy, so the Origin check compares
  with the scheme the browser used).
- `Journal`: each room's design, as its share-link query, written to a file in the private
  state directory (at most every `FLUSH_EVERY_S`, off the update path); a room that closes
  normally removes its file. A worker started again reads the files its previous run left:
  those rooms were lost. Their page (`/r/<id>/`) is a notice with a link that opens a new
  room on the same design (`/share?...`), their websocket (an open page reconnecting) gets a
  notification that says so, and `/api/rooms/<id>...` answers 410 `room-lost` with the
  share path.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import re
import threading
from pathlib import Path
from typing import Any

from .. import compat
from ..export.share import SHARE_PATH, share_query
from ..rooms import Room, RoomRegistry
from .html import notice_page
from .limits import ASGIApp, Receive, Scope, Send
from .viser_frames import notification_frame

SECRET_HEADER = b"x-flaplab-proxy"
FLUSH_EVERY_S = 0.5
MAX_LOST_SOCKETS = 200        # reconnecting pages of lost rooms held open at once
REMEMBERED_LOST = 4096
ROOM_PATH = re.compile(r"^/(?:r|api/rooms)/([A-Za-z0-9_-]{8,40})(?:/|$)")
LOST_TITLE = "This room was lost"
LOST_SENTENCES = [
    "The FlapLab worker process that held this room stopped, and was started again: the "
    "room, and everyone's place in it, are gone.",
    "Its last design was kept: open a new room with it (a copy you can share again)."]
LOST_NOTE = ("The FlapLab worker that held this room stopped and was restarted, so this room "
             "is gone. Reload this page: it offers a new room with the same design.")
log = logging.getLogger(__name__)


class Journal:
    """The design of every room of this worker, on disk, for the run after a crash.

    Args:
        directory: this worker's own folder (created; in the launcher's 0700 directory).
        restarted: whether an earlier run of this worker died: its files name lost rooms.
    """

    def __init__(self, directory: Path, restarted: bool):
        self.directory = directory
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        self.lost: dict[str, str] = {}
        for path in sorted(directory.iterdir())[:REMEMBERED_LOST]:
            if restarted:
                self.lost[path.name] = path.read_text()
            else:
                path.unlink()
        self._dirty: dict[str, Room] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._flush_loop, name="flaplab-journal",
                                        daemon=True)
        self._thread.start()

    def faces(self, open_face):
        """`open_face` for the registry: the same face, with the room journaled."""
        def journaled(room: Room):
            face = open_face(room)

            def listener(_snap) -> None:
                with self._lock:
                    self._dirty[room.id] = room

            room.subscribe(listener)
            listener(None)
            return _JournaledFace(face, lambda: self._forget(room, listener))

        return journaled

    def share_path(self, room_id: str) -> str | None:
        query = self.lost.get(room_id)
        return None if query is None else f"{SHARE_PATH}?{query}"

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    def _forget(self, room: Room, listener) -> None:
        room.unsubscribe(listener)
        with self._lock:
            self._dirty.pop(room.id, None)
        with contextlib.suppress(FileNotFoundError):
            (self.directory / room.id).unlink()

    def _flush_loop(self) -> None:
        while not self._stop.wait(FLUSH_EVERY_S):
            with self._lock:
                dirty, self._dirty = self._dirty, {}
            for room_id, room in dirty.items():
                try:
                    if room.face is None:
                        continue                    # closed meanwhile
                    tmp = self.directory / f".{room_id}.tmp"
                    tmp.write_text(share_query(room.design))
                    tmp.replace(self.directory / room_id)
                except OSError:
                    log.exception("workers: journaling room %s failed", room_id)


class _JournaledFace:
    """A room's face that forgets the room's journal entry when it stops."""

    def __init__(self, face, forget):
        self._face, self._forget = face, forget

    def __getattr__(self, name: str) -> Any:
        return getattr(self._face, name)

    def stop(self) -> None:
        self._forget()
        self._face.stop()


class ProxyDoor:
    """Only requests that carry the proxy's secret come in; lost rooms say so."""

    def __init__(self, app: ASGIApp, secret: str, journal: Journal, rooms: RoomRegistry):
        self.app, self.journal, self.rooms = app, journal, rooms
        self._secret = secret.encode()
        self._held = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        given = b""
        headers = []
        for key, value in scope["headers"]:
            if key == SECRET_HEADER:
                given = value
            else:
                headers.append((key, value))
        if not hmac.compare_digest(given, self._secret):
            await _refuse(scope, receive, send)
            return
        scope = {**scope, "headers": headers}
        if dict(headers).get(b"x-forwarded-proto") == b"https":
            scope["scheme"] = "https" if kind == "http" else "wss"
        share = self._lost_share(scope["path"])
        if share is None:
            await self.app(scope, receive, send)
        elif kind == "websocket":
            await self._lost_socket(scope, receive, send)
        elif scope["path"].startswith("/r/"):
            await notice_page(LOST_TITLE, LOST_SENTENCES, 410, reason="room-lost", links=[
                ("Open a new room with this design", share), ("Open the lab", "/")])(
                scope, receive, send)
        else:
            await _json(send, 410, {"reason": "room-lost", "message": " ".join(
                LOST_SENTENCES), "parameter": "room_id", "share_path": share})

    def _lost_share(self, path: str) -> str | None:
        match = ROOM_PATH.match(path)
        if match is None or not self.journal.lost:
            return None
        room_id = match.group(1)
        return None if room_id in self.rooms else self.journal.share_path(room_id)

    async def _lost_socket(self, scope: Scope, receive: Receive, send: Send) -> None:
        """A page of a lost room reconnecting: tell it, and hold the socket (so that it
        does not retry over and over) until the page goes."""
        if (await receive())["type"] != "websocket.connect":
            return
        offered = [p for p in scope.get("subprotocols", [])
                   if p.startswith(compat.SUBPROTOCOL_PREFIX)]
        if self._held >= MAX_LOST_SOCKETS:
            await send({"type": "websocket.close", "code": 1013, "reason": LOST_TITLE})
            return
        await send({"type": "websocket.accept", "subprotocol": offered[0] if offered else None})
        self._held += 1
        try:
            await send({"type": "websocket.send",
                        "bytes": notification_frame(LOST_TITLE, LOST_NOTE, "red", None)})
            while (await receive())["type"] != "websocket.disconnect":
                pass
        except (OSError, RuntimeError, asyncio.CancelledError):
            pass
        finally:
            self._held -= 1


async def _refuse(scope: Scope, receive: Receive, send: Send) -> None:
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": 1008, "reason": "proxy-only"})
        return
    await _json(send, 403, {"reason": "proxy-only", "message": (
        "This is a FlapLab worker: it takes requests from the lab's reverse proxy only. "
        "Open the lab's public address."), "parameter": None})


async def _json(send: Send, status: int, body: dict) -> None:
    data = json.dumps(body).encode()
    await send({"type": "http.response.start", "status": status, "headers": [
        (b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]})
    await send({"type": "http.response.body", "body": data})
