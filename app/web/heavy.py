"""Heavy requests (solves, exports, sweep maps) run in one bounded pool; when it is full the
answer is 429 `busy` at once.

    pool = HeavyPool()                  # create_app keeps one as app.state.heavy; close() at exit

    @heavy                              # a route handler: it runs in the pool, the event loop
    def solve_design(...): ...          # and the other routes stay free

    pool.submit(fn)                     # background work (sweep jobs) takes the same places

Policy: `WORKERS` thread computes and at most `WAITING` more heavy requests wait for it, so at
most `CAPACITY` are admitted at once. One more is refused at once
(`Busy`, HTTP 429 with a Retry-After estimated from recent run times): no thread ever waits
for a place, the route awaits its future on the event loop. A request whose client goes away
while it waits is dropped from the queue. A handler may return a `HeavyStream` (a large
answer, sent in pieces): the request keeps its place until the last piece is sent, so the
memory of answers in flight is bounded too, and a client that stops reading for
`SEND_TIMEOUT_S` is cut off.

Sizing for two cores: the worker is a thread, and the heavy work (numpy on modest arrays,
JSON) mostly holds the interpreter lock, so a second worker thread adds no throughput but
makes the event loop (every other route, the viewer's websockets) wait longer for the
interpreter. On the 2-core machine one worker was faster per job than two, for sweeps and for
long solves with their JSON, and kept /api/health quicker under concurrent solves; so one
core computes and the loop keeps the other. Long answers are made in short pieces by the
worker itself (not by more threads), and a pool lowers the interpreter's switch interval to
`SWITCH_INTERVAL_S` (from Python's default 5 ms) so that the busy worker lets the loop in
sooner; benchmarks/bench_responsiveness.py measures the result (/api/health under solves and
sweeps: docs/benchmarks.md).
"""

from __future__ import annotations

import asyncio
import functools
import inspect
import logging
import math
import sys
import threading
import time
import weakref
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

from fastapi import Request
from starlette.responses import Response, StreamingResponse
from starlette.types import Message, Receive, Scope, Send

WORKERS = 1                # threads computing: with the event loop, the machine's two cores
WAITING = 7                # admitted requests waiting for the worker
CAPACITY = WORKERS + WAITING
PIECE_BYTES = 256 * 1024   # a streamed answer is sent in pieces of about this size
SEND_TIMEOUT_S = 30.0      # a streamed answer whose client reads nothing this long is cut
SWITCH_INTERVAL_S = 0.001  # how soon a busy worker hands the interpreter to the event loop
RETRY_AFTER_MAX_S = 60
CLIENT_GONE = 499          # the status logged for a request whose client went away

T = TypeVar("T")
log = logging.getLogger(__name__)


class Busy(Exception):
    """The heavy pool (or a queue built on it) is full: try again in `retry_after_s` s."""

    def __init__(self, message: str, retry_after_s: int = 1):
        super().__init__(message)
        self.retry_after_s = retry_after_s


class Place:
    """One admitted job's place in the pool, shared by its holders (the computation, the
    route awaiting it, the answer being sent): given back when the last one lets go."""

    def __init__(self, pool: HeavyPool):
        self.pool = pool
        self._holders = 1
        self._lock = threading.Lock()

    def hold(self) -> Place:
        """One more holder (who must `release()` once)."""
        with self._lock:
            self._holders += 1
        return self

    def release(self) -> None:
        with self._lock:
            self._holders -= 1
            last = self._holders == 0
        if last:
            self.pool._release()


class HeavyPool:
    """`workers` threads and at most `workers + waiting` admitted jobs (see the module doc)."""

    def __init__(self, workers: int = WORKERS, waiting: int = WAITING):
        self.workers, self.capacity = workers, workers + waiting
        self._executor = ThreadPoolExecutor(workers, thread_name_prefix="flaplab-heavy")
        self._lock = threading.Lock()
        self._admitted = 0
        self._mean_s = 0.5          # running mean of job durations (for Retry-After)
        self.closed = False
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL_S))

    @property
    def admitted(self) -> int:
        """Jobs running, waiting, or still sending their answer."""
        return self._admitted

    def admit(self) -> Place:
        """A place for one more job, or `Busy` at once."""
        with self._lock:
            if self.closed:
                raise Busy("The server is shutting down.", RETRY_AFTER_MAX_S)
            if self._admitted >= self.capacity:
                raise Busy(f"The server is busy with {self._admitted} heavy requests (solves, "
                           "exports, sweep maps); try again in a moment.", self.retry_after_s())
            self._admitted += 1
        return Place(self)

    def retry_after_s(self) -> int:
        """Seconds until a place is likely free: the queue's length times a job's mean."""
        waves = max(1, self._admitted) / self.workers
        return min(RETRY_AFTER_MAX_S, max(1, math.ceil(waves * self._mean_s)))

    def submit(self, fn: Callable[[], T]) -> Future[T]:
        """Run `fn` in a worker; its place is given back when it ends.

        Raises:
            Busy: at once, when the pool is full.
        """
        return self._start(fn, self.admit())

    async def call(self, fn: Callable[[], Any],
                   gone: Callable[[], Awaitable[Any]] | None = None) -> Any:
        """`fn()` in a worker, awaited on the event loop. A `HeavyStream` it returns keeps
        the place until it is sent. When `gone()` (the client's disconnect) completes first,
        a job still waiting is dropped and `ClientGone` raised.

        Raises:
            Busy: at once, when the pool is full.
            ClientGone: the client went away first.
        """
        place = self.admit()
        try:
            result = await _first(asyncio.wrap_future(self._start(fn, place.hold())), gone)
        except BaseException:
            place.release()
            raise
        if isinstance(result, HeavyStream):
            result.keep(place)
        else:
            place.release()
        return result

    async def pieces(self, chunks: Iterator[bytes]) -> AsyncIterator[bytes]:
        """`chunks` joined into pieces of about `PIECE_BYTES`, each made in a worker once the
        previous one was sent."""
        loop = asyncio.get_running_loop()
        while True:
            try:
                piece = await loop.run_in_executor(self._executor, _piece, chunks)
            except RuntimeError:      # shut down: end the answer here
                return
            if not piece:
                return
            yield piece

    def close(self) -> None:
        """Refuse new jobs and drop the waiting ones; running ones finish on their own."""
        self.closed = True
        self._executor.shutdown(wait=False, cancel_futures=True)

    def _start(self, fn: Callable[[], T], place: Place) -> Future[T]:
        try:
            future = self._executor.submit(self._timed, fn)
        except RuntimeError:          # shut down meanwhile
            place.release()
            raise Busy("The server is shutting down.", RETRY_AFTER_MAX_S) from None
        future.add_done_callback(lambda _: place.release())
        return future

    def _timed(self, fn: Callable[[], T]) -> T:
        start = time.perf_counter()
        try:
            return fn()
        finally:
            self._mean_s += 0.2 * (time.perf_counter() - start - self._mean_s)

    def _release(self) -> None:
        with self._lock:
            self._admitted -= 1


class HeavyStream(StreamingResponse):
    """A large answer sent in pieces from a plain iterator of bytes (e.g. a 20,000-sample
    cycle as JSON). The pieces are made one at a time in the pool's workers, so memory stays
    that of one piece and the event loop competes for the interpreter with those two threads
    only; the request keeps its place until the last piece is sent, the client goes away, or
    it stops reading for `SEND_TIMEOUT_S`."""

    def __init__(self, chunks: Iterable[bytes], media_type: str,
                 headers: dict[str, str] | None = None):
        super().__init__(chunks, media_type=media_type, headers=headers)
        self._chunks = iter(chunks)
        self._let_go: weakref.finalize | None = None

    def keep(self, place: Place) -> None:
        """Make the pieces in `place`'s pool and hold the place until this answer is sent
        (or, if it never is, garbage-collected)."""
        self.body_iterator = place.pool.pieces(self._chunks)
        self._let_go = weakref.finalize(self, place.release)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            await super().__call__(scope, receive, _timed_send(send))
        except _SendTimeout:
            log.warning("heavy: cut off a client that read nothing for %g s", SEND_TIMEOUT_S)
        finally:
            if self._let_go is not None:
                self._let_go()      # a finalizer runs once, whoever calls it first


class ClientGone(Exception):
    """The client of a heavy request went away before its answer was ready."""


async def _first(job: asyncio.Future, gone: Callable[[], Awaitable[Any]] | None) -> Any:
    """The job's result, unless `gone()` completes first (the job is then cancelled: a job
    still waiting never runs)."""
    if gone is None:
        return await job
    watcher = asyncio.ensure_future(gone())
    try:
        await asyncio.wait({job, watcher}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        watcher.cancel()
    if not job.done():
        job.cancel()
        raise ClientGone
    return job.result()


async def disconnected(request: Request) -> None:
    """Return once the client of `request` has gone away (its body already read)."""
    while (await request.receive())["type"] != "http.disconnect":
        pass


def _piece(chunks: Iterator[bytes]) -> bytes:
    """The next items of `chunks` up to `PIECE_BYTES` (b"" at the end)."""
    parts, size = [], 0
    for chunk in chunks:
        parts.append(chunk)
        size += len(chunk)
        if size >= PIECE_BYTES:
            break
    return b"".join(parts)


class _SendTimeout(Exception):
    pass


def _timed_send(send: Send) -> Callable[[Message], Awaitable[None]]:
    async def timed(message: Message) -> None:
        try:
            await asyncio.wait_for(send(message), SEND_TIMEOUT_S)
        except asyncio.TimeoutError:
            raise _SendTimeout from None
    return timed


def get_heavy(request: Request) -> HeavyPool:
    """The app's heavy pool (set by `create_app`)."""
    return request.app.state.heavy


_REQUEST = "_heavy_request"


def heavy(handler: Callable[..., T]) -> Callable[..., Awaitable[T | Response]]:
    """Make a sync route handler run in the app's `HeavyPool` (429 `busy` when it is full).

    FastAPI sees the handler's own parameters (and one more, the request); its dependencies
    and body are resolved as usual before the handler is queued.
    """
    signature = inspect.signature(handler)
    request = inspect.Parameter(_REQUEST, inspect.Parameter.KEYWORD_ONLY, annotation=Request)

    @functools.wraps(handler)
    async def in_pool(*args: Any, **kwargs: Any) -> T | Response:
        request = kwargs.pop(_REQUEST)
        try:
            return await get_heavy(request).call(functools.partial(handler, *args, **kwargs),
                                                 gone=lambda: disconnected(request))
        except ClientGone:
            return Response(status_code=CLIENT_GONE)   # nobody reads it (nginx's 499)

    in_pool.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=[*signature.parameters.values(), request])
    return in_pool
