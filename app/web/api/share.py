"""GET /api/share-link: the "share this design" link of the default room's design."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request

from ...rooms import Room
from ..share import share_path, share_query
from .deps import absolute_url, get_shared


def share_link(request: Request, shared: Annotated[Room, Depends(get_shared)]) -> dict:
    """The default room's design as a link: its query, its path, and the absolute URL (on
    an allowed host name). Opening it gives a new room with a copy of the design."""
    design = shared.design
    path = share_path(design)
    return {"query": share_query(design), "path": path, "url": absolute_url(request, path)}


def build_router() -> APIRouter:
    router = APIRouter(tags=["designs"])
    router.add_api_route("/share-link", share_link, methods=["GET"],
                         summary="Link to the current design")
    return router
