"""The few facts of viser 1.1.1's websocket wire format the review proxy relies on.

Browser -> server: each binary frame is one msgpack map, the message's fields plus "type"
(its class name), e.g. {"type": "GuiUpdateMessage", "uuid": "...", "updates": {"value": 1.7}}.
Server -> browser: each frame is a window of messages,
    [8 bytes LE: msgpack length][8 bytes LE: zstd length][zstd(msgpack
     {"messages": [...], "timestampSec": t, "binaryBufferLengths": [...]})][binary buffers].
tests/test_review.py checks both against viser's own classes, so a viser upgrade that changes
them fails a test instead of silently letting read-only browsers edit.
"""

from __future__ import annotations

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
