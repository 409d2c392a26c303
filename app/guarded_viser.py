"""The process's internal viser servers, with no TCP listener and a locked door.

Every `ViserServer` opens a listener of its own and serves its full editing page there. The
ones FlapLab starts (one per room, and the HTML recorder's) must take only connections that
came through the public port's proxy, so here each one listens instead on a Unix socket in a
private directory (mode 0700, removed at exit), and its websocket handshake demands a
per-process secret header: anything else, a plain HTTP GET included, gets 403.

    internal = start_server(label="FlapLab")   # an InternalServer
    internal.viser.scene...                    # the ViserServer, as usual
    async with connect(internal.address, ["viser-v1.1.1"]) as ws: ...   # the proxy's side
    internal.stop()

How: viser 1.1.1 has no option for either, but it builds its listener with
`websockets.asyncio.server.serve(handler, host, port, process_request=...)` in the server's
own thread while the constructor waits for it. `start_server` replaces that function for the
duration of one construction (under a lock) by one that binds the Unix socket and wraps
`process_request` with the door; nothing else in the process is affected.
tests/test_doors.py checks this against the installed viser.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import hashlib
import hmac
import io
import logging
import os
import shutil
import tempfile
import threading
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

import viser
from websockets.asyncio.client import ClientConnection, unix_connect

from . import compat

#: Header the proxy sends with the per-process secret.
DOOR_HEADER = "X-FlapLab-Door"
_SECRET = os.urandom(32).hex()
REFUSED = ("This is an internal FlapLab port: it takes only the lab's own proxy. Open the "
           "address FlapLab printed when it started.\n")
MAX_MESSAGE_BYTES = 64 * 1024 * 1024   # viser allows 50 MB messages
_construct_lock = threading.Lock()
_run_dir: str | None = None


@dataclass(frozen=True)
class InternalServer:
    """A `ViserServer` behind the door, and the Unix socket path it listens on."""

    viser: viser.ViserServer
    address: str

    def stop(self) -> None:
        """Stop the server and remove its socket file."""
        _SERVERS.pop(self.address, None)
        self.viser.stop()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.address)


def start_server(label: str | None = None) -> InternalServer:
    """A viser server on a fresh private Unix socket, taking only the proxy's connections,
    with viser's uploads and share tunnel shut (`_shut_unused_doors`).

    viser's banner (whose URL is not one to open) is not printed.
    """
    with _construct_lock:
        bound: list[str] = []
        with _unix_listener(bound), contextlib.redirect_stdout(io.StringIO()):
            server = viser.ViserServer(host="127.0.0.1", port=0, label=label, verbose=False)
    _shut_unused_doors(server)
    internal = InternalServer(server, bound[-1])
    _SERVERS[internal.address] = internal
    return internal


#: Browser messages no FlapLab server handles: uploads (FlapLab has no upload widget; viser
#: would buffer a never-ending upload whole and then set any widget's value to the file) and
#: the share tunnel (viser would dial its public relay, past every door of the lab).
UNHANDLED_MESSAGES = ("FileTransferStartUpload", "FileTransferPart", "ShareUrlRequest",
                      "ShareUrlDisconnect")
_SERVERS: dict[str, InternalServer] = {}    # by address, until stopped
log = logging.getLogger(__name__)


class _NoTunnel:
    """Stands in for viser's share tunnel in this process: it never opens."""

    def __init__(self, *args: Any, **kwargs: Any):
        raise RuntimeError("FlapLab does not open viser's share tunnel")


def _no_share_url(*args: Any, **kwargs: Any) -> None:
    log.warning("viewer: a request for viser's share tunnel was refused")
    return None


def _shut_unused_doors(server: viser.ViserServer) -> None:
    """Unregister viser's handlers of `UNHANDLED_MESSAGES` and disable its share tunnel (the
    proxy also drops these messages: two locks on the same door)."""
    handlers = compat.incoming_handlers(server)
    for name in UNHANDLED_MESSAGES:
        handlers.pop(compat.message_class(name), None)
    server.request_share_url = _no_share_url            # type: ignore[method-assign]
    server.disconnect_share_url = lambda *a, **k: None  # type: ignore[method-assign]


def disable_share_tunnel() -> None:
    """No viser server of this process can open a share tunnel (called at import)."""
    compat.replace_share_tunnel(_NoTunnel)


disable_share_tunnel()


def widget(address: str, uuid: str) -> dict[str, Any] | None:
    """What one GUI input of the server at `address` holds and accepts: {"value": v} and, for
    a dropdown, "options"; {"button": True} for a button; with "personal": True when it
    belongs to one browser's own GUI (`client.gui`). None when `uuid` is no input of that
    server (a removed one, or none at all)."""
    internal = _SERVERS.get(address)
    if internal is None:
        return None
    server = internal.viser
    handle = compat.input_handles_by_uuid(server.gui).get(uuid)
    personal = handle is None
    if handle is None:
        for client in list(server.get_clients().values()):
            handle = compat.input_handles_by_uuid(client.gui).get(uuid)
            if handle is not None:
                break
    if handle is None or compat.handle_state(handle).removed:
        return None
    return _described(compat.handle_state(handle)) | ({"personal": True} if personal else {})


def _described(state: Any) -> dict[str, Any]:
    if state.is_button:
        return {"button": True}
    options = getattr(state.props, "options", None)
    return {"value": state.value} if options is None else \
        {"value": state.value, "options": tuple(options)}


#: Inline event handlers the faces put into viser's HTML widgets (fixed text, e.g. the map's):
#: the viewer page's Content-Security-Policy allows exactly these, by hash ('unsafe-hashes'),
#: and no other inline script (`app.web.headers.viewer_policy`).
_PAGE_HANDLERS: set[str] = set()


def allow_page_handler(source: str) -> str:
    """Declare one inline handler a widget's HTML carries (its exact text); returns it."""
    _PAGE_HANDLERS.add(source)
    return source


def page_handler_hashes() -> tuple[str, ...]:
    """The CSP hash sources of the declared handlers."""
    return tuple(sorted("'sha256-" + base64.b64encode(hashlib.sha256(s.encode()).digest())
                        .decode() + "'" for s in _PAGE_HANDLERS))


def connect(address: str, subprotocols: Sequence[str] | None = None,
            open_timeout: float = 5.0) -> Any:
    """Open a websocket to an internal server (use as `async with` or `await`)."""
    return unix_connect(address, uri="ws://flaplab.internal/",
                        additional_headers={DOOR_HEADER: _SECRET},
                        subprotocols=list(subprotocols) if subprotocols else None,
                        compression=None, max_size=MAX_MESSAGE_BYTES,
                        open_timeout=open_timeout)


def door_header() -> dict[str, str]:
    """The header that opens the door (for in-process clients such as benchmarks)."""
    return {DOOR_HEADER: _SECRET}


def admits(request_headers: Any) -> bool:
    """Whether a handshake's headers carry the secret and ask for a websocket."""
    offered = request_headers.get_all(DOOR_HEADER)
    upgrade = request_headers.get_all("Upgrade")
    if len(offered) != 1 or len(upgrade) != 1:      # two door headers: refused, not a 500
        return False
    return hmac.compare_digest(offered[0].encode(), _SECRET.encode()) and \
        upgrade[0].lower() == "websocket"


@contextlib.contextmanager
def _unix_listener(bound: list[str]) -> Iterator[None]:
    """While active, `websockets.asyncio.server.serve` binds a fresh Unix socket (appended to
    `bound`) instead of host:port, and puts the door in front of `process_request`."""
    def make(original):
        def serve(handler, host=None, port=None, *, process_request=None, **kwargs):
            path = os.path.join(_private_dir(), f"viser-{uuid.uuid4().hex[:16]}.sock")
            bound.append(path)
            return original(handler, unix=True, path=path,
                            process_request=_door(process_request), **kwargs)

        return serve

    with compat.swapped_listener(make):
        yield


def _door(inner):
    """`process_request` that refuses (403) every handshake without the secret, and every
    plain HTTP request, before viser sees it."""

    def process_request(connection: ClientConnection, request):
        if not admits(request.headers):
            return connection.respond(HTTPStatus.FORBIDDEN, REFUSED)
        return inner(connection, request) if inner is not None else None

    return process_request


def _private_dir() -> str:
    """This process's directory for its sockets (0700; removed at exit)."""
    global _run_dir
    if _run_dir is None:
        _run_dir = tempfile.mkdtemp(prefix="flaplab-", dir=_short_tmp())
        os.chmod(_run_dir, 0o700)
        atexit.register(shutil.rmtree, _run_dir, True)
    return _run_dir


def _short_tmp() -> str:
    """A temporary directory whose socket paths fit in sun_path (108 bytes)."""
    tmp = tempfile.gettempdir()
    return tmp if len(tmp) < 60 else "/tmp"
