"""GET /api/session: is this a review, and may this browser (or script) change the design."""

from __future__ import annotations

from fastapi import APIRouter, Request

from ..review import request_is_editor


def session(request: Request) -> dict:
    """`review`: the server runs in review mode; `editor`: this request may change the default
    room (the presenter's in review mode; always true outside review rooms). A room's own
    rights are in `GET /api/rooms/{id}`."""
    return {"review": request.app.state.review_mode, "editor": request_is_editor(request)}


def build_router() -> APIRouter:
    router = APIRouter(tags=["service"])
    router.add_api_route("/session", session, methods=["GET"], summary="Review mode and rights")
    return router
