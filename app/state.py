"""The one shared design that every browser and the API see (a design review).

Changes may arrive from several threads at once (viser runs callbacks on a thread pool, the
API on its own workers). `SharedDesign.propose` serialises the recompute under one lock and
numbers every accepted design with a generation; listeners are told in generation order, so an
older result never overwrites a newer one. A rejected proposal changes nothing: the last valid
design and its cycle stay.

`propose(..., require=False)` (the viewer's choice) also accepts a design that turns through a
full cycle but fails a requirement (no flapping, a slide beyond its stroke, an output that
spins): its snapshot's cycle shows how it really moves, with `cycle.failures` saying why it
fails. The API keeps the default `require=True`, which rejects those as before.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .kinematics import Cycle, Design, DesignError, solve

DEFAULT_SAMPLES = 360


@dataclass(frozen=True)
class Snapshot:
    """An accepted design, its cycle and its generation number (higher is newer)."""

    generation: int
    design: Design
    cycle: Cycle
    source: str = ""


Listener = Callable[[Snapshot], None]


class SharedDesign:
    """The current design, its solved cycle, and who wants to hear about changes."""

    def __init__(self, design: Design | None = None, samples: int = DEFAULT_SAMPLES):
        design = design or Design()
        self._lock = threading.RLock()
        self._listeners: list[Listener] = []
        self.samples = samples
        try:
            cycle = solve(design, samples)
        except DesignError:      # one that moves but fails (`--preset table-1-literal`) is
            cycle = _solve(design, samples, require=False)           # shown failing
        self._snapshot = Snapshot(0, design, cycle, "start")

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
        """Make `design` (or the current design with `changes`) the shared one.

        Args:
            require: reject a design that fails a requirement (the default); with False, a
                design that can turn is accepted and its cycle carries its `failures`.

        Raises:
            DesignError: the design is rejected; the shared design is unchanged.
        """
        with self._lock:
            base = design if design is not None else self._snapshot.design
            candidate = base.replace(**changes) if changes else base
            if candidate == self._snapshot.design:
                return self._snapshot
            cycle = _solve(candidate, self.samples, require)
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


def _solve(design: Design, samples: int, require: bool) -> Cycle:
    """`solve`, asking for the failing-design mode only when it is wanted."""
    return solve(design, samples) if require else solve(design, samples, require=False)
