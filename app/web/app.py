"""`create_app(rooms)`: the FastAPI application of the one public port."""

from __future__ import annotations

import asyncio
import contextlib
import importlib.resources
import logging
from collections.abc import AsyncIterator, Iterable
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from ..rooms import DEFAULT_MAX_BROWSERS, DEFAULT_MAX_BROWSERS_PER_ROOM, Room, RoomRegistry
from ..turn_recorder import TurnRecorder
from . import pages, proxy, viser_client
from .api import (
    analysis,
    design,
    export,
    forces,
    health,
    presets,
    session,
    share,
    solve,
    sweep,
)
from .api import compare as compare_api
from .api import rooms as rooms_api
from .docs import install_docs
from .doors import Doors, allowed_hosts, allowed_ports
from .errors import install_error_handlers
from .head import HeadAsGet
from .headers import SecurityHeaders
from .heavy import HeavyPool
from .jobs import SweepService
from .limits import MAX_BODY_BYTES, BodyLimit
from .lookups import MissBook
from .proxy import DEFAULT_FIRST_CAMERA_S
from .sockets import DEFAULT_IDLE_RECLAIM_S, SocketBook

#: The pages' assets: package data of `app` (the repository's static/ folder, linked into the
#: package as app/static), so a wheel serves the same files as a checkout.
STATIC_DIR = Path(str(importlib.resources.files("app").joinpath("static")))
#: How often empty rooms are looked at (they close after the registry's idle time).
EXPIRY_CHECK_S = 30.0
log = logging.getLogger(__name__)

DESCRIPTION = """\
FlapLab's REST API: the crank-driven triple-cylindrical-joint (R-C-C-C) flapping mechanism.
Lengths in mm, angles in deg. A rejected design is HTTP 422 with
`{"reason", "message", "parameter"}`; every other error carries a `reason` too.

Every browser that opens the lab gets a room of its own (`/r/<id>/`). `/api/design` works on
one default room (the presenter's in review mode); `/api/rooms` opens rooms and
`/api/rooms/{id}/design` reads or changes any open room whose id you know.
In review rooms (`python -m app --review`, or `POST /api/rooms {"review": true}`) the routes
that change the room answer 403 `read-only` unless the request carries the room's editor
cookie or `Authorization: Bearer <token>`. Requests whose Host is not an allowed name get
400 `host-not-allowed`; state changes from another site's page (Origin) get 403
`cross-origin`.
"""


def create_app(rooms: RoomRegistry | Room, static_dir: Path = STATIC_DIR,
               max_body_bytes: int = MAX_BODY_BYTES, recorder: TurnRecorder | None = None,
               hosts: Iterable[str] | None = None, public_url: str = "http://127.0.0.1/",
               review_mode: bool = False, max_viewers: int = DEFAULT_MAX_BROWSERS,
               max_viewers_per_room: int = DEFAULT_MAX_BROWSERS_PER_ROOM,
               first_camera_s: float = DEFAULT_FIRST_CAMERA_S,
               idle_reclaim_s: float = DEFAULT_IDLE_RECLAIM_S) -> FastAPI:
    """The service: the rooms' pages and viewer proxy, /api routes and /docs.

    Args:
        rooms: the rooms (their default room is opened here, if it is not yet). A single
            `Room` makes a registry whose default room it is, without viewers (API tests).
        static_dir: pages' assets directory (only files inside it are ever served).
        max_body_bytes: larger request bodies are refused with 413 before parsing.
        recorder: records HTML exports (default: one of its own, closed at shutdown; a given
            one, e.g. shared with the viewers, is left to its owner).
        hosts: the Host names answered (default: `doors.allowed_hosts()`, the loopback
            names); anything else gets 400.
        public_url: the URL printed at start: absolute links use it when a request's Host
            cannot be used.
        review_mode: `/` leads to the default room, the presenter's (a review room), and
            rooms are opened by the presenter only.
        max_viewers, max_viewers_per_room: caps on proxied viewer sockets.
        first_camera_s: a viewer socket without a camera message by then is closed.
        idle_reclaim_s: when the lab is full, a room whose sockets have all been silent this
            long is reclaimed before anyone is turned away.
    """
    registry = rooms if isinstance(rooms, RoomRegistry) else _single(rooms)
    registry.open_default()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        reaper = asyncio.create_task(_expire_rooms(registry))
        yield
        reaper.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await reaper
        app.state.sweeps.close()
        app.state.heavy.close()
        if recorder is None:
            app.state.recorder.close()

    app = FastAPI(title="FlapLab", version="0.1.0", description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.rooms = registry
    app.state.sockets = SocketBook(max_viewers_per_room, max_viewers,
                                   idle_reclaim_s=idle_reclaim_s)
    app.state.first_camera_s = first_camera_s
    app.state.lookups = MissBook()
    registry.reclaimer = app.state.sockets
    app.state.review_mode = review_mode
    app.state.refusal_listeners = []
    app.state.allowed_hosts = frozenset(hosts) if hosts is not None else allowed_hosts()
    app.state.public_url = public_url
    app.state.static_dir = Path(static_dir)
    app.state.recorder = recorder or TurnRecorder()
    app.state.heavy = HeavyPool()        # solves, exports and sweeps: 429 busy when full
    app.state.sweeps = SweepService(app.state.heavy)
    install_error_handlers(app)
    for module in (health, session, presets, design, rooms_api, solve, forces, share, export,
                   sweep, analysis):
        app.include_router(module.build_router(), prefix="/api")
    app.include_router(compare_api.build_router(), prefix="/api")
    app.include_router(pages.build_router())
    app.include_router(viser_client.build_router())
    install_docs(app)
    app.include_router(proxy.build_router())
    app.mount("/static", StaticFiles(directory=static_dir), name="static")
    app.add_middleware(HeadAsGet)        # HEAD answers as GET, without the body
    app.add_middleware(BodyLimit, limit=max_body_bytes)
    app.state.allowed_ports = allowed_ports(public_url)
    app.add_middleware(Doors, allowed=app.state.allowed_hosts, ports=app.state.allowed_ports)
    app.add_middleware(SecurityHeaders)
    return app


def _single(room: Room) -> RoomRegistry:
    """A registry without viewers whose default room is `room`."""
    registry = RoomRegistry(room.design, samples=room.samples)
    registry.adopt_default(room)
    return registry


async def _expire_rooms(registry: RoomRegistry) -> None:
    """Close rooms that have been empty for the registry's idle time, every little while."""
    while True:
        await asyncio.sleep(min(EXPIRY_CHECK_S, max(registry.idle_s / 4, 0.05)))
        try:
            closed = await asyncio.to_thread(registry.expire)
        except Exception:
            log.exception("rooms: expiry failed")
            continue
        if closed:
            log.info("rooms: closed %d empty room(s)", len(closed))
