"""Every open room of the process, with its limits: how many, and how long an empty one lives.

    rooms = RoomRegistry(PRESETS["paper-prototype"], open_face=start_viewer_of)
    room, created, reopened = rooms.join(room_id)   # a browser arrives (may open the room)
    rooms.leave(room)                               # ...and goes
    rooms.expire()                                  # close rooms empty for `idle_s`

Bounds: at most `max_rooms` rooms. A room without browsers for `idle_s` seconds is closed
(`expire`, run periodically by the service). When a new room is needed and the limit is
reached, the empty room idle the longest is reclaimed; else, if a `reclaimer` is set, a room
whose browsers have all been idle for a while (it judges, and tells them); else `RoomsFull`
is raised and nothing changes. A pinned room (the API's default room, the
presenter's room) is never expired or reclaimed.

Opening a room attaches its face (`open_face(room)`, e.g. a viewer with its viser server);
closing one stops it. Faces are slow to build (a fresh room's opening time is in
docs/benchmarks.md, bench_rooms.py), so they are built outside the bookkeeping lock;
creations are serialised by a lock of their own. Ids of closed rooms are remembered (a
bounded number) so that a browser coming back to one can be told.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol

from ..kinematics import Design
from .ids import new_room_id
from .room import DEFAULT_SAMPLES, Face, Room, room_cycle

DEFAULT_MAX_ROOMS = 32
DEFAULT_IDLE_S = 15 * 60.0
#: Viewer pages per room (a class following a presenter) and in all, enforced by the web
#: face's proxy: sized so that held sockets cannot starve the service
#: (benchmarks/bench_rooms.py measures /api/health with 200 held and 200 churning).
DEFAULT_MAX_BROWSERS_PER_ROOM = 40
DEFAULT_MAX_BROWSERS = 80
REMEMBERED_CLOSED = 4096
CREATE_WAIT_S = 5.0          # far past a room's build time (docs/benchmarks.md): then RoomsBusy
log = logging.getLogger(__name__)

FaceFactory = Callable[[Room], Face]


class Reclaimer(Protocol):
    """Who knows which rooms are held by sockets nobody uses (the web face's socket book):
    `idle_room(ids)` picks one whose browsers have all been idle long enough (or None),
    `evict(id)` tells that room's browsers why it closes."""

    def idle_room(self, candidates: list[str]) -> str | None: ...

    def evict(self, room_id: str) -> None: ...


class RoomsBusy(Exception):
    """Rooms are being opened faster than they can be built: try again in a moment."""

    def __init__(self) -> None:
        super().__init__("FlapLab is opening many rooms at once; try again in a moment.")


class RoomsFull(Exception):
    """No room can be opened: the limit is reached and every room has browsers."""

    def __init__(self, max_rooms: int):
        rooms = "1 room" if max_rooms == 1 else f"{max_rooms} rooms"
        super().__init__(
            f"FlapLab already has {rooms} open, each with someone in it, which is its "
            "limit. Try again when a room has emptied (an empty room closes after a while).")
        self.max_rooms = max_rooms


@dataclass
class _Presence:
    """Who is in a room: the number of browsers, and since when it is empty."""

    browsers: int = 0
    idle_since: float = 0.0
    pinned: bool = False


class RoomRegistry:
    """The rooms of one process, by id.

    Args:
        start: the design every new room starts with.
        open_face: builds a room's face (None: rooms without one, e.g. for API tests).
        max_rooms: at most this many rooms at once (pinned ones included).
        idle_s: a room without browsers for this long is closed by `expire`.
        clock: monotonic seconds (tests pass a fake one).
        samples: crank angles per solved turn in every room.
        id_prefix: put in front of every id this registry makes (workers mode: the worker's
            name, e.g. "w1-", which the proxy routes by; see `app.workers`).
    """

    def __init__(self, start: Design, open_face: FaceFactory | None = None,
                 max_rooms: int = DEFAULT_MAX_ROOMS, idle_s: float = DEFAULT_IDLE_S,
                 clock: Callable[[], float] = time.monotonic,
                 samples: int = DEFAULT_SAMPLES, id_prefix: str = ""):
        if max_rooms < 1:
            raise ValueError(f"max_rooms must be at least 1, not {max_rooms}")
        self.start = start
        self.max_rooms = max_rooms
        self.idle_s = idle_s
        self.samples = samples
        self.id_prefix = id_prefix
        self._open_face = open_face
        self._clock = clock
        self._lock = threading.Lock()            # the dictionaries below
        self._create_lock = threading.Lock()     # one room built at a time
        self._rooms: dict[str, Room] = {}
        self._presence: dict[str, _Presence] = {}
        self._closed: OrderedDict[str, None] = OrderedDict()
        self._default: Room | None = None
        self.reclaimer: Reclaimer | None = None   # set by the web face (see the module)

    # ------------------------------------------------------------------ reading

    def __len__(self) -> int:
        with self._lock:
            return len(self._rooms)

    def __contains__(self, room_id: object) -> bool:
        with self._lock:
            return room_id in self._rooms

    def get(self, room_id: str) -> Room | None:
        """The open room with this id, or None."""
        with self._lock:
            return self._rooms.get(room_id)

    def browsers(self, room: Room) -> int:
        """How many browsers are in `room` now (0 for a closed room)."""
        with self._lock:
            presence = self._presence.get(room.id)
            return presence.browsers if presence else 0

    def was_closed(self, room_id: str) -> bool:
        """Whether a room with this id was open earlier in this process and has closed."""
        with self._lock:
            return room_id in self._closed

    def has_room_for(self, room_id: str | None = None) -> bool:
        """Whether a browser could enter `room_id` now (open, or openable within the limit)."""
        with self._lock:
            if room_id is not None and room_id in self._rooms:
                return True
            return len(self._rooms) < self.max_rooms or self._victim() is not None \
                or self._idle_victim() is not None

    def check(self, design: Design, require: bool = True) -> None:
        """Raise the `DesignError` a new room would raise for `design` (nothing is opened);
        with `require=False`, only for designs that cannot turn (see `room_cycle`)."""
        room_cycle(design, self.samples, require)

    def new_id(self) -> str:
        """A fresh room id, with this registry's prefix (workers mode)."""
        return new_room_id(self.id_prefix)

    @property
    def default(self) -> Room:
        """The pinned room `/api/design` works on (opened on first use)."""
        return self._default or self.open_default()

    def open_default(self, design: Design | None = None,
                     editor_token: str | None = None) -> Room:
        """Open the pinned default room (a review room with `editor_token`), unless it is
        open already; returns it."""
        with self._create_lock:
            if self._default is None:
                self._default = self._create(design, editor_token, self.new_id(), True)
            return self._default

    def adopt_default(self, room: Room) -> None:
        """Make an existing room (e.g. built by a test) the pinned default room."""
        with self._create_lock, self._lock:
            if self._default is not None or room.id in self._rooms:
                raise ValueError("the default room is already open")
            self._rooms[room.id] = room
            self._presence[room.id] = _Presence(0, self._clock(), True)
            self._default = room

    # ------------------------------------------------------------------ opening

    def create(self, design: Design | None = None, editor_token: str | None = None,
               room_id: str | None = None, pinned: bool = False) -> Room:
        """Open a new room (reclaiming the longest-idle empty room if at the limit).

        Raises:
            RoomsFull: at the limit with no empty room to reclaim.
            RoomsBusy: other rooms are being opened and this one could not start in time.
            DesignError: `design` is rejected.
            ValueError: `room_id` is already open.
        """
        with self._creating():
            return self._create(design, editor_token, room_id or self.new_id(), pinned)

    def join(self, room_id: str) -> tuple[Room, bool, bool]:
        """A browser enters room `room_id`, which is opened on the start design if needed.

        Returns:
            (room, created, reopened): `created` when this call opened it, `reopened` when
            a room of that id had been open before and closed.

        Raises:
            RoomsFull: the room is not open and none can be.
            RoomsBusy: as for `create`.
        """
        room = self._enter(room_id)
        if room is not None:
            return room, False, False
        with self._creating():
            room = self._enter(room_id)        # someone opened it while we waited
            if room is not None:
                return room, False, False
            reopened = self.was_closed(room_id)
            room = self._create(None, None, room_id, False)
            self.enter(room)
            return room, True, reopened

    def join_existing(self, room_id: str) -> Room | None:
        """A browser enters room `room_id` if it is open (never opens one); else None."""
        return self._enter(room_id)

    def enter(self, room: Room) -> None:
        """Count one more browser in `room`."""
        with self._lock:
            presence = self._presence.get(room.id)
            if presence is not None:
                presence.browsers += 1

    def leave(self, room: Room) -> None:
        """Count one browser less in `room`; when it empties, its idle time starts."""
        with self._lock:
            presence = self._presence.get(room.id)
            if presence is not None and presence.browsers > 0:
                presence.browsers -= 1
                if presence.browsers == 0:
                    presence.idle_since = self._clock()

    # ------------------------------------------------------------------ closing

    def expire(self) -> list[str]:
        """Close every unpinned room that has been empty for `idle_s`; returns their ids."""
        now = self._clock()
        with self._lock:
            idle = [rid for rid, p in self._presence.items()
                    if not p.pinned and p.browsers == 0 and now - p.idle_since >= self.idle_s]
            rooms = [self._forget(rid) for rid in idle]
        for room in rooms:
            _stop_face(room)
        return idle

    def close(self, room_id: str) -> bool:
        """Close room `room_id` now (browsers in it lose it); False if it is not open."""
        with self._lock:
            if room_id not in self._rooms:
                return False
            room = self._forget(room_id)
            if room is self._default:
                self._default = None
        _stop_face(room)
        return True

    def close_all(self) -> None:
        with self._lock:
            rooms = [self._forget(rid) for rid in list(self._rooms)]
            self._default = None
        for room in rooms:
            _stop_face(room)

    # ------------------------------------------------------------------ internals

    @contextlib.contextmanager
    def _creating(self) -> Iterator[None]:
        """Hold the creation lock, waiting at most `CREATE_WAIT_S` (else `RoomsBusy`)."""
        if not self._create_lock.acquire(timeout=CREATE_WAIT_S):
            raise RoomsBusy()
        try:
            yield
        finally:
            self._create_lock.release()

    def _enter(self, room_id: str) -> Room | None:
        with self._lock:
            room = self._rooms.get(room_id)
            if room is not None:
                self._presence[room_id].browsers += 1
            return room

    def _create(self, design: Design | None, editor_token: str | None, room_id: str,
                pinned: bool) -> Room:
        """Build and register a room (the caller holds `_create_lock`).

        Raises:
            DesignError: `design` is rejected (nothing is reclaimed then).
        """
        room = Room(design or self.start, self.samples, room_id, editor_token)
        with self._lock:
            if room_id in self._rooms:
                raise ValueError(f"room {room_id} is already open")
            victim, held = None, False
            if len(self._rooms) >= self.max_rooms:
                victim_id = self._victim()
                if victim_id is None:
                    victim_id, held = self._idle_victim(), True
                if victim_id is None:
                    raise RoomsFull(self.max_rooms)
                victim = self._forget(victim_id)
        if victim is not None:
            if held and self.reclaimer is not None:
                self.reclaimer.evict(victim.id)
            log.info("rooms: reclaimed %s room %s for a new one",
                     "idle" if held else "empty", victim.id)
            _stop_face(victim)
        if self._open_face is not None:
            room.face = self._open_face(room)
        with self._lock:
            self._rooms[room_id] = room
            self._presence[room_id] = _Presence(0, self._clock(), pinned)
            self._closed.pop(room_id, None)
        return room

    def _victim(self) -> str | None:
        """The empty, unpinned room idle the longest (the caller holds `_lock`)."""
        empty = [(p.idle_since, rid) for rid, p in self._presence.items()
                 if p.browsers == 0 and not p.pinned]
        return min(empty)[1] if empty else None

    def _idle_victim(self) -> str | None:
        """An unpinned room whose browsers are all idle, as judged by the reclaimer."""
        if self.reclaimer is None:
            return None
        held = [rid for rid, p in self._presence.items() if p.browsers > 0 and not p.pinned]
        return self.reclaimer.idle_room(held) if held else None

    def _forget(self, room_id: str) -> Room:
        """Drop a room from the books and remember its id (the caller holds `_lock`)."""
        room = self._rooms.pop(room_id)
        del self._presence[room_id]
        self._closed[room_id] = None
        while len(self._closed) > REMEMBERED_CLOSED:
            self._closed.popitem(last=False)
        return room


def _stop_face(room: Room) -> None:
    face, room.face = room.face, None
    if face is None:
        return
    try:
        face.stop()
    except Exception:
        log.exception("rooms: stopping the viewer of room %s failed", room.id)


__all__ = ["CREATE_WAIT_S", "Reclaimer", "DEFAULT_IDLE_S", "DEFAULT_MAX_BROWSERS",
           "DEFAULT_MAX_BROWSERS_PER_ROOM", "DEFAULT_MAX_ROOMS", "FaceFactory", "RoomRegistry",
           "RoomsBusy", "RoomsFull", "new_room_id"]
