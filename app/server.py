"""`python -m app`: the viewer and the web service on one public port.

The viser server listens on an internal loopback port; FastAPI (uvicorn) serves the landing
page, the API and the viewer's page on the public port and proxies the viewer's websocket.
With `--review`, a random editor token is made and two links are printed: the editor's
(which sets the editor cookie) and the one to share with everyone else, who can watch but
not change anything (see `app.web.review`).
"""

from __future__ import annotations

import contextlib
import gc
import socket
import sys

import uvicorn

from .export.files import TurnRecorder
from .kinematics import PRESETS
from .state import SharedDesign
from .web.review import EDITOR_QUERY, ReviewGate

LOOPBACK = "127.0.0.1"
GRACEFUL_SHUTDOWN_S = 3


def run(host: str = LOOPBACK, port: int = 8000, preset: str = "paper-prototype",
        review: bool = False) -> int:
    """Serve FlapLab until Ctrl-C; returns the process exit code.

    Args:
        host: public interface; the default listens on this machine only.
        port: public port (0: any free port; the URL printed says which).
        preset: the design every browser starts with.
        review: review mode: only the holder of the printed editor link may change the design.
    """
    from .viewer import start_viewer

    try:
        sock = bind_socket(host, port)
    except OSError as err:
        print(f"FlapLab: cannot listen on {host}:{port}: {err.strerror or err}",
              file=sys.stderr)
        return 1
    shared = SharedDesign(PRESETS[preset])
    recorder = TurnRecorder()   # one private recorder for the viewer's and the API's HTML
    viewer = start_viewer(shared, host=LOOPBACK, port=0, recorder=recorder,
                          public_url=public_url(*sock.getsockname()[:2]))
    gate = ReviewGate.start() if review else ReviewGate()
    gate.gui_state = viewer.gui_state   # a refused browser's widget snaps back
    if review:
        viewer.show_read_only_notice()
    try:
        serve(shared, viewer.port, sock, gate, recorder)
    finally:
        viewer.stop()
        recorder.close()
        sock.close()
    return 0


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on host:port (IPv6 when the host is an IPv6 address).

    The protocol is given explicitly: asyncio sets TCP_NODELAY only on sockets whose `proto`
    is IPPROTO_TCP, and without it every small response waits ~40 ms for a delayed ACK.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    sock.set_inheritable(True)
    return sock


def public_url(host: str, port: int) -> str:
    """The URL to open: the host as given, or localhost for a wildcard address."""
    shown = "localhost" if host in ("0.0.0.0", "::", "") else host
    if ":" in shown:
        shown = f"[{shown}]"
    return f"http://{shown}:{port}/"


def review_links(url: str, gate: ReviewGate) -> tuple[str, str]:
    """The editor link (carries the token; keep it) and the viewer link (share it)."""
    return f"{url}viewer/?{EDITOR_QUERY}={gate.token}", f"{url}viewer/"


def serve(shared: SharedDesign, viewer_port: int, sock: socket.socket,
          review: ReviewGate | None = None, recorder: TurnRecorder | None = None) -> None:
    """Run uvicorn on `sock` until SIGINT / SIGTERM, then shut down gracefully."""
    from .web import create_app
    from .web.limits import uvicorn_config

    review = review or ReviewGate()
    host, port = sock.getsockname()[:2]
    url = public_url(host, port)
    print(f"FlapLab is running: open {url}  (viewer {url}viewer/, API docs {url}docs)")
    if review.enabled:
        editor, viewer = review_links(url, review)
        print("Review mode: only the editor can change the design.")
        print(f"  editor link (keep it to yourself): {editor}")
        print(f"  viewer link (share this):          {viewer}")
    print("Press Ctrl-C to stop.", flush=True)
    app = create_app(shared, viewer_port, review=review, recorder=recorder)
    config = uvicorn_config(app, timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S)
    server = uvicorn.Server(config)
    # What startup built (viewer scene, meshes, schemas: ~10^5 objects) lives until exit; a
    # full garbage collection scanning it stalls every request ~0.1 s, so it is left out.
    gc.freeze()
    # uvicorn re-raises the Ctrl-C it handled once its graceful shutdown is done.
    with contextlib.suppress(KeyboardInterrupt):
        server.run(sockets=[sock])
    print("FlapLab stopped.")
