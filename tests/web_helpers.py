"""Helpers for tests that serve the app for real: uvicorn in a thread, viser's wire format."""

from __future__ import annotations

import contextlib
import threading
import time

import msgspec
import uvicorn
import viser
import zstandard
from viser import _messages

from app.server import bind_socket
from app.state import SharedDesign

SUBPROTOCOL = f"viser-v{viser.__version__}"
DEADLINE_S = 30


@contextlib.contextmanager
def serving(app):
    """`app` under uvicorn on a free loopback port, in a thread; yields host:port."""
    sock = bind_socket("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + DEADLINE_S
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.02)
    assert server.started, "uvicorn did not start"
    try:
        yield f"127.0.0.1:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        thread.join(DEADLINE_S)
        sock.close()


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
    With `what`, a timeout fails the test naming what it waited for."""
    deadline = time.monotonic() + timeout
    value = condition()
    while not value and time.monotonic() < deadline:
        time.sleep(0.02)
        value = condition()
    if not value and what is not None:
        raise AssertionError(f"timed out waiting for {what}")
    return value


def assert_reason(response, status: int, reason: str, parameter: str | None = None) -> dict:
    """The response has this status and an error body with this reason (and parameter)."""
    assert response.status_code == status, response.text
    body = response.json()
    assert body["reason"] == reason and body["message"], body
    if parameter is not None:
        assert body["parameter"] == parameter, body
    return body


class SocketBrowser:
    """A browser stand-in on viser's own websocket: it sends widget values as the page does
    and keeps the value of every widget as the server last told it (its "screen").

        with SocketBrowser(port) as page:
            page.send(handle, 1.7)
            page.values[handle._impl.uuid]
    """

    def __init__(self, port: int):
        from websockets.sync.client import connect

        self._ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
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
def public_lab(shared: SharedDesign):
    """The viewer on a loopback port and FastAPI in front of it, as `python -m app` serves
    them (FlapLab's viewer page, the API, the websocket proxy); yields (base URL, viewer)."""
    from app.viewer import start_viewer
    from app.web import create_app

    viewer = start_viewer(shared, host="127.0.0.1", port=0)
    try:
        with serving(create_app(shared, viewer.port)) as host:
            yield f"http://{host}", viewer
    finally:
        viewer.stop()
