"""Rooms over the API: POST /api/rooms opens one, GET /api/rooms/{id} describes one.

Room ids are never listed: knowing an id is the right to join its room. A room made here
starts on the paper prototype (or `preset`) with the body's design fields on top; with
`"review": true` it is a review room and the answer carries its editor token and editor
link, once (keep them: they are not shown again). A room nobody enters closes after the
idle time, like any other. In review mode only the presenter may open rooms.

(No `from __future__ import annotations` here: FastAPI must see the generated model class in
the handler's signature, which is built inside `build_router`.)
"""

import asyncio
import functools
from typing import Annotated

from fastapi import APIRouter, Body, Depends, HTTPException, Request
from pydantic import BaseModel, Field, create_model

from ...kinematics import DesignError
from ...rooms import Room, RoomsBusy, RoomsFull, new_token
from ..errors import design_rejected, error_body
from ..pages import room_path
from ..review import EDITOR_QUERY, is_editor, require_editor
from ..schemas import ErrorBody, design_patch_model
from .deps import absolute_url, body_design, get_room, get_rooms
from .design import ERRORS, room_design


@functools.cache
def room_request_model() -> type[BaseModel]:
    """A design patch on the paper prototype (or `preset`), and whether it is a review."""
    return create_model(
        "RoomRequest", __base__=design_patch_model(),
        __doc__="A new room: its start design (the paper prototype plus these changes).",
        review=(bool, Field(False, strict=True, description=(
            "A review room: only the holder of the editor token (returned once) may change "
            "it; everyone else follows."))))


def room_dict(request: Request, room: Room) -> dict:
    """A room's description: id, links, review, this request's rights, browsers, design."""
    return {"id": room.id, "url": absolute_url(request, f"/api/rooms/{room.id}"),
            "review": room.review, "editor": is_editor(room, request.cookies, request.headers),
            "browsers": get_rooms(request).browsers(room), **room_design(request, room)}


def get_room_summary(request: Request, room: Annotated[Room, Depends(get_room)]) -> dict:
    """Room `room_id`: its links, whether it is a review (and whether this request may edit
    it), how many browsers are in it, and its design."""
    return room_dict(request, room)


def build_router() -> APIRouter:
    request_model = room_request_model()

    async def create_room(request: Request,
                          body: Annotated[request_model, Body()]) -> dict:  # type: ignore[valid-type]
        """Open a new room (201): `id`, `url` (this resource), `invite_url` (the room's page,
        to open or pass on), its design, and for a review room `editor_token` and
        `editor_url` (once). 503 `lab-full` when no room can be opened, 429 `busy` when
        rooms are being opened faster than they can be built."""
        design = body_design(body, get_rooms(request).default)
        token = new_token() if body.review else None
        try:
            get_rooms(request).check(design)     # the API rejects failing designs (422)
            room = await asyncio.to_thread(get_rooms(request).create, design,
                                           editor_token=token)
        except DesignError as err:
            raise design_rejected(err) from None
        except RoomsFull as err:
            raise HTTPException(503, detail=error_body("lab-full", str(err)),
                                headers={"Retry-After": "30"}) from None
        except RoomsBusy as err:
            raise HTTPException(429, detail=error_body("busy", str(err)),
                                headers={"Retry-After": "5"}) from None
        out = room_dict(request, room)
        if token is not None:
            out["editor"] = True
            out["editor_token"] = token
            out["editor_url"] = absolute_url(request, f"{room_path(room.id)}?"
                                             f"{EDITOR_QUERY}={token}")
        return out

    router = APIRouter(tags=["rooms"])
    router.add_api_route("/rooms", create_room, methods=["POST"], status_code=201,
                         summary="Open a room", dependencies=[Depends(require_editor)],
                         responses={**ERRORS, 503: {"model": ErrorBody,
                                                    "description": "The lab is full"}})
    router.add_api_route("/rooms/{room_id}", get_room_summary, methods=["GET"],
                         summary="A room", responses=ERRORS)
    return router
