"""Rates and budgets of one browser's socket: token buckets, and GUI input paced newest-wins.

- `TokenBucket`: `rate` tokens per second, `burst` deep (admission, input, bytes).
- `InputPacer`: a browser's GUI updates reach the room's viewer at most at the browser's own
  rate and the room's shared rate; past either, the newest update of each widget waits (an
  older one of the same widget is dropped: only the last value of a drag matters) and is
  sent as soon as both buckets allow. One browser flooding a slider thus cannot starve the
  others' input or the animation, and its final value still lands.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Awaitable, Callable

#: GUI updates per second: one browser (viser's page sends at most one per widget per 50 ms)
#: and one room (all its browsers together).
BROWSER_INPUTS_PER_S, BROWSER_INPUT_BURST = 20.0, 10
ROOM_INPUTS_PER_S, ROOM_INPUT_BURST = 30.0, 20
#: Camera messages of one browser (viser's page sends at most one per 50 ms while it moves).
CAMERAS_PER_S, CAMERA_BURST = 30.0, 10


class TokenBucket:
    """`rate` tokens per second, at most `burst` saved."""

    def __init__(self, rate: float, burst: float, clock: Callable[[], float] = time.monotonic):
        self.rate, self.burst, self._clock = rate, float(burst), clock
        self._tokens, self._stamp = float(burst), clock()

    def _refill(self) -> None:
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._stamp) * self.rate)
        self._stamp = now

    def take(self, amount: float = 1.0) -> bool:
        """Take `amount` tokens if there are that many."""
        self._refill()
        if self._tokens < amount:
            return False
        self._tokens -= amount
        return True

    def wait_s(self, amount: float = 1.0) -> float:
        """Seconds until `amount` tokens are there (0: now)."""
        self._refill()
        return max(0.0, (amount - self._tokens) / self.rate)


class InputPacer:
    """One browser's GUI updates, paced by its own bucket and its room's (see the module).

    Args:
        send: sends one frame on (to the viewer).
        room: the room's shared bucket (None: none).
        own: this browser's bucket (default: `BROWSER_INPUTS_PER_S`).
    """

    def __init__(self, send: Callable[[bytes], Awaitable[None]], room: TokenBucket | None,
                 own: TokenBucket | None = None):
        self._send = send
        self.room = room or TokenBucket(float("inf"), 1)
        self.own = own or TokenBucket(BROWSER_INPUTS_PER_S, BROWSER_INPUT_BURST)
        self.waiting: dict[str, bytes] = {}
        self._flusher: asyncio.Task | None = None
        self.passed = 0
        self.replaced = 0

    async def offer(self, uuid: str, frame: bytes) -> None:
        """Send `frame` (an update of widget `uuid`) now, or keep it as that widget's newest."""
        if not self.waiting and self._take():
            self.passed += 1
            await self._send(frame)
            return
        if uuid in self.waiting:
            self.replaced += 1
            del self.waiting[uuid]          # re-inserted last: widgets take turns
        self.waiting[uuid] = frame
        if self._flusher is None or self._flusher.done():
            self._flusher = asyncio.create_task(self._flush())

    def _take(self) -> bool:
        if self.own.wait_s() > 0 or self.room.wait_s() > 0:
            return False
        return self.own.take() and self.room.take()

    async def _flush(self) -> None:
        while self.waiting:
            await asyncio.sleep(max(self.own.wait_s(), self.room.wait_s(), 0.005))
            if not self._take():
                continue
            uuid = next(iter(self.waiting))
            frame = self.waiting.pop(uuid)
            self.passed += 1
            await self._send(frame)

    async def close(self) -> None:
        if self._flusher is not None:
            self._flusher.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._flusher
        self.waiting.clear()
