"""`create_app(shared, viewer_port)`: the FastAPI application of the one public port."""

from __future__ import annotations

import importlib.resources
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from ..export.files import TurnRecorder
from ..state import SharedDesign
from . import pages, proxy
from .api import analysis, design, export, forces, health, presets, session, share, solve, sweep
from .docs import install_docs
from .errors import install_error_handlers
from .heavy import HeavyPool
from .jobs import SweepService
from .limits import MAX_BODY_BYTES, BodyLimit
from .review import ReviewGate

#: The landing page and its assets: package data of `app` (the repository's static/ folder,
#: linked into the package as app/static), so a wheel serves the same files as a checkout.
STATIC_DIR = Path(str(importlib.resources.files("app").joinpath("static")))

DESCRIPTION = """\
FlapLab's REST API: the crank-driven triple-cylindrical-joint (R-C-C-C) flapping mechanism.
Lengths in mm, angles in deg. A rejected design is HTTP 422 with
`{"reason", "message", "parameter"}`; every other error carries a `reason` too.
In review mode (`python -m app --review`) the routes that change the shared design answer
403 `read-only` unless the request carries the editor cookie or `Authorization: Bearer <token>`.
"""


def create_app(shared: SharedDesign, viewer_port: int, static_dir: Path = STATIC_DIR,
               max_body_bytes: int = MAX_BODY_BYTES, review: ReviewGate | None = None,
               recorder: TurnRecorder | None = None) -> FastAPI:
    """The service: landing page, viewer proxy, /api routes, /docs and /redoc.

    Args:
        shared: the one design every browser and the API see.
        viewer_port: loopback port of the viser server (`Viewer.port`).
        static_dir: landing page directory (only files inside it are ever served).
        max_body_bytes: larger request bodies are refused with 413 before parsing.
        review: who may change the design (default: everyone, no review mode).
        recorder: records HTML exports (default: one of its own, closed at shutdown; a given
            one, e.g. shared with the viewer, is left to its owner).
    """

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        app.state.sweeps.close()
        app.state.heavy.close()
        if recorder is None:
            app.state.recorder.close()

    app = FastAPI(title="FlapLab", version="0.1.0", description=DESCRIPTION,
                  lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.shared = shared
    app.state.viewer_port = viewer_port
    app.state.static_dir = Path(static_dir)
    app.state.recorder = recorder or TurnRecorder()
    app.state.review = review or ReviewGate()
    app.state.heavy = HeavyPool()        # solves, exports and sweeps: 429 busy when full
    app.state.sweeps = SweepService(app.state.heavy)
    install_error_handlers(app)
    for module in (health, session, presets, design, solve, forces, share, export, sweep,
                   analysis):
        app.include_router(module.build_router(), prefix="/api")
    app.include_router(pages.build_router())
    install_docs(app)
    app.include_router(proxy.build_router())
    app.mount("/static", StaticFiles(directory=static_dir), name="static")
    app.add_middleware(BodyLimit, limit=max_body_bytes)
    return app
