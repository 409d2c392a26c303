"""`LatestJob`: one computation at a time in the background, the newest request wins."""

from __future__ import annotations

import threading
import time

import pytest
from web_helpers import wait_for

from app.kinematics import DesignError
from app.viewer.jobs import LatestJob

WAIT_S = 5.0


class Recorder:
    def __init__(self):
        self.delivered: list[tuple] = []
        self.started: list = []
        self.running = 0
        self.most_running = 0
        self.lock = threading.Lock()

    def deliver(self, request, result):
        self.delivered.append((request, result))


def test_delivers_the_result_of_a_request():
    rec = Recorder()
    job = LatestJob(lambda req, check: req * 2, rec.deliver, name="t")
    try:
        job.submit(21)
        assert job.wait_idle(WAIT_S)
        assert rec.delivered == [(21, 42)]
    finally:
        job.stop()


def test_a_newer_request_supersedes_the_running_one_and_only_it_is_delivered():
    rec = Recorder()
    release = threading.Event()

    def compute(req, check):
        with rec.lock:
            rec.started.append(req)
            rec.running += 1
            rec.most_running = max(rec.most_running, rec.running)
        try:
            if req == "slow":
                release.wait(WAIT_S)      # held until both newer requests are queued
            for _ in range(50):           # progress reports
                check()
            return f"done {req}"
        finally:
            with rec.lock:
                rec.running -= 1

    job = LatestJob(compute, rec.deliver, name="t")
    try:
        job.submit("slow")
        wait_for(lambda: rec.started, what="the slow request to start", timeout=WAIT_S)
        job.submit("middle")              # dropped: replaced before it starts
        job.submit("fast")
        release.set()
        assert job.wait_idle(WAIT_S)
        assert rec.delivered == [("fast", "done fast")]
        assert rec.started == ["slow", "fast"]
        assert rec.most_running == 1      # never two at once
    finally:
        job.stop()


def test_rejections_are_delivered_and_bugs_do_not_kill_the_worker(caplog):
    rec = Recorder()

    def compute(req, check):
        if req == "reject":
            raise DesignError("jams", "it jams", None)
        if req == "bug":
            raise ZeroDivisionError("bug")
        return req

    job = LatestJob(compute, rec.deliver, name="t")
    try:
        for req in ("reject", "bug", "fine"):
            job.submit(req)
            assert job.wait_idle(WAIT_S)
        assert [r for r, _ in rec.delivered] == ["reject", "fine"]
        assert isinstance(rec.delivered[0][1], DesignError)
        assert "bug" in caplog.text
    finally:
        job.stop()


def test_stop_abandons_the_running_computation():
    started = threading.Event()
    rec = Recorder()

    def compute(req, check):
        started.set()
        while True:
            check()
            time.sleep(0.002)     # the time a computation takes: it never ends by itself

    job = LatestJob(compute, rec.deliver, name="t")
    job.submit(1)
    assert started.wait(WAIT_S)
    job.stop()
    assert not job._thread.is_alive()
    assert rec.delivered == []
    job.submit(2)                        # ignored after stop
    assert rec.delivered == []


def test_no_thread_until_the_first_request():
    job = LatestJob(lambda r, c: r, lambda r, x: None, name="t")
    assert job._thread is None
    assert job.wait_idle(0.0)
    job.stop()


@pytest.mark.parametrize("n", [1, 30])
def test_serial_counts_requests(n):
    job = LatestJob(lambda r, c: r, lambda r, x: None, name="t")
    try:
        for i in range(n):
            job.submit(i)
        assert job.serial == n
        assert job.wait_idle(WAIT_S)
    finally:
        job.stop()


def _while_the_first_runs(submits: list[tuple[int, bool]]) -> tuple[list, list]:
    """Submit request 1 (it waits until released), then `submits` ((request, supersede))
    while it runs; returns (requests started, (request, result) delivered)."""
    rec = Recorder()
    release = threading.Event()

    def compute(req, check):
        rec.started.append(req)
        if req == 1:
            release.wait(WAIT_S)
        for _ in range(20):
            check()
        return req * 10

    job = LatestJob(compute, rec.deliver, name="t")
    try:
        job.submit(1, supersede=False)
        wait_for(lambda: rec.started, what="the first request to start", timeout=WAIT_S)
        for req, supersede in submits:
            job.submit(req, supersede=supersede)
        release.set()
        assert job.wait_idle(WAIT_S)
        return rec.started, rec.delivered
    finally:
        job.stop()


def test_a_request_that_does_not_supersede_lets_the_running_one_finish():
    """Requests arriving faster than they are computed (a dragged slider): each finished
    computation is delivered, and of the requests that waited meanwhile only the newest
    runs next."""
    started, delivered = _while_the_first_runs([(2, False), (3, False), (4, False)])
    assert started == [1, 4]
    assert delivered == [(1, 10), (4, 40)]


def test_a_superseding_request_still_abandons_a_running_one():
    started, delivered = _while_the_first_runs([(2, False), (3, True)])  # 3: "Compute map"
    assert started == [1, 3]
    assert delivered == [(3, 30)]
