"""Sweep maps on the server: at most two at a time, long ones as background jobs with progress.

    sweeps = SweepService()                          # create_app makes one; close() at shutdown
    result = sweeps.run(request)                     # now (blocks; BusyError when full)
    job = sweeps.submit(request)                     # later: poll sweeps.get(job.id).as_dict()

Every sweep, immediate or background, takes one of `MAX_RUNNING` slots, so at most two maps
are computed at once whatever the number of callers. The job table keeps `MAX_JOBS` jobs: a
new job evicts the oldest finished one, and is refused (BusyError) while `MAX_ACTIVE` jobs are
still queued or running. Results are kept as the core's `SweepMap` (numpy), turned into JSON
only when asked for.
"""

from __future__ import annotations

import logging
import secrets
import threading
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from ..kinematics import DesignError
from ..kinematics.sweep import SweepMap
from .errors import error_body

MAX_RUNNING = 2          # sweeps computed at once (the machine has two cores)
MAX_ACTIVE = 2           # background jobs queued or running at once
MAX_JOBS = 8             # jobs remembered (finished ones are evicted oldest first)
SLOT_WAIT_S = 10.0       # how long an immediate sweep waits for a free slot

log = logging.getLogger(__name__)

SweepFn = Callable[[Callable[[int, int], None] | None], SweepMap]


class BusyError(Exception):
    """No sweep slot or job place is free; try again later (HTTP 429)."""


class Cancelled(Exception):
    """Raised inside a sweep's progress callback when the service shuts down."""


@dataclass
class SweepJob:
    """One background sweep. `state`: queued, running, done, failed or cancelled."""

    id: str
    total: int
    state: str = "queued"
    done: int = 0
    result: SweepMap | None = None
    error: dict | None = None
    extra: dict | None = None     # added to the result (e.g. the design's marker)

    @property
    def active(self) -> bool:
        return self.state in ("queued", "running")

    def as_dict(self, to_dict: Callable[[SweepMap], dict]) -> dict[str, Any]:
        out: dict[str, Any] = {"id": self.id, "state": self.state, "done": self.done,
                               "total": self.total}
        if self.result is not None:
            out["result"] = {**to_dict(self.result), **(self.extra or {})}
        if self.error is not None:
            out["error"] = self.error
        return out


class SweepService:
    """The bounded sweep slots and the bounded job table of one app."""

    def __init__(self) -> None:
        self._slots = threading.BoundedSemaphore(MAX_RUNNING)
        self._jobs: OrderedDict[str, SweepJob] = OrderedDict()
        self._lock = threading.Lock()
        self._closed = threading.Event()
        self._pool: ThreadPoolExecutor | None = None

    def run(self, fn: SweepFn) -> SweepMap:
        """Compute a sweep now, in the calling thread, once a slot is free."""
        if not self._slots.acquire(timeout=SLOT_WAIT_S):
            raise BusyError(f"{MAX_RUNNING} sweeps are running; try again in a moment.")
        try:
            return fn(None)
        finally:
            self._slots.release()

    def submit(self, fn: SweepFn, total: int, extra: dict | None = None) -> SweepJob:
        """Start a sweep in the background and return its job (state `queued`)."""
        with self._lock:
            if self._closed.is_set() or sum(j.active for j in self._jobs.values()) >= MAX_ACTIVE:
                raise BusyError(f"{MAX_ACTIVE} sweep jobs are already queued or running; "
                                "wait for one to finish.")
            self._evict()
            job = SweepJob(secrets.token_hex(8), total, extra=extra)
            self._jobs[job.id] = job
            if self._pool is None:
                self._pool = ThreadPoolExecutor(MAX_ACTIVE, thread_name_prefix="flaplab-sweep")
            self._pool.submit(self._work, job, fn)
        return job

    def get(self, job_id: str) -> SweepJob | None:
        with self._lock:
            return self._jobs.get(job_id)

    def close(self) -> None:
        """Cancel queued and running jobs (at their next block) and stop the workers."""
        self._closed.set()
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)

    def _evict(self) -> None:
        while len(self._jobs) >= MAX_JOBS:
            oldest = next((k for k, j in self._jobs.items() if not j.active), None)
            if oldest is None:   # cannot happen while MAX_ACTIVE < MAX_JOBS
                raise BusyError("The job table is full.")
            del self._jobs[oldest]

    def _work(self, job: SweepJob, fn: SweepFn) -> None:
        with self._slots:
            if self._closed.is_set():
                job.state = "cancelled"
                return
            job.state = "running"
            try:
                job.result = fn(lambda done, total: self._progress(job, done))
                job.done, job.state = job.total, "done"
            except Cancelled:
                job.state = "cancelled"
            except DesignError as err:
                job.error, job.state = err.as_dict(), "failed"
            except Exception:   # a bug must not leave the job "running" (and its place taken)
                log.exception("sweep job %s failed", job.id)
                job.error = error_body("internal-error", "The sweep failed unexpectedly.")
                job.state = "failed"

    def _progress(self, job: SweepJob, done: int) -> None:
        if self._closed.is_set():
            raise Cancelled
        job.done = done
