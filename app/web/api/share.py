"""GET /api/share-link: the link that opens the current shared design in a viewer."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request

from ...state import SharedDesign
from ..share import share_path, share_query
from .deps import get_shared


def share_link(request: Request, shared: Annotated[SharedDesign, Depends(get_shared)]) -> dict:
    """The current design's link: its query, its path, and the absolute URL as this request
    reached the server."""
    design = shared.design
    path = share_path(design)
    return {"query": share_query(design), "path": path,
            "url": str(request.base_url).rstrip("/") + path}


def build_router() -> APIRouter:
    router = APIRouter(tags=["designs"])
    router.add_api_route("/share-link", share_link, methods=["GET"],
                         summary="Link to the current design")
    return router
