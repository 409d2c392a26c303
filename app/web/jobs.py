"""Sweep maps as background jobs with progress, computed in the app's heavy pool.

    sweeps = SweepService(pool)                      # create_app makes one; close() at shutdown
    job = sweeps.submit(fn, total)                   # poll sweeps.get(job.id).as_dict(...)

A job takes a place in the `HeavyPool` (`app.web.heavy`) like any heavy request, so sweeps
now (POST /api/sweep, run by the pool directly) and background sweeps share its worker. The
job table keeps `MAX_JOBS` jobs: a new job evicts the oldest finished one, and is refused
(`Busy`) while `MAX_ACTIVE` jobs are still queued or running, or when the pool is full.
Results are kept as the core's `SweepMap` (numpy), turned into JSON only when asked for.
"""

from __future__ import annotations

import logging
import secrets
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..kinematics import DesignError
from ..kinematics.sweep import SweepMap
from .errors import error_body
from .heavy import Busy, HeavyPool

MAX_ACTIVE = 2           # background jobs queued or running at once
MAX_JOBS = 8             # jobs remembered (finished ones are evicted oldest first)

log = logging.getLogger(__name__)

SweepFn = Callable[[Callable[[int, int], None] | None], SweepMap]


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
    """The bounded job table of one app; the jobs run in its heavy pool."""

    def __init__(self, pool: HeavyPool | None = None) -> None:
        self._own_pool = pool is None
        self._pool = pool or HeavyPool()
        self._jobs: OrderedDict[str, SweepJob] = OrderedDict()
        self._lock = threading.Lock()
        self._closed = threading.Event()

    def submit(self, fn: SweepFn, total: int, extra: dict | None = None) -> SweepJob:
        """Start a sweep in the background and return its job (state `queued`).

        Raises:
            Busy: `MAX_ACTIVE` jobs are queued or running, or the heavy pool is full.
        """
        with self._lock:
            if self._closed.is_set():
                raise Busy("The server is shutting down.")
            if sum(j.active for j in self._jobs.values()) >= MAX_ACTIVE:
                raise Busy(f"{MAX_ACTIVE} sweep jobs are already queued or running; "
                           "wait for one to finish.", self._pool.retry_after_s())
            job = SweepJob(secrets.token_hex(8), total, extra=extra)
            future = self._pool.submit(lambda: self._work(job, fn))
            future.add_done_callback(lambda f: self._dropped(job) if f.cancelled() else None)
            self._evict()
            self._jobs[job.id] = job
        return job

    def get(self, job_id: str) -> SweepJob | None:
        with self._lock:
            return self._jobs.get(job_id)

    def close(self) -> None:
        """Cancel queued and running jobs (at their next block); stop a pool of its own."""
        self._closed.set()
        if self._own_pool:
            self._pool.close()

    def _evict(self) -> None:
        while len(self._jobs) >= MAX_JOBS:
            oldest = next((k for k, j in self._jobs.items() if not j.active), None)
            if oldest is None:   # cannot happen while MAX_ACTIVE < MAX_JOBS
                raise Busy("The job table is full.")
            del self._jobs[oldest]

    def _work(self, job: SweepJob, fn: SweepFn) -> None:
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

    @staticmethod
    def _dropped(job: SweepJob) -> None:
        """A job the pool dropped before it ran (at shutdown)."""
        job.state = "cancelled"

    def _progress(self, job: SweepJob, done: int) -> None:
        if self._closed.is_set():
            raise Cancelled
        job.done = done
