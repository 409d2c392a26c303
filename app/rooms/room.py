"""A room: one design space that everyone in it sees (a design review, per room).

Changes may arrive from several threads at once (viser runs callbacks on a thread pool, the
API on its own workers). `Room.propose` serialises the recompute under one lock and numbers
every accepted design with a generation; listeners are told in generation order, so an older
result never overwrites a newer one. A rejected proposal changes nothing: the last valid
design and its cycle stay.

A room may be a review: then it has an editor token, and only requests or browsers that
present it may change the design (`Room.is_editor`); everyone else follows. The room's face
(its live viewer: a `Face`) is attached by whoever opens rooms (`app.rooms.registry`); the
room itself knows nothing of viser or FastAPI.
"""

from __future__ import annotations

import re
import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from ..kinematics import Cycle, Design, DesignError, solve

DEFAULT_SAMPLES = 360
ROOM_ID_BYTES = 12                       # 16 URL-safe characters, 96 random bits
ROOM_ID_PATTERN = re.compile(r"[A-Za-z0-9_-]{8,40}")
TOKEN_BYTES = 24


@dataclass(frozen=True)
class Snapshot:
    """An accepted design, its cycle and its generation number (higher is newer)."""

    generation: int
    design: Design
    cycle: Cycle
    source: str = ""


Listener = Callable[[Snapshot], None]


class Face(Protocol):
    """What the web face needs of a room's live viewer (`app.viewer.Viewer` is one).

    Attributes:
        address: where the room's internal viser server listens (see `app.guarded_viser`).
        notice_id: the GUI element that shows a per-browser banner (review mode).
    """

    address: str
    notice_id: str

    def stop(self) -> None:
        """Stop the viewer (its server, threads and background jobs)."""

    def gui_state(self, uuid: str) -> dict[str, Any] | None:
        """The current properties of an input widget (what a refused browser snaps back to)."""

    def control_ids(self) -> frozenset[str]:
        """Element ids of every control that changes the room (disabled for read-only)."""

    def personal_ids(self) -> frozenset[str]:
        """Element ids of buttons that act for the pressing browser only (e.g. downloads),
        which a read-only browser may press."""


def room_cycle(design: Design, samples: int = DEFAULT_SAMPLES, require: bool = True) -> Cycle:
    """The cycle a room shows for `design`: the one place that decides which designs a room
    accepts.

    Args:
        require: reject a design that fails a requirement (the default, as the API does); with
            False (the viewer's choice), a design that turns through a full cycle but fails
            one (no flapping, a slide beyond its stroke, an output that spins) is accepted and
            its cycle shows how it really moves, with `cycle.failures` saying why it fails.

    Raises:
        DesignError: the design is rejected.
    """
    return solve(design, samples) if require else solve(design, samples, require=False)


def new_room_id(prefix: str = "") -> str:
    """A fresh random room id (96 bits): knowing it is the right to join the room.

    `prefix` (workers mode, `app.workers`: e.g. "w1-") names the worker process that holds
    the room, so that the reverse proxy sends every path of the room to it."""
    return prefix + secrets.token_urlsafe(ROOM_ID_BYTES)


def new_token() -> str:
    """A fresh random editor token (192 bits)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def valid_room_id(text: str) -> bool:
    """Whether `text` can name a room (8 to 40 URL-safe characters)."""
    return ROOM_ID_PATTERN.fullmatch(text) is not None


class Room:
    """The current design of one room, its solved cycle, and who wants to hear about changes.

    Attributes:
        id: the room's id (its address is `/r/<id>/`).
        editor_token: None for an open room (everyone edits); else only its holder edits.
        face: the room's live viewer, once attached (None for a room without one).
        samples: crank angles per solved turn.
    """

    def __init__(self, design: Design | None = None, samples: int = DEFAULT_SAMPLES,
                 room_id: str | None = None, editor_token: str | None = None):
        design = design or Design()
        self.id = room_id or new_room_id()
        self.editor_token = editor_token
        self.face: Face | None = None
        self.samples = samples
        self._lock = threading.RLock()
        self._listeners: list[Listener] = []
        try:
            cycle = room_cycle(design, samples)
        except DesignError:      # one that moves but fails (`--preset table-1-literal`) is
            cycle = room_cycle(design, samples, require=False)       # shown failing
        self._snapshot = Snapshot(0, design, cycle, "start")

    def __repr__(self) -> str:
        kind = "review room" if self.review else "room"
        return f"<{kind} {self.id} generation {self._snapshot.generation}>"

    # ------------------------------------------------------------------ rights

    @property
    def review(self) -> bool:
        """Whether only the editor may change this room's design."""
        return self.editor_token is not None

    def is_editor(self, candidates: tuple[str | None, ...] | list[str | None]) -> bool:
        """Whether any of `candidates` (cookie, bearer token...) grants editing here: always
        in an open room; in a review room only the editor token (constant-time compare)."""
        if self.editor_token is None:
            return True
        expected = self.editor_token.encode()
        return any(bool(c) and secrets.compare_digest(c.encode(), expected)
                   for c in candidates if isinstance(c, str))

    # ------------------------------------------------------------------ the design

    @property
    def snapshot(self) -> Snapshot:
        return self._snapshot

    @property
    def design(self) -> Design:
        return self._snapshot.design

    def subscribe(self, listener: Listener) -> None:
        with self._lock:
            self._listeners.append(listener)

    def unsubscribe(self, listener: Listener) -> None:
        """Stop telling `listener` (no error if it was not subscribed)."""
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def propose(self, design: Design | None = None, source: str = "", require: bool = True,
                **changes: Any) -> Snapshot:
        """Make `design` (or the current design with `changes`) this room's design.

        Args:
            require: see `room_cycle` (the viewer proposes with False: failing designs that
                can move are shown failing).

        Raises:
            DesignError: the design is rejected; the room's design is unchanged.
        """
        with self._lock:
            base = design if design is not None else self._snapshot.design
            candidate = base.replace(**changes) if changes else base
            if candidate == self._snapshot.design:
                return self._snapshot
            cycle = room_cycle(candidate, self.samples, require)
            snap = Snapshot(self._snapshot.generation + 1, candidate, cycle, source)
            self._snapshot = snap
            listeners = list(self._listeners)
            for listener in listeners:
                listener(snap)
            return snap

    def try_propose(self, design: Design | None = None, source: str = "", require: bool = True,
                    **changes: Any) -> tuple[Snapshot, DesignError | None]:
        """Like `propose`, but returns the rejection instead of raising it."""
        try:
            return self.propose(design, source, require, **changes), None
        except DesignError as err:
            return self._snapshot, err
