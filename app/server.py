"""`python -m app`: the lab's rooms and the web service on one public port.

FastAPI (uvicorn) serves the pages, the API and viser's page on the public port and proxies
each viewer websocket to its room's viser server. Those servers (one per room, and the HTML
recorder's) have no TCP port at all (`app.guarded_viser`), so the public port is the only
door. Every browser that opens the printed URL gets a room of its own; at most `max_rooms`
are open, and a room nobody has been in for `idle_minutes` closes.

With `--review`, one presenter room is opened with a random editor token, and two links are
printed: the editor's (which sets the editor cookie) and the one to share with everyone
else, who follow but cannot change anything (see `app.web.review`).
"""

from __future__ import annotations

import contextlib
import gc
import logging
import signal
import socket
import sys
from collections.abc import Iterable

import uvicorn

from .kinematics import PRESETS
from .kinematics.sweep import warm_up_in_background
from .rooms import (
    DEFAULT_MAX_BROWSERS,
    DEFAULT_MAX_BROWSERS_PER_ROOM,
    DEFAULT_MAX_ROOMS,
    Room,
    RoomRegistry,
    new_token,
)
from .turn_recorder import TurnRecorder
from .web.doors import WILDCARDS, allowed_hosts
from .web.pages import room_path
from .web.review import EDITOR_QUERY

LOOPBACK = "127.0.0.1"
GRACEFUL_SHUTDOWN_S = 3
DEFAULT_IDLE_MINUTES = 15.0


def run(host: str = LOOPBACK, port: int = 8000, preset: str = "paper-prototype",
        review: bool = False, max_rooms: int = DEFAULT_MAX_ROOMS,
        allowed: Iterable[str] = (), idle_minutes: float = DEFAULT_IDLE_MINUTES,
        max_viewers: int = DEFAULT_MAX_BROWSERS,
        max_viewers_per_room: int = DEFAULT_MAX_BROWSERS_PER_ROOM) -> int:
    """Serve FlapLab until Ctrl-C; returns the process exit code.

    Args:
        host: public interface; the default listens on this machine only.
        port: public port (0: any free port; the URL printed says which).
        preset: the design every new room starts with.
        review: review mode: one presenter room, which only the holder of the printed editor
            link may change.
        max_rooms: at most this many rooms at once.
        allowed: more Host names to answer (besides the bound address and loopback); on
            a wildcard address the first one is the name in the printed URL and the links
            (what other machines use to reach this one).
        idle_minutes: a room nobody has been in for this long closes.
        max_viewers, max_viewers_per_room: caps on connected viewer pages.
    """
    configure_logging()
    try:
        sock = bind_socket(host, port)
    except OSError as err:
        print(f"FlapLab: cannot listen on {host}:{port}: {err.strerror or err}",
              file=sys.stderr)
        return 1
    warm_up_in_background()     # the compiled sweep, so that the first map is fast
    allowed = list(allowed)
    url = lab_url(*sock.getsockname()[:2], allowed)
    recorder = TurnRecorder()   # one private recorder for the viewers' and the API's HTML
    rooms = RoomRegistry(PRESETS[preset], open_face=viewer_factory(url, recorder),
                         max_rooms=max_rooms, idle_s=idle_minutes * 60.0)
    try:
        rooms.open_default(editor_token=new_token() if review else None)
        serve(rooms, sock, url, recorder, allowed_hosts(host, allowed), review,
              max_viewers, max_viewers_per_room)
    finally:
        rooms.close_all()
        recorder.close()
        sock.close()
    return 0


#: Every line of FlapLab's own log: when, how bad, where; the rooms' lines name their room.
LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s [%(threadName)s]: %(message)s"


def configure_logging() -> None:
    """Timestamped log lines for FlapLab's own loggers (uvicorn keeps its own)."""
    log = logging.getLogger("app")
    if not log.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter(LOG_FORMAT))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False


def viewer_factory(url: str, recorder: TurnRecorder):
    """`open_face` for the registry: a live viewer of the room, with its two links."""
    from .viewer import start_viewer

    def open_face(room: Room):
        return start_viewer(room, public_url=url, recorder=recorder,
                            invite_link=room_url(url, room))

    return open_face


def heavy_downloads(pool) -> None:
    """The viewers' download buttons take their places in the web face's bounded heavy
    queue (`app.web.heavy.HeavyPool`), like the API's exports: past it, refused at once."""
    from .viewer import downloads
    from .web.heavy import Busy

    def run(work):
        try:
            return pool.submit(work).result()
        except Busy as err:
            raise downloads.DownloadBusy(str(err)) from None

    downloads.run_heavy = run


def room_url(url: str, room: Room) -> str:
    """The absolute address of a room (its "invite to this room" link)."""
    return url.rstrip("/") + room_path(room.id)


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


def lab_url(bound: str, port: int, allowed: list[str]) -> str:
    """The URL printed and written in links: on a wildcard address, the first allowed name
    (what other machines use to reach this one) if there is one."""
    return public_url(allowed[0] if bound in WILDCARDS and allowed else bound, port)


def public_url(host: str, port: int) -> str:
    """The URL to open: the host as given, or localhost for a wildcard address."""
    shown = "localhost" if host in WILDCARDS else host.strip("[]")
    if ":" in shown:
        shown = f"[{shown}]"
    return f"http://{shown}:{port}/"


class Terminated(Exception):
    """SIGTERM arrived (raised by its handler once uvicorn has shut down)."""


def _terminated(signum: int, frame: object) -> None:
    raise Terminated()


def review_links(url: str, room: Room) -> tuple[str, str]:
    """The editor link (carries the token; keep it) and the viewer link (share it)."""
    viewer = room_url(url, room)
    return f"{viewer}?{EDITOR_QUERY}={room.editor_token}", viewer


def running_line(url: str, review: bool = False) -> str:
    """The first line printed: where the lab is, and whose room a browser opens there."""
    rooms_note = ("every browser joins the presenter's room" if review
                  else "a room of its own for each browser")
    return (f"FlapLab is running: open {url}  ({rooms_note}; about {url}about, API docs "
            f"{url}docs)")


def serve(rooms: RoomRegistry, sock: socket.socket, url: str, recorder: TurnRecorder,
          hosts: frozenset[str], review: bool = False,
          max_viewers: int = DEFAULT_MAX_BROWSERS,
          max_viewers_per_room: int = DEFAULT_MAX_BROWSERS_PER_ROOM) -> None:
    """Run uvicorn on `sock` until SIGINT / SIGTERM, then shut down gracefully."""
    from .web import create_app
    from .web.limits import uvicorn_config

    print(running_line(url, review))
    if review:
        editor, viewer = review_links(url, rooms.default)
        print("Review mode: only the editor can change the design; everyone else follows.")
        print(f"  editor link (keep it to yourself): {editor}")
        print(f"  viewer link (share this):          {viewer}")
    if sock.getsockname()[0] in WILDCARDS:
        print("Other machines must use an allowed host name; add theirs with --allowed-host "
              f"(now: {', '.join(sorted(hosts))}).")
    print("Press Ctrl-C to stop.", flush=True)
    app = create_app(rooms, recorder=recorder, hosts=hosts, public_url=url,
                     review_mode=review, max_viewers=max_viewers,
                     max_viewers_per_room=max_viewers_per_room)
    heavy_downloads(app.state.heavy)
    config = uvicorn_config(app, timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S)
    server = uvicorn.Server(config)
    # What startup built (modules, the default room's scene, meshes, schemas: ~10^5 objects)
    # lives until exit; a full garbage collection scanning it stalls every request
    # (benchmarks/bench_responsiveness.py measures the latency: docs/benchmarks.md).
    gc.collect()
    gc.freeze()
    # uvicorn re-raises the signal it handled once its graceful shutdown is done: Ctrl-C as
    # KeyboardInterrupt, SIGTERM through the handler below, so both end the same way (the
    # rooms closed, the socket directory removed, exit code 0).
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        with contextlib.suppress(KeyboardInterrupt, Terminated):
            server.run(sockets=[sock])
    finally:
        signal.signal(signal.SIGTERM, previous)
    print("FlapLab stopped.")
