"""Review mode: one editor changes the design, every other browser watches (enforced here).

    gate = ReviewGate.start()           # review mode, with a fresh random editor token
    gate = ReviewGate()                 # no review mode: everyone may edit (the default)

The editor is whoever holds the token, as the `flaplab_editor` cookie (set by opening the
editor link `/viewer/?editor=<token>`; HttpOnly, SameSite=Strict) or as an
`Authorization: Bearer <token>` header (scripts). In review mode everyone else is read-only:
the routes that change the shared design answer 403 `read-only`, and the viewer websocket
proxy drops their GUI messages (see `app.web.proxy`).

Re-sync hook (for the viewer): a browser whose slider change was dropped still shows its own
value. After each refusal the proxy
  1. asks `gate.gui_state(uuid)` for the server's current properties of that GUI element
     (e.g. {"value": 1.5}) and sends them to that one browser, so its widget snaps back; and
  2. calls every `gate.on_refused(listener)` listener with a `Refusal`, in a worker thread.
Both are optional; `app.server` sets `gui_state` to the viewer's `Viewer.gui_state`.
"""

from __future__ import annotations

import logging
import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from fastapi import HTTPException, Request

from .errors import error_body

EDITOR_COOKIE = "flaplab_editor"
EDITOR_QUERY = "editor"
TOKEN_BYTES = 24
log = logging.getLogger(__name__)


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


GuiState = Callable[[str], "dict[str, Any] | None"]
RefusalListener = Callable[[Refusal], None]


class ReviewGate:
    """Who may change the shared design. Without a token (the default) everyone may."""

    def __init__(self, token: str | None = None):
        self.token = token
        self.gui_state: GuiState | None = None
        self._listeners: list[RefusalListener] = []

    @classmethod
    def start(cls) -> ReviewGate:
        """Review mode with a fresh random editor token."""
        return cls(secrets.token_urlsafe(TOKEN_BYTES))

    @property
    def enabled(self) -> bool:
        return self.token is not None

    def matches(self, candidate: str | None) -> bool:
        """Whether `candidate` is the editor token (constant-time comparison)."""
        if self.token is None or not candidate:
            return False
        return secrets.compare_digest(candidate.encode(), self.token.encode())

    def is_editor(self, cookies: Mapping[str, str], headers: Mapping[str, str]) -> bool:
        """Editor rights of a request or websocket: everyone outside review mode, else the
        holder of the token (cookie or bearer header)."""
        if not self.enabled:
            return True
        scheme, _, credential = headers.get("authorization", "").partition(" ")
        bearer = credential.strip() if scheme.lower() == "bearer" else None
        return self.matches(cookies.get(EDITOR_COOKIE)) or self.matches(bearer)

    def on_refused(self, listener: RefusalListener) -> None:
        """Call `listener(refusal)` after each dropped viewer message (in a worker thread)."""
        self._listeners.append(listener)

    def refused(self, refusal: Refusal) -> None:
        """Tell every listener; a failing listener is logged, never raised to the proxy."""
        for listener in list(self._listeners):
            try:
                listener(refusal)
            except Exception:
                log.exception("review: refusal listener failed")

    def state_of(self, uuid: str) -> dict[str, Any] | None:
        """The server's current properties of a GUI element, from `gui_state` (or None)."""
        if self.gui_state is None:
            return None
        try:
            return self.gui_state(uuid)
        except Exception:
            log.exception("review: gui_state failed")
            return None


def get_review(request: Request) -> ReviewGate:
    return request.app.state.review


def request_is_editor(request: Request) -> bool:
    return get_review(request).is_editor(request.cookies, request.headers)


def require_editor(request: Request) -> None:
    """Dependency: 403 `read-only` unless the request may change the shared design."""
    if not request_is_editor(request):
        raise read_only()


def read_only() -> HTTPException:
    return HTTPException(403, detail=error_body(
        "read-only", "This FlapLab runs in review mode: only the editor may change the "
        "design. Open the editor link, or send Authorization: Bearer <token>."))
