"""Helpers for tests that serve the app for real: uvicorn in a thread, a whole lab with its
rooms' viewers, rooms over bare viser servers, and viser's wire format."""

from __future__ import annotations

import contextlib
import os
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import msgspec
import uvicorn
import viser
import zstandard
from fastapi import FastAPI
from viser import _messages

from app.guarded_viser import InternalServer, door_header, start_server
from app.kinematics import PRESETS
from app.rooms import Room, RoomRegistry
from app.server import bind_socket, public_url, viewer_factory
from app.turn_recorder import TurnRecorder
from app.web import create_app
from app.web.limits import uvicorn_config

SUBPROTOCOL = f"viser-v{viser.__version__}"
DEADLINE_S = 30
EDITOR_TOKEN = "test-editor-token-0123456789abcdef"


@contextlib.contextmanager
def serving(app, sock: socket.socket | None = None, **config):
    """`app` under uvicorn on `sock` (default: a free loopback port), in a thread, with the
    public server's settings (`app.web.limits.uvicorn_config(app, **config)`); yields
    host:port."""
    sock = sock or bind_socket("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn_config(app, **config))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    wait_for(lambda: server.started, "uvicorn to start", DEADLINE_S)
    try:
        yield f"127.0.0.1:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        thread.join(DEADLINE_S)
        sock.close()


@dataclass
class Lab:
    """A whole lab served on loopback: base URL (no trailing slash), rooms, the app."""

    url: str
    rooms: RoomRegistry
    app: FastAPI

    @property
    def host(self) -> str:
        return self.url.removeprefix("http://")

    def room_url(self, room: Room) -> str:
        return f"{self.url}/r/{room.id}/"


@contextlib.contextmanager
def running_lab(review: bool = False, preset: str = "paper-prototype", max_rooms: int = 32,
                **options: Any) -> Iterator[Lab]:
    """The app as `python -m app` runs it (real viewers, one per room), in a thread. With
    `review`, the default room is the presenter's, with editor token `EDITOR_TOKEN`."""
    sock = bind_socket("127.0.0.1", 0)
    url = public_url(*sock.getsockname()[:2])
    recorder = TurnRecorder()
    rooms = RoomRegistry(PRESETS[preset], viewer_factory(url, recorder), max_rooms=max_rooms)
    try:
        rooms.open_default(editor_token=EDITOR_TOKEN if review else None)
        app = create_app(rooms, recorder=recorder, public_url=url, review_mode=review,
                         **options)
        with serving(app, sock) as host:
            yield Lab(f"http://{host}", rooms, app)
    finally:
        rooms.close_all()
        recorder.close()


class BareFace:
    """A room's face over a bare guarded viser server (no FlapLab viewer): a hidden notice,
    and the given controls (their `gui_state` is their value)."""

    def __init__(self, internal: InternalServer, notice: Any, controls: Iterable[Any] = ()):
        self.internal, self.address = internal, internal.address
        self.notice_id = notice._impl.uuid
        self.controls = {c._impl.uuid: c for c in controls}
        self.stopped = False

    def stop(self) -> None:
        self.stopped = True      # the server belongs to the test fixture

    def gui_state(self, uuid: str) -> dict | None:
        control = self.controls.get(uuid)
        return None if control is None else {"value": control.value}

    def control_ids(self) -> frozenset[str]:
        return frozenset(self.controls) - self.personal_ids()

    def personal_ids(self) -> frozenset[str]:
        return frozenset(u for u, c in self.controls.items()
                         if isinstance(c, viser.GuiButtonHandle))


@contextlib.contextmanager
def visiting(viewer) -> Iterator[Any]:
    """A headless browser in a viewer's room (through the door, as the proxy connects): it
    sends viser's first camera message, so the room counts it and animates."""
    from websockets.sync.client import unix_connect

    with unix_connect(viewer.address, uri="ws://flaplab.internal/",
                      additional_headers=door_header(), subprotocols=[SUBPROTOCOL],
                      max_size=None) as ws:
        ws.recv(timeout=DEADLINE_S)
        ws.send(camera_message())
        wait_for(lambda: viewer.server.get_clients(), "the viewer to count the browser")
        yield ws


def bare_server() -> InternalServer:
    """A guarded viser server with nothing in it (stop it yourself)."""
    return start_server()


@contextlib.contextmanager
def bare_lab(internal: InternalServer, notice: Any, controls: Iterable[Any] = (),
             editor_token: str | None = None, **options: Any
             ) -> Iterator[tuple[str, RoomRegistry, FastAPI]]:
    """The app served on loopback, every room's face a `BareFace` over `internal`; with
    `editor_token` the default room is a review room. Yields (host:port, rooms, app)."""
    rooms = RoomRegistry(PRESETS["paper-prototype"],
                         lambda room: BareFace(internal, notice, controls))
    rooms.open_default(editor_token=editor_token)
    app = create_app(rooms, **options)
    with serving(app) as host:
        yield host, rooms, app


def camera_message(position=(0.0, 0.0, 1.0)) -> bytes:
    """What viser's page sends first: its camera (viser counts a client from then on)."""
    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=tuple(position), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(message.as_serializable_dict())


def gui_update_message(uuid: str, **updates) -> bytes:
    """What viser's page sends when a widget changes (encoded by viser's own class)."""
    return msgspec.msgpack.encode(
        _messages.GuiUpdateMessage(uuid, dict(updates)).as_serializable_dict())


def decoded(frame: bytes) -> bytes:
    """The msgpack payload of one viser frame (a length header, then a zstd stream)."""
    start = frame.find(b"\x28\xb5\x2f\xfd")   # zstd magic number
    return zstandard.ZstdDecompressor().decompressobj().decompress(frame[start:])


def frame_messages(frame: bytes) -> list[dict]:
    """The messages of one server -> browser frame."""
    return msgspec.msgpack.decode(decoded(frame))["messages"]


def wait_for(condition, what: str | None = None, timeout: float = 20.0):
    """Poll `condition` until it is truthy or `timeout` s pass; returns its last value.
    With `what`, a timeout fails the test naming what it waited for.

    The tests' one way to wait: for the condition, with a bound, never a fixed sleep (a sleep
    is too short on a loaded machine and too long on an idle one); a test sleeps only where
    the pause is the thing tested (a slow client, a quiet window)."""
    deadline = time.monotonic() + timeout
    value = condition()
    while not value and time.monotonic() < deadline:
        time.sleep(0.02)
        value = condition()
    if not value and what is not None:
        raise AssertionError(f"timed out waiting for {what}")
    return value


def assert_page(response, status: int, reason: str, *words: str) -> None:
    """An HTML page (for browsers) with this status, reason code and words."""
    from app.web.html import REASON_HEADER

    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("text/html")
    assert response.headers[REASON_HEADER] == reason
    for word in words:
        assert word in response.text, word


def assert_reason(response, status: int, reason: str, parameter: str | None = None) -> dict:
    """The response has this status and an error body with this reason (and parameter)."""
    assert response.status_code == status, response.text
    body = response.json()
    assert body["reason"] == reason and body["message"], body
    if parameter is not None:
        assert body["parameter"] == parameter, body
    return body


# ---------------------------------------------------------------- a served process


def socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        with contextlib.suppress(OSError):
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    return inodes


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(address hex, port) of every TCP socket process `pid` listens on (Linux /proc)."""
    inodes, found = socket_inodes(pid), []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                local, state, inode = cols[1], cols[3], cols[9]
                if state == "0A" and inode in inodes:
                    address, port = local.split(":")
                    found.append((address, int(port, 16)))
    return found


def listening_unix_paths(pid: int) -> list[str]:
    """Paths of every Unix socket process `pid` listens on (Linux /proc/net/unix)."""
    inodes, found = socket_inodes(pid), []
    with open("/proc/net/unix") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            flags, inode = cols[3], cols[6]
            if inode in inodes and int(flags, 16) & 0x10000 and len(cols) > 7:   # listening
                found.append(cols[7])
    return found


def start_app(*options: str):
    """`python -m app --port 0 <options>` in a subprocess; yields (process, base URL)."""
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0", *options],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()   # blocks until the first line; the process flushes it
        match = re.search(r"open (http://\S+)/", line)
        assert match, line + proc.stderr.read()
        yield proc, match.group(1)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(DEADLINE_S)
class SocketBrowser:
    """A browser stand-in on viser's own websocket: it sends widget values as the page does
    and keeps the value of every widget as the server last told it (its "screen").

        with SocketBrowser(viewer.address) as page:
            page.send(handle, 1.7)
            page.values[handle._impl.uuid]
    """

    def __init__(self, address: str):
        from websockets.sync.client import unix_connect

        self._ws = unix_connect(address, uri="ws://flaplab.internal/",
                                additional_headers=door_header(), subprotocols=[SUBPROTOCOL],
                                open_timeout=DEADLINE_S, max_size=None)
        self.values: dict[str, object] = {}
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._ws.send(camera_message())

    def send(self, handle, value) -> None:
        """What the page sends when the user sets `handle` to `value` (which it then shows,
        as a page does, until the server tells it otherwise)."""
        self.values[handle._impl.uuid] = value
        self._ws.send(gui_update_message(handle._impl.uuid, value=value))

    def shows(self, handle):
        return self.values.get(handle._impl.uuid)

    def _read(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            while not self._closed.is_set():
                frame = self._ws.recv()
                if isinstance(frame, bytes):
                    for message in frame_messages(frame):
                        self._take(message)
        except (ConnectionClosed, OSError):
            pass

    def _take(self, message: dict) -> None:
        uuid = message.get("uuid")
        if message.get("type") == "GuiUpdateMessage":
            if "value" in message.get("updates", {}):
                self.values[uuid] = message["updates"]["value"]
        elif "value" in message and isinstance(uuid, str) and \
                str(message.get("type", "")).startswith("Gui"):
            self.values[uuid] = message["value"]

    def close(self) -> None:
        self._closed.set()
        self._ws.close()
        self._reader.join(DEADLINE_S)

    def __enter__(self) -> SocketBrowser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@contextlib.contextmanager
def public_lab(design=None):
    """The whole lab as `python -m app` serves it, in a thread; yields (base URL, the default
    room's viewer): `/api/design` changes that room, whose page is `/r/<room id>/`."""
    with running_lab() as lab:
        room = lab.rooms.default
        if design is not None:
            room.propose(design, source="test")
        yield lab.url, room.face
