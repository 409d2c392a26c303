"""A room: one design space that everyone in it sees (a design review, per room).

Changes may arrive from several threads at once (viser's event loop and thread pool, the API
on its own workers). The newest value wins:

- `Room.offer` (a browser's widget value, from viser's event loop in order of arrival) never
  waits: it replaces any change of the same key (widget) still waiting, and the room's worker
  thread solves what waits, in order of arrival, and publishes the newest. A drag never
  builds a queue: while the listeners draw one design, the hand's newer values replace each
  other, and the next draw is of the last one.
- `Room.propose` (the API, Python) solves at once, after any offer that arrived before it,
  and answers with the snapshot it made (or raises the `DesignError`).
- Every accepted design is numbered with a generation. Listeners are told outside the
  solving lock, by one thread at a time, the newest snapshot only (a snapshot made while
  they draw another is told next; those in between are skipped), so an older result never
  overwrites a newer one. A rejected change changes nothing: the last valid design and its
  cycle stay.

A room may be a review: then it has an editor token, and only requests or browsers that
present it may change the design (`Room.is_editor`); everyone else follows. The room's face
(its live viewer: a `Face`) is attached by whoever opens rooms (`app.rooms.registry`); the
room itself knows nothing of viser or FastAPI.

(About 380 lines: the snapshot, the waiting offers and the listeners' hand-over share one
lock and one worker, and read best together; room ids and tokens are in `app.rooms.ids`.)
"""

from __future__ import annotations

import dataclasses
import logging
import secrets
import threading
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, Protocol

from ..kinematics import Cycle, Design, DesignError, solve
from ..kinematics.design import parameter_group
from .ids import new_room_id

DEFAULT_SAMPLES = 360
WORKER_IDLE_S = 5.0                      # a room's worker ends after this long without offers
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Snapshot:
    """An accepted design, its cycle and its generation number (higher is newer)."""

    generation: int
    design: Design
    cycle: Cycle
    source: str = ""


Listener = Callable[[Snapshot], None]
#: done(snapshot, error): an offered change was solved (error None) or rejected.
Done = Callable[[Snapshot, "DesignError | None"], None]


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


#: Fields the kinematics never read: a change of only these keeps the solved motion.
MOTIONLESS_GROUPS = ("mass", "aero")


def changed_fields(old: Design, new: Design) -> frozenset[str]:
    """The names of the design fields that differ between `old` and `new`."""
    a, b = old.as_dict(), new.as_dict()
    return frozenset(n for n in a if a[n] != b[n])


def _kinematics_same(current: Snapshot, candidate: Design, require: bool) -> bool:
    """Whether `candidate` moves exactly as the current design (only fields of
    `MOTIONLESS_GROUPS` changed), so its cycle is the current one with the new design. Not
    when the current cycle fails a requirement that this proposal requires."""
    if require and getattr(current.cycle, "failures", ()):
        return False
    return all(parameter_group(n) in MOTIONLESS_GROUPS
               for n in changed_fields(current.design, candidate))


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
        self._lock = threading.RLock()          # solving: one design at a time
        self._listeners: list[Listener] = []
        self._cond = threading.Condition()      # the offers and the publishing state below
        self._pending: dict[Hashable, _Offer] = {}     # newest offer per key, by arrival
        self._solving: set[Hashable] = set()
        self._awaiting: dict[Hashable, int] = {}       # key -> generation not yet told
        self._published = 0                     # newest generation told to the listeners
        self._publishing = False
        self._worker: threading.Thread | None = None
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
        """Make `design` (or the current design with `changes`) this room's design, now.

        Changes offered before it (`offer`) are solved first, in their order of arrival;
        the listeners are then told (outside the lock) unless another thread is telling
        them already, which then tells them the newest snapshot.

        Args:
            require: see `room_cycle` (the viewer proposes with False: failing designs that
                can move are shown failing).

        Returns:
            The snapshot this proposal made (or the current one, if it changed nothing).

        Raises:
            DesignError: the design is rejected; the room's design is unchanged.
        """
        rejection: DesignError | None = None
        with self._lock:
            earlier = self._solve_offers_locked()
            try:
                snap = self._accept_locked(design, changes, source, require)
            except DesignError as err:
                rejection = err
        self._tell_offers(earlier)
        self._publish()
        if rejection is not None:
            raise rejection
        return snap

    def try_propose(self, design: Design | None = None, source: str = "", require: bool = True,
                    **changes: Any) -> tuple[Snapshot, DesignError | None]:
        """Like `propose`, but returns the rejection instead of raising it."""
        try:
            return self.propose(design, source, require, **changes), None
        except DesignError as err:
            return self._snapshot, err

    # ------------------------------------------------------------------ newest value wins

    def offer(self, key: Hashable, changes: dict[str, Any] | None = None,
              design: Design | None = None, source: str = "", require: bool = False,
              done: Done | None = None) -> None:
        """Offer a change without waiting for it (a dragged slider): it replaces any change
        with the same `key` still waiting, and the room's worker solves and publishes the
        newest. Returns at once (safe in viser's event loop).

        Args:
            key: what the change is of (e.g. one widget): the newest offer per key wins.
            changes: fields to change in the design current when it is solved; or `design`,
                a whole design.
            done: `done(snapshot, error)`, told in the worker thread once the change is
                solved (error: its `DesignError`, or None); never for a replaced offer.
        """
        offer = _Offer(key, changes or {}, design, source, require, done)
        with self._cond:
            self._pending.pop(key, None)           # replaced (and moved to the end)
            self._pending[key] = offer
            if self._worker is None:
                self._worker = threading.Thread(target=self._work, daemon=True,
                                                name=f"flaplab-room-{self.id[:6]}")
                self._worker.start()
            self._cond.notify_all()

    def waiting(self, key: Hashable, generation: int | None = None) -> bool:
        """Whether a change of `key` is waiting, or was accepted into a snapshot newer than
        `generation` (default: the newest told to the listeners) that is not yet told: a
        widget of `key` must not be set to an older design meanwhile."""
        with self._cond:
            if key in self._pending or key in self._solving:
                return True
            shown = self._published if generation is None else generation
            return self._awaiting.get(key, -1) > shown

    def busy(self) -> bool:
        """Whether any offered change is waiting or being solved, or listeners are being told."""
        with self._cond:
            return bool(self._pending or self._solving) or self._publishing

    def wait_idle(self, timeout: float) -> bool:
        """Wait until every offered change is solved and the newest snapshot told; False on
        timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: not (self._pending or self._solving
                                                    or self._publishing), timeout)

    def _work(self) -> None:
        """The room's worker: solve what was offered, publish the newest; ends when idle."""
        while True:
            with self._cond:
                if not self._pending:
                    self._cond.wait(WORKER_IDLE_S)
                if not self._pending:
                    self._worker = None
                    self._cond.notify_all()
                    return
            try:
                with self._lock:
                    solved = self._solve_offers_locked()
                self._tell_offers(solved)
                self._publish()
            except Exception:             # a bug: logged, and the room keeps working
                log.exception("room %s: solving offered changes failed", self.id)

    def _solve_offers_locked(self) -> list[tuple[_Offer, Snapshot, DesignError | None]]:
        """Solve every waiting offer in order of arrival (the room's lock is held)."""
        with self._cond:
            batch = list(self._pending.values())
            self._pending.clear()
            self._solving.update(o.key for o in batch)
        out = []
        for o in batch:
            try:
                snap, err = self._accept_locked(o.design, o.changes, o.source, o.require), None
            except DesignError as error:
                snap, err = self._snapshot, error
            with self._cond:
                if err is None:
                    self._awaiting[o.key] = snap.generation
            out.append((o, snap, err))
        return out

    def _tell_offers(self, solved: list[tuple[_Offer, Snapshot, DesignError | None]]) -> None:
        with self._cond:
            for o, _, _ in solved:
                self._solving.discard(o.key)
            self._cond.notify_all()
        for o, snap, err in solved:
            if o.done is not None:
                try:
                    o.done(snap, err)
                except Exception:
                    log.exception("room %s: telling an offer's result failed", self.id)

    def _accept_locked(self, design: Design | None, changes: dict[str, Any], source: str,
                       require: bool) -> Snapshot:
        base = design if design is not None else self._snapshot.design
        candidate = base.replace(**changes) if changes else base
        current = self._snapshot
        if candidate == current.design:
            return current
        if _kinematics_same(current, candidate, require):    # mass, aero: the same motion
            cycle = dataclasses.replace(current.cycle, design=candidate)
        else:
            cycle = room_cycle(candidate, self.samples, require)
        self._snapshot = Snapshot(self._snapshot.generation + 1, candidate, cycle, source)
        return self._snapshot

    def _publish(self) -> None:
        """Tell the listeners the newest snapshot, outside the lock, one thread at a time:
        a thread that finds another telling them leaves it to that one, which tells the
        newest again before it stops (so snapshots made meanwhile are told once, newest)."""
        with self._cond:
            if self._publishing or self._snapshot.generation <= self._published:
                return
            self._publishing = True
        try:
            while True:
                snap = self._snapshot
                with self._lock:
                    listeners = list(self._listeners)
                for listener in listeners:
                    try:
                        listener(snap)
                    except Exception:
                        log.exception("room %s: a listener failed on generation %d", self.id,
                                      snap.generation)
                with self._cond:
                    self._published = snap.generation
                    self._awaiting = {k: g for k, g in self._awaiting.items()
                                      if g > snap.generation}
                    if self._snapshot is snap:
                        self._publishing = False
                        self._cond.notify_all()
                        return
        except BaseException:
            with self._cond:
                self._publishing = False
                self._cond.notify_all()
            raise


@dataclass(frozen=True)
class _Offer:
    key: Hashable
    changes: dict[str, Any]
    design: Design | None
    source: str
    require: bool
    done: Done | None
