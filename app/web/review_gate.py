"""Review rooms in the viewer proxy: what a read-only browser's socket may send, and what it
is shown (the rules of `app.web.review`, applied to viser's wire).

A read-only browser's messages pass only if `viser_wire.allowed_read_only` says so (camera
and replies), or they act for that browser only: a press of a button of `Face.personal_ids`
(its downloads) or an input of its own GUI (viser's per-browser `client.gui`: its view
controls, axes, trails, frame and zoom). A dropped GUI update is answered, to that browser
only, with the current state of the element (`Face.gui_state`) and a notification that
says why, and the app's refusal listeners run. Each browser of a review room sees the
shared GUI through its own `GuiRewrite`: the room's controls arrive disabled for a read-only
browser, and the notice line says "view only, following the presenter", or to the editor,
"presenting, N following".
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from typing import TYPE_CHECKING

from .. import guarded_viser
from ..rooms import Room
from .review import Refusal
from .viser_frames import GuiRewrite, markdown_props, notification_frame
from .viser_wire import ClientMessage, allowed_read_only, gui_update_frame, read_client_message

if TYPE_CHECKING:
    from .proxy import Conn
    from .sockets import SocketBook

REFUSAL_NOTE_EVERY_S = 4.0       # at most one "view only" notification per browser per 4 s
FOLLOWER_NOTICE = ("**View only**, following the presenter: the design and the playback "
                   "are the presenter's, so these controls are disabled.")
REFUSAL_NOTE = ("You are following the presenter: only the presenter's link can change this "
                "room, so your change was not applied.")
log = logging.getLogger(__name__)


def presenter_notice(followers: int) -> str:
    """The editor's line in a review room."""
    who = "nobody follows yet" if followers == 0 else \
        f"{followers} following" if followers > 1 else "1 following"
    return f"**Presenting**: {who} (view only). Your changes show in every browser here."


def review_rewrite(editor: bool, face) -> GuiRewrite:
    """This browser's view of a review room's GUI: its notice line, and for a read-only
    browser every control disabled."""
    text = presenter_notice(0) if editor else FOLLOWER_NOTICE
    disabled = () if editor else face.control_ids()
    return GuiRewrite(disabled, {face.notice_id: markdown_props(text)})


async def refresh_banners(book: SocketBook, room: Room) -> None:
    """Tell the editors of a review room how many browsers follow them."""
    if not room.review or room.face is None:
        return
    conns = book.conns(room.id)
    props = markdown_props(presenter_notice(sum(not c.editor for c in conns)))
    for conn in conns:
        if conn.editor and conn.rewrite is not None:
            conn.rewrite.override(room.face.notice_id, props)   # for the replay, if to come
            if conn.replayed:
                with contextlib.suppress(Exception):
                    await conn.send(gui_update_frame(room.face.notice_id, props))


async def admit_read_only(data: bytes | str, conn: Conn) -> bool:
    """Whether a read-only browser's frame may pass; if not, snap its widget back, say why
    (at most every few seconds) and tell the refusal listeners."""
    decoded = read_client_message(data)
    if allowed_read_only(decoded) or _acts_for_itself(decoded, conn):
        return True
    refusal = Refusal(decoded.type if decoded else "undecodable",
                      decoded.uuid if decoded else None, decoded.updates if decoded else {})
    face = conn.room.face
    if face is not None and refusal.uuid is not None \
            and refusal.message_type == "GuiUpdateMessage":
        state = await asyncio.to_thread(_state_of, face, refusal.uuid)
        if state:
            await conn.send(gui_update_frame(refusal.uuid, state))
    now = time.monotonic()
    if now - conn.noted_at >= REFUSAL_NOTE_EVERY_S:
        conn.noted_at = now
        await conn.send(notification_frame("View only", REFUSAL_NOTE, auto_close_seconds=6.0))
    listeners = list(conn.ws.app.state.refusal_listeners)
    if listeners:
        await asyncio.to_thread(_tell, listeners, conn.room.id, refusal)
    return False


def _acts_for_itself(decoded: ClientMessage | None, conn: Conn) -> bool:
    """A press of a button that acts for this browser only (a download: exactly
    {"value": true}, so that no other property of the shared element can change), or an
    update of an input of this browser's own GUI (viser routes it to that browser's GUI
    only)."""
    face = conn.room.face
    if decoded is None or face is None or decoded.type != "GuiUpdateMessage" \
            or decoded.uuid is None:
        return False
    if decoded.updates == {"value": True} and decoded.uuid in face.personal_ids():
        return True
    described = guarded_viser.widget(face.address, decoded.uuid)
    return bool(described and described.get("personal"))


def _state_of(face, uuid: str) -> dict | None:
    try:
        return face.gui_state(uuid)
    except Exception:
        log.exception("review: gui_state failed")
        return None


def _tell(listeners, room_id: str, refusal: Refusal) -> None:
    for listener in listeners:
        try:
            listener(room_id, refusal)
        except Exception:
            log.exception("review: refusal listener failed")
