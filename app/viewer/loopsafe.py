"""Keep viser's asyncio events on viser's own event loop thread.

viser 1.1.1's message buffers call `asyncio.Event.set()` directly from whichever thread
queues a message (`AsyncMessageBuffer.push`), as well as via `call_soon_threadsafe`. An
`asyncio.Event` is not thread-safe: set from another thread while the loop adds or removes
a waiter, it raised `RuntimeError: deque mutated during iteration` inside viser and killed a
room's animation thread (issue 21). `make_loop_safe` gives a buffer's events a `set` that,
off the loop's thread, hands the call to the loop (`call_soon_threadsafe`) instead.
The buffer's event names and the server's loop come from `app.compat` (`BUFFER_EVENTS`,
`event_loop_of`), which says which viser they were checked on.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from typing import Any

from .. import compat

EVENTS = compat.BUFFER_EVENTS


class LoopSafeEvent(asyncio.Event):
    """An `asyncio.Event` whose `set()` runs on its loop's thread."""

    _flaplab_loop: asyncio.AbstractEventLoop
    _flaplab_thread: int | None
    _flaplab_scheduled = False

    def set(self) -> None:
        if threading.get_ident() == self._flaplab_thread or self._flaplab_loop.is_closed():
            super().set()
            return
        # Off the loop: one wake-up at a time (each is a write to the loop's self-pipe, and
        # an update queues dozens of messages). Already set, or a set already on its way:
        # the loop will see every message pushed before this call.
        if self.is_set() or self._flaplab_scheduled:
            return
        self._flaplab_scheduled = True
        with contextlib.suppress(RuntimeError):   # a loop closed meanwhile: nobody waits
            self._flaplab_loop.call_soon_threadsafe(self._set_on_loop)

    def _set_on_loop(self) -> None:
        self._flaplab_scheduled = False
        super().set()


def make_loop_safe(buffer: Any, loop: asyncio.AbstractEventLoop, loop_thread: int | None
                   ) -> None:
    """Make the events of one viser message buffer loop-safe (idempotent)."""
    for name in EVENTS:
        event = getattr(buffer, name, None)
        if isinstance(event, asyncio.Event) and not isinstance(event, LoopSafeEvent):
            event.__class__ = LoopSafeEvent
            event._flaplab_loop, event._flaplab_thread = loop, loop_thread


def loop_of(server: Any) -> tuple[asyncio.AbstractEventLoop, int | None]:
    """(event loop, its thread id) of a `viser.ViserServer`."""
    return compat.event_loop_of(server)
