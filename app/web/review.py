"""Review rooms: one editor changes the design, every other browser follows (enforced here).

A room is a review when it has an editor token (`Room.editor_token`): the presenter's room
of `python -m app --review`, or a room made with `POST /api/rooms {"review": true}`. The
editor is whoever holds the token, as the room's editor cookie `flaplab_editor_<room id>`
(set by opening the editor link `/r/<id>/?editor=<token>`; HttpOnly, SameSite=Strict) or as
an `Authorization: Bearer <token>` header (scripts). Everyone else is read-only there: the
routes that change the room answer 403 `read-only`, and the viewer websocket proxy drops
their GUI messages, snaps their widget back, tells them why, and shows their controls
disabled (see `app.web.proxy`).

Outside review rooms everyone edits.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from fastapi import HTTPException, Request

from ..rooms import Room
from .errors import error_body

EDITOR_COOKIE_PREFIX = "flaplab_editor_"
EDITOR_QUERY = "editor"


@dataclass(frozen=True)
class Refusal:
    """One viewer message dropped because its browser is read-only.

    Attributes:
        message_type: viser's message class name, e.g. "GuiUpdateMessage".
        uuid: the GUI element it targeted, if any.
        updates: the properties it tried to set (e.g. {"value": 1.7}); empty if none.
    """

    message_type: str
    uuid: str | None = None
    updates: Mapping[str, Any] = field(default_factory=dict)


#: Told of every refusal, in a worker thread: listener(room_id, refusal).
RefusalListener = Callable[[str, Refusal], None]


def editor_cookie(room_id: str) -> str:
    """The name of the cookie that carries the editor token of room `room_id`."""
    return EDITOR_COOKIE_PREFIX + room_id


def bearer_token(headers: Mapping[str, str]) -> str | None:
    """The token of an `Authorization: Bearer <token>` header, if any."""
    scheme, _, credential = headers.get("authorization", "").partition(" ")
    return credential.strip() if scheme.lower() == "bearer" else None


def is_editor(room: Room, cookies: Mapping[str, str], headers: Mapping[str, str]) -> bool:
    """Whether a request or websocket may change `room` (always, outside review rooms)."""
    return room.is_editor((cookies.get(editor_cookie(room.id)), bearer_token(headers)))


def request_is_editor(request: Request) -> bool:
    """Whether this request may change the default room (the presenter's, in review mode)."""
    return is_editor(request.app.state.rooms.default, request.cookies, request.headers)


def require_editor(request: Request) -> None:
    """Dependency: 403 `read-only` unless the request may change the default room."""
    if not request_is_editor(request):
        raise read_only()


def read_only() -> HTTPException:
    return HTTPException(403, detail=error_body(
        "read-only", "This room is a review: only its editor may change the design. Open "
        "the editor link, or send Authorization: Bearer <token>."))
