"""Room ids and editor tokens: made by the server only.

A room id is 96 random bits (URL-safe) plus an HMAC tag of this process's key
(`FLAPLAB_ROOM_SECRET`, shared by the workers of one launch), so a typed, guessed or chosen id is
never taken for a room (`made_here`); in workers mode a prefix names the worker that holds it.
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import os
import re
import secrets

ROOM_ID_BYTES = 12                       # 16 URL-safe characters, 96 random bits (+ a tag)
ROOM_ID_PATTERN = re.compile(r"[A-Za-z0-9_-]{8,40}")
TOKEN_BYTES = 24
ROOM_TAG_CHARS = 8                       # 48 bits of HMAC: ids are made by the server only
_ROOM_SECRET = os.environ.get("FLAPLAB_ROOM_SECRET", "").encode() or os.urandom(32)


def new_room_id(prefix: str = "") -> str:
    """A fresh random room id (96 bits) with this process's tag: knowing it is the right to
    join the room, and only ids made here open one (`made_here`).

    `prefix` (workers mode, `app.workers`: e.g. "w1-") names the worker process that holds
    the room, so that the reverse proxy sends every path of the room to it."""
    body = prefix + secrets.token_urlsafe(ROOM_ID_BYTES)
    return body + _room_tag(body)


def made_here(room_id: str) -> bool:
    """Whether `room_id` was made by `new_room_id` of this process (or of one sharing its
    `FLAPLAB_ROOM_SECRET`): a typed or chosen id never is."""
    body, tag = room_id[:-ROOM_TAG_CHARS], room_id[-ROOM_TAG_CHARS:]
    return len(room_id) > ROOM_TAG_CHARS and hmac.compare_digest(_room_tag(body), tag)


def _room_tag(body: str) -> str:
    digest = hmac.new(_ROOM_SECRET, body.encode(), hashlib.sha256).digest()
    return base64.urlsafe_b64encode(digest).decode()[:ROOM_TAG_CHARS]


def new_token() -> str:
    """A fresh random editor token (192 bits)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def valid_room_id(text: str) -> bool:
    """Whether `text` can name a room (8 to 40 URL-safe characters)."""
    return ROOM_ID_PATTERN.fullmatch(text) is not None
