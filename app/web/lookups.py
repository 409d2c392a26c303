"""Looking up rooms that do not exist, rate-limited per client address.

A room's id is its invitation, and ids are server-made (`app.rooms.made_here`), so guessing
is hopeless; still, each client address may miss (`GET /api/rooms/{id}` of no open room) at
most `MISSES_PER_S` times a second on average (bursts of `MISS_BURST`); past that the
answer is 429 `busy`, and an existence check is no faster than that. Hits are not limited.
At most `MAX_CLIENTS` addresses are remembered (the oldest forgotten first).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from fastapi import HTTPException, Request

from .errors import error_body
from .pacing import TokenBucket

MISSES_PER_S, MISS_BURST = 5.0, 20
MAX_CLIENTS = 4096


class MissBook:
    """Per client address, a bucket of room-lookup misses."""

    def __init__(self, rate: float = MISSES_PER_S, burst: int = MISS_BURST):
        self.rate, self.burst = rate, burst
        self._buckets: OrderedDict[str, TokenBucket] = OrderedDict()
        self._lock = threading.Lock()

    def allow(self, client: str) -> bool:
        """Count one miss of `client`; False when it is over its rate."""
        with self._lock:
            bucket = self._buckets.pop(client, None) or TokenBucket(self.rate, self.burst)
            self._buckets[client] = bucket
            while len(self._buckets) > MAX_CLIENTS:
                self._buckets.popitem(last=False)
            return bucket.take()


def charge_miss(request: Request) -> None:
    """A lookup of `request` found no room: 429 `busy` if its client misses too often."""
    client = request.client.host if request.client else ""
    if not request.app.state.lookups.allow(client):
        raise HTTPException(429, detail=error_body(
            "busy", "Too many lookups of rooms that do not exist from this address; try "
            "again in a few seconds."), headers={"Retry-After": "5"})
