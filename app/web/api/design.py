"""The design of a room: GET and PUT /api/design (the default room) and
/api/rooms/{id}/design (any open room).

`/api/design` works on one default room, opened when the service starts: the presenter's
room in review mode; otherwise a room of its own that scripts change and anyone can watch
at its `invite_url`. Browsers that open the lab get rooms of their own, which `/api/design`
does not touch.

(No `from __future__ import annotations` here: FastAPI must see the generated model class in
the handler's signature, which is built inside `build_router`.)
"""

from typing import Annotated

from fastapi import APIRouter, Body, Depends, Request
from pydantic import BaseModel

from ...kinematics import PRESETS, DesignError
from ...rooms import Room, Snapshot
from ..errors import design_rejected
from ..pages import room_path
from ..review import is_editor, read_only, require_editor
from ..schemas import ErrorBody, design_model, design_patch_model, patch_changes
from ..share import share_path
from .deps import absolute_url, get_room, get_shared

Shared = Annotated[Room, Depends(get_shared)]
InRoom = Annotated[Room, Depends(get_room)]
ERRORS = {422: {"model": ErrorBody, "description": "Rejected design or invalid input"},
          403: {"model": ErrorBody, "description": "Read-only (a review room)"},
          404: {"model": ErrorBody, "description": "No open room has this id"}}


def snapshot_dict(snap: Snapshot) -> dict:
    """The shared state as JSON: generation, design, summary, warnings, failures (what a
    design shown failing in the viewer fails; empty when accepted) and the share path."""
    cycle = snap.cycle
    return {"generation": snap.generation, "source": snap.source,
            "design": snap.design.as_dict(), "summary": cycle.summary.as_dict(),
            "warnings": [w.as_dict() for w in cycle.warnings],
            "failures": [e.as_dict() for e in getattr(cycle, "failures", ())],
            "share_path": share_path(snap.design)}


def room_design(request: Request, room: Room) -> dict:
    """A room's design state, with the room's id and address (`invite_url`)."""
    return {**snapshot_dict(room.snapshot), "room": room.id,
            "invite_url": absolute_url(request, room_path(room.id))}


def require_room_editor(request: Request, room: InRoom) -> None:
    """Dependency: 403 `read-only` unless the request may change the path's room (checked
    before the body is read)."""
    if not is_editor(room, request.cookies, request.headers):
        raise read_only()


def change_design(request: Request, room: Room, patch: BaseModel) -> dict:
    """Apply a patch to a room (422 for a rejected design, which changes nothing)."""
    preset, changes = patch_changes(patch)
    base = PRESETS[preset] if preset else room.design
    try:
        room.propose(base.replace(**changes) if changes else base, source="api")
    except DesignError as err:
        raise design_rejected(err) from None
    return room_design(request, room)


def build_router() -> APIRouter:
    patch_model = design_patch_model()

    def get_design(request: Request, shared: Shared) -> dict:
        """The default room's design (its `design` object can be sent back to PUT as it
        is); `invite_url` opens that room in a browser."""
        return room_design(request, shared)

    def put_design(request: Request, shared: Shared,
                   patch: Annotated[patch_model, Body()]) -> dict:  # type: ignore[valid-type]
        """Change the default room's design: every browser in it updates.

        The body holds any subset of the parameters; the others keep their current values,
        or those of `preset` when one is named. A rejected design changes nothing (422).
        In review mode only the editor may (403 `read-only` otherwise).
        """
        return change_design(request, shared, patch)

    def get_room_design(request: Request, room: InRoom) -> dict:
        """The design of room `room_id`."""
        return room_design(request, room)

    def put_room_design(request: Request, room: InRoom,
                        patch: Annotated[patch_model, Body()]) -> dict:  # type: ignore[valid-type]
        """Change the design of room `room_id` (as PUT /api/design; in a review room only
        its editor may)."""
        return change_design(request, room, patch)

    router = APIRouter(tags=["designs"])
    router.add_api_route("/design", get_design, methods=["GET"],
                         summary="The default room's design", response_model=None)
    router.add_api_route("/design", put_design, methods=["PUT"], responses=ERRORS,
                         summary="Change the default room's design",
                         dependencies=[Depends(require_editor)])
    router.add_api_route("/rooms/{room_id}/design", get_room_design, methods=["GET"],
                         responses=ERRORS, summary="A room's design", response_model=None)
    router.add_api_route("/rooms/{room_id}/design", put_room_design, methods=["PUT"],
                         responses=ERRORS, summary="Change a room's design",
                         dependencies=[Depends(require_room_editor)])
    router.add_api_route("/schema/design", design_schema, methods=["GET"],
                         summary="JSON schema of a design (bounds, units, help)")
    return router


def design_schema() -> dict:
    """The JSON schema of a complete design: each field's bounds, unit, step, group and help."""
    model: type[BaseModel] = design_model()
    return model.model_json_schema()
