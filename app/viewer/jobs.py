"""`LatestJob`: background work where only the newest request matters (sweep maps, Jacobians).

One worker thread per job, started on the first request: one computation at a time, never in
a GUI callback. A request made while another runs supersedes it: the running one is abandoned
at its next progress report (`check()`), queued ones are dropped, and only the newest result
is delivered. A request submitted with `supersede=False` (a map following a dragged slider)
lets the running computation finish and be delivered first, so results keep arriving while
requests come faster than they are computed; still only the newest waiting one runs next.

    job = LatestJob(compute=lambda req, check: heavy(req, check), deliver=show, name="map")
    job.submit(request)      # returns at once
    job.stop()
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from ..kinematics import DesignError

JOIN_TIMEOUT_S = 2.0
log = logging.getLogger(__name__)


class Superseded(Exception):
    """Raised by `check()` inside a computation that a newer request (or stop) replaced."""


#: compute(request, check) -> result; call check() now and then to give way to newer work.
Compute = Callable[[Any, Callable[[], None]], Any]


class LatestJob:
    """A worker thread that computes the newest request and delivers its result.

    Args:
        compute: `compute(request, check) -> result`, run in the worker thread.
        deliver: `deliver(request, result)`, called in the worker thread for the newest
            request only. A `DesignError` or `ValueError` from compute is delivered as the
            result; any other exception (in compute or deliver) is logged; `Superseded` is
            dropped. The worker survives them all.
        name: thread name.
    """

    def __init__(self, compute: Compute, deliver: Callable[[Any, Any], None], name: str):
        self._compute, self._deliver, self._name = compute, deliver, name
        self._cond = threading.Condition()
        self._pending: Any = None
        self._has_pending = False
        self._serial = 0               # number of the newest request
        self._cancel_below = 0         # requests numbered below this are abandoned
        self._stopped = False
        self._thread: threading.Thread | None = None
        self._idle = threading.Event()
        self._idle.set()

    def submit(self, request: Any, supersede: bool = True) -> int:
        """Queue `request` (replacing any older waiting one); returns its serial number.

        Args:
            supersede: abandon the running computation (True), or let it finish and be
                delivered before this one runs (False).
        """
        with self._cond:
            if self._stopped:
                return self._serial
            self._serial += 1
            if supersede:
                self._cancel_below = self._serial
            self._pending, self._has_pending = request, True
            self._idle.clear()
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
                self._thread.start()
            self._cond.notify()
            return self._serial

    @property
    def serial(self) -> int:
        return self._serial

    def wait_idle(self, timeout: float) -> bool:
        """Wait until every request so far is computed (or dropped); False on timeout."""
        return self._idle.wait(timeout)

    def stop(self) -> None:
        """Abandon the running computation and end the worker."""
        with self._cond:
            self._stopped = True
            self._cond.notify()
            thread = self._thread
        if thread is not None:
            thread.join(JOIN_TIMEOUT_S)

    def _next(self) -> tuple[Any, int] | None:
        with self._cond:
            while not (self._has_pending or self._stopped):
                self._cond.wait()
            if self._stopped:
                self._idle.set()
                return None
            self._has_pending = False
            return self._pending, self._serial

    def _run(self) -> None:
        while (item := self._next()) is not None:
            try:
                self._serve(*item)
            except Exception:           # a bug: logged, and the worker keeps serving
                log.exception("%s failed on %r", self._name, item[0])
            self._settle()

    def _serve(self, request: Any, serial: int) -> None:
        def check() -> None:
            if self._stopped or serial < self._cancel_below:
                raise Superseded

        try:
            result = self._compute(request, check)
        except Superseded:
            return
        except (DesignError, ValueError) as err:   # delivered: the panel says why
            result = err
        with self._cond:
            current = serial >= self._cancel_below and not self._stopped
        if current:
            self._deliver(request, result)

    def _settle(self) -> None:
        with self._cond:
            if not self._has_pending:
                self._idle.set()
