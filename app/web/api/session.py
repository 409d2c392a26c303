"""GET /api/session: is this a review, and may this browser (or script) change the design."""

from __future__ import annotations

from fastapi import APIRouter, Request

from ..review import get_review, request_is_editor


def session(request: Request) -> dict:
    """`review`: the server runs in review mode; `editor`: this request may change the shared
    design (always true outside review mode)."""
    return {"review": get_review(request).enabled, "editor": request_is_editor(request)}


def build_router() -> APIRouter:
    router = APIRouter(tags=["service"])
    router.add_api_route("/session", session, methods=["GET"], summary="Review mode and rights")
    return router
