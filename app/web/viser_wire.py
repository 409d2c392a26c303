"""The few facts of viser 1.1.1's websocket wire format the review proxy relies on.

Browser -> server: each binary frame is one msgpack map, the message's fields plus "type"
(its class name), e.g. {"type": "GuiUpdateMessage", "uuid": "...", "updates": {"value": 1.7}}.
Server -> browser: each frame is a window of messages,
    [8 bytes LE: msgpack length][8 bytes LE: zstd length][zstd(msgpack
     {"messages": [...], "timestampSec": t, "binaryBufferLengths": [...]})][binary buffers].
tests/test_review.py checks both against viser's own classes, so a viser upgrade that changes
them fails a test instead of silently letting read-only browsers edit.

`screen_client_message` drops a browser frame viser could not handle (malformed, of a type
the page never sends, or a GUI value of the wrong type for its widget), before viser's
handlers raise on it and log a traceback.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import msgspec

from .viser_frames import messages_frame

#: What a read-only browser may still send: its own camera and answers the server asked for.
#: Everything else viser handles (GUI updates, button holds, forms, uploads, commands, scene
#: clicks / drags / pointer events, transform controls, share-URL requests) is dropped.
READ_ONLY_ALLOWED = frozenset({
    "ViewerCameraMessage", "GetRenderResponseMessage", "LocalStorageGetItemResponseMessage"})


@dataclass(frozen=True)
class ClientMessage:
    """The parts of a browser's message that decide whether it may pass."""

    type: str
    uuid: str | None = None
    updates: dict[str, Any] = field(default_factory=dict)


def read_client_message(data: bytes | str) -> ClientMessage | None:
    """Decode a browser frame's type (and target); None when it is not a viser message."""
    if not isinstance(data, bytes):
        return None
    try:
        mapping = msgspec.msgpack.decode(data)
    except msgspec.DecodeError:
        return None
    if not isinstance(mapping, dict) or not isinstance(mapping.get("type"), str):
        return None
    uuid, updates = mapping.get("uuid"), mapping.get("updates")
    return ClientMessage(mapping["type"], uuid if isinstance(uuid, str) else None,
                         updates if isinstance(updates, dict) else {})


def allowed_read_only(message: ClientMessage | None) -> bool:
    """Whether a read-only browser's message may reach viser."""
    return message is not None and message.type in READ_ONLY_ALLOWED


def gui_update_frame(uuid: str, updates: dict[str, Any]) -> bytes:
    """A server -> browser frame that sets properties of one GUI element (zero buffers)."""
    return messages_frame([{"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates}])


# ---------------------------------------------------------------- screening browser frames

#: The messages viser's page sends (viser 1.1.1's client source) that FlapLab's servers
#: handle; anything else is dropped.
CLIENT_MESSAGES = frozenset({
    "ViewerCameraMessage", "GuiUpdateMessage", "GuiButtonHoldMessage", "GuiFormSubmitMessage",
    "GuiFormDirtyMessage", "CommandTriggerMessage", "GetRenderResponseMessage",
    "LocalStorageGetItemResponseMessage", "ScenePointerMessage", "SceneNodeClickMessage",
    "SceneNodeDragMessage", "TransformControlsUpdateMessage",
    "TransformControlsDragStartMessage", "TransformControlsDragEndMessage"})
#: Messages viser's page can send that never pass, and why (`app.guarded_viser` also
#: unregisters viser's handlers of them).
REFUSED_MESSAGES = {
    "FileTransferStartUpload": "an upload (FlapLab has no upload widget)",
    "FileTransferPart": "an upload (FlapLab has no upload widget)",
    "ShareUrlRequest": "a request for viser's share tunnel (FlapLab opens none)",
    "ShareUrlDisconnect": "a request for viser's share tunnel (FlapLab opens none)"}
#: The one property a browser's GuiUpdateMessage sets (its widgets send {"value": ...}).
GUI_PROPERTIES = frozenset({"value"})
DROP_LOG_LINES = 20      # per `DROP_LOG_WINDOW_S`; more drops are counted, not logged
DROP_LOG_WINDOW_S = 10.0

#: What a GUI input of the room holds and accepts, by uuid (`app.guarded_viser.widget`: e.g.
#: {"value": 1.5}, {"value": "a", "options": ("a", "b")}, {"button": True}), None for an
#: unknown element.
WidgetState = Callable[[str], "Mapping[str, Any] | None"]
log = logging.getLogger(__name__)


def screen_client_message(data: bytes | str, widget_state: WidgetState | None = None) -> bool:
    """Whether a browser's frame is a well-formed viser message that viser can handle.

    A frame that is not binary msgpack, names a message viser's page never sends, lacks a
    field or has one of the wrong type or an unknown one, or a GUI update that sets anything
    but `value`, or a value the widget cannot hold (checked against the widget's current
    value from `widget_state`, when given) is dropped, with one log line: viser would
    otherwise raise in its own handlers and log a traceback.

    Args:
        data: the frame as received from the browser.
        widget_state: the server's current properties of a GUI element (quick; it runs on
            the event loop).
    """
    problem = _problem(data, widget_state)
    if problem is not None:
        _DROPS.log(problem)
    return problem is None


def _problem(data: bytes | str, widget_state: WidgetState | None) -> str | None:
    """Why viser could not handle this frame, or None."""
    if not isinstance(data, bytes):
        return "a text frame (viser reads binary msgpack only)"
    try:
        mapping = msgspec.msgpack.decode(data)
    except msgspec.DecodeError:
        return "a frame that is not msgpack"
    kind = mapping.get("type") if isinstance(mapping, dict) else None
    if kind in REFUSED_MESSAGES:
        return REFUSED_MESSAGES[kind]
    if kind not in CLIENT_MESSAGES:
        return f"a message of unknown type {_shown(kind)}"
    fields = _message_fields(kind)
    extra = sorted(map(str, set(mapping) - fields - {"type"}))
    if extra:
        return f"a {kind} with unknown fields {', '.join(extra)}"
    try:
        msgspec.convert({k: v for k, v in mapping.items() if k != "type"},
                        _message_class(kind))
    except msgspec.ValidationError as err:
        return f"a {kind} that viser cannot read: {err}"
    if kind == "GuiUpdateMessage":
        return _gui_update_problem(mapping["uuid"], mapping["updates"], widget_state)
    return None


def _gui_update_problem(uuid: str, updates: dict[str, Any],
                        widget_state: WidgetState | None) -> str | None:
    unknown = sorted(map(str, set(updates) - GUI_PROPERTIES))
    if unknown:
        return f"a GUI update of {uuid} setting unknown properties {', '.join(unknown)}"
    if "value" not in updates:
        return f"a GUI update of {uuid} that sets nothing"
    state = widget_state(uuid) if widget_state is not None else None
    value = updates["value"]
    if state is None:
        return None       # an element viser ignores
    if state.get("button"):
        return None if value is True else \
            f"a press of button {uuid} with value {_shown(value)} (a page sends true)"
    if "value" not in state:
        return None
    if not _fits(value, state["value"]):
        return (f"a GUI update of {uuid} with value {_shown(value)}, which does "
                f"not fit the widget's value {_shown(state['value'])}")
    if "options" in state and value not in state["options"]:
        return f"a choice {_shown(value)} that dropdown {uuid} does not offer"
    return None


def _fits(value: Any, current: Any) -> bool:
    """Whether `value` (as msgpack decoded it) has the type of the widget's `current` value:
    viser casts it with `type(current)(value)`, element-wise for tuples."""
    if isinstance(current, bool):
        return isinstance(value, bool)
    if isinstance(current, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(current, float):
        return (isinstance(value, int | float) and not isinstance(value, bool)
                and math.isfinite(value))
    if isinstance(current, str):
        return isinstance(value, str)
    if isinstance(current, tuple):
        return (isinstance(value, list | tuple) and len(value) == len(current)
                and all(_fits(v, c) for v, c in zip(value, current)))
    return current is None and value is None


@functools.cache
def _message_class(kind: str) -> type:
    from .. import compat

    return compat.message_class(kind)


@functools.cache
def _message_fields(kind: str) -> frozenset[str]:
    return frozenset(f.name for f in dataclasses.fields(_message_class(kind)))


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


class _DropLog:
    """One warning line per dropped frame, at most `DROP_LOG_LINES` per window."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._window_start, self._lines, self._unlogged = 0.0, 0, 0

    def log(self, problem: str) -> None:
        with self._lock:
            now = time.monotonic()
            if now - self._window_start > DROP_LOG_WINDOW_S:
                if self._unlogged:
                    log.warning("viewer: %d more malformed browser messages dropped",
                                self._unlogged)
                self._window_start, self._lines, self._unlogged = now, 0, 0
            if self._lines >= DROP_LOG_LINES:
                self._unlogged += 1
                return
            self._lines += 1
        log.warning("viewer: dropped %s", problem)


_DROPS = _DropLog()
