"""Dependencies shared by the routers: the rooms, the recorder, the sweep service, the design
a request names, and absolute links."""

from __future__ import annotations

from fastapi import HTTPException, Request
from pydantic import BaseModel

from ...kinematics import PRESETS, Design, DesignError
from ...rooms import Room, RoomRegistry
from ...turn_recorder import TurnRecorder
from ..doors import link_base
from ..errors import bad_parameter, design_rejected, error_body
from ..jobs import SweepService
from ..lookups import charge_miss
from ..schemas import patch_changes
from ..share import DEFAULT_PRESET


def get_rooms(request: Request) -> RoomRegistry:
    return request.app.state.rooms


def get_shared(request: Request) -> Room:
    """The default room: what `/api/design` and the routes without a room work on (the
    presenter's room in review mode)."""
    return get_rooms(request).default


def get_room(request: Request, room_id: str) -> Room:
    """The open room `room_id` of the path.

    Raises:
        HTTPException: 404 `not-found` when no open room has this id; 429 `busy` when this
            client misses too often (`app.web.lookups`).
    """
    room = get_rooms(request).get(room_id)
    if room is None:
        charge_miss(request)            # existence checks are rate-limited (429)
        raise HTTPException(404, detail=error_body(
            "not-found", "No open room has this id: it may have closed (a room closes when "
            "nobody has been in it for a while), or the id is mistyped.", "room_id"))
    return room


def absolute_url(request: Request, path: str) -> str:
    """`path` on this service, absolute, with an allowed host (never an arbitrary Host)."""
    base = link_base(request.headers.get("host"), request.app.state.allowed_hosts,
                     request.app.state.public_url)
    return base.rstrip("/") + path


def get_recorder(request: Request) -> TurnRecorder:
    return request.app.state.recorder


def query_design(query: BaseModel, shared: Room) -> Design:
    """The design a GET's parsed query names (`preset`, `from_shared` and changes, read as
    `body_design` reads a body), else the shared design.

    Raises:
        HTTPException: 422 for a design the core rejects.
    """
    preset, changes = patch_changes(query)
    return shared.design if preset is None and not changes else body_design(query, shared)


def body_design(body: BaseModel, shared: Room) -> Design:
    """The design a request body names: the paper prototype, `preset` or (with `from_shared`)
    the shared design, with the body's design fields on top.

    Raises:
        HTTPException: 422 for `preset` together with `from_shared`, or a rejected design.
    """
    preset, changes = patch_changes(body)
    from_shared = bool(getattr(body, "from_shared", False))
    if preset and from_shared:
        raise bad_parameter("from_shared", "Give either preset or from_shared, not both.")
    base = shared.design if from_shared else PRESETS[preset or DEFAULT_PRESET]
    try:
        return base.replace(**changes) if changes else base
    except DesignError as err:
        raise design_rejected(err) from None


def get_sweeps(request: Request) -> SweepService:
    return request.app.state.sweeps
