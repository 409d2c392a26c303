"""GET /api/health: is the service up, and which design generation is current."""

from __future__ import annotations

from typing import Annotated

import viser
from fastapi import APIRouter, Depends

from ...rooms import Room
from .deps import get_shared


async def health(shared: Annotated[Room, Depends(get_shared)]) -> dict:
    """`ok`, the viser version, and the generation of the default room's design (higher is
    newer)."""
    return {"status": "ok", "viser": viser.__version__,
            "generation": shared.snapshot.generation}


def build_router() -> APIRouter:
    router = APIRouter(tags=["service"])
    router.add_api_route("/health", health, methods=["GET"], summary="Service status")
    return router
