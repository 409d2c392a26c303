"""Server -> browser frames of viser 1.1.1: reading, writing and editing them per browser.

Each frame is a window of messages:
    [8 bytes LE: msgpack length][8 bytes LE: zstd length][zstd(msgpack
     {"messages": [...], "timestampSec": t, "binaryBufferLengths": [...]})]
    [padding to 8 bytes][binary buffers, each 8-byte aligned]
Messages are maps with "type" (the class name) and their fields; GUI elements have a "uuid",
creation messages carry "props" (inputs have "disabled"; markdown its text as "_markdown"),
and `GuiUpdateMessage` carries "updates".

The review proxy gives each browser of a review room its own view of the shared GUI with a
`GuiRewrite`: the room's controls arrive disabled for a read-only browser, and the notice
line says who this browser is. Frames that name none of the edited elements (the animation,
most of the traffic) pass untouched after one search of their decompressed text.
tests/test_review.py checks all this against viser's own classes.
"""

from __future__ import annotations

import re
import time
import uuid
from collections.abc import Iterable, Mapping
from typing import Any

import msgspec
import zstandard

HEADER_BYTES = 16


def read_window(frame: bytes) -> tuple[bytes, bytes]:
    """(msgpack payload, binary buffers block) of one frame."""
    compressed_len = int.from_bytes(frame[8:16], "little")
    end = HEADER_BYTES + compressed_len
    inner = zstandard.ZstdDecompressor().decompress(frame[HEADER_BYTES:end])
    start = end + (-end) % 8
    return inner, frame[start:]


def write_window(inner: bytes, buffers: bytes = b"") -> bytes:
    """A frame from a msgpack payload and the binary buffers block of `read_window`."""
    compressed = zstandard.ZstdCompressor(level=1).compress(inner)
    head = len(inner).to_bytes(8, "little") + len(compressed).to_bytes(8, "little") + compressed
    if not buffers:
        return head
    return head + b"\0" * ((-len(head)) % 8) + buffers


def messages_frame(messages: Iterable[Mapping[str, Any]]) -> bytes:
    """A frame of plain messages (no binary buffers)."""
    return write_window(msgspec.msgpack.encode({
        "messages": list(messages), "timestampSec": time.perf_counter(),
        "binaryBufferLengths": []}))


def window_messages(frame: bytes) -> list[dict[str, Any]]:
    """The messages of one frame (binary placeholders left as they are)."""
    return msgspec.msgpack.decode(read_window(frame)[0])["messages"]


def notification_frame(title: str, body: str, color: str = "yellow",
                       auto_close_seconds: float | None = 8.0) -> bytes:
    """A frame that pops up a notification in one browser."""
    return messages_frame([{
        "type": "NotificationShowMessage", "uuid": str(uuid.uuid4()),
        "props": {"title": title, "body": body, "loading": False, "with_close_button": True,
                  "auto_close_seconds": auto_close_seconds, "color": color}}])


def markdown_props(text: str) -> dict[str, Any]:
    """The properties that show `text` in a (hidden) markdown element."""
    return {"_markdown": text, "visible": True}


class GuiRewrite:
    """Edits frames for one browser: `disabled` forced on some elements, other properties
    replaced on others. Each frame's payload is searched once for the ids; only frames that
    name one are decoded and re-encoded.

    Args:
        disabled: element ids shown disabled.
        overrides: element id -> properties to force (e.g. a notice's text); may be changed
            later with `override`.
    """

    def __init__(self, disabled: Iterable[str] = (),
                 overrides: Mapping[str, Mapping[str, Any]] | None = None):
        self.disabled = frozenset(disabled)
        self.overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        ids = sorted(self.disabled | set(self.overrides))
        self._pattern = re.compile(b"|".join(re.escape(i.encode()) for i in ids)) if ids \
            else None

    def override(self, element_id: str, props: Mapping[str, Any]) -> None:
        """Replace the forced properties of an element named at construction."""
        self.overrides[element_id] = dict(props)

    def __call__(self, frame: bytes) -> bytes:
        if self._pattern is None or len(frame) < HEADER_BYTES:
            return frame
        try:
            inner, buffers = read_window(frame)
        except zstandard.ZstdError:
            return frame
        if not self._pattern.search(inner):
            return frame
        window = msgspec.msgpack.decode(inner)
        changed = False
        for message in window.get("messages", ()):
            changed = self._edit(message) or changed
        return write_window(msgspec.msgpack.encode(window), buffers) if changed else frame

    def _edit(self, message: Any) -> bool:
        if not isinstance(message, dict):
            return False
        element = message.get("uuid")
        if element not in self.disabled and element not in self.overrides:
            return False
        forced = dict(self.overrides.get(element, {}))
        if element in self.disabled:
            forced["disabled"] = True
        key = "updates" if message.get("type") == "GuiUpdateMessage" else "props"
        target = message.get(key)
        if not isinstance(target, dict):
            return False
        forced = {k: v for k, v in forced.items() if k in target and target[k] != v}
        target.update(forced)
        return bool(forced)
