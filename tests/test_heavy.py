"""The heavy pool: solves, exports and sweep maps in one worker and a short queue; one more is
429 `busy` at once (never a worker parked waiting); large answers streamed, places given back
whatever the client does."""

from __future__ import annotations

import contextlib
import json
import socket
import threading
from concurrent.futures import ThreadPoolExecutor

import httpx
import msgspec
import numpy as np
import pytest
from web_helpers import assert_reason, serving, wait_for

from app.export.report import CHUNK_VALUES, cycle_csv, cycle_json_chunks, cycle_to_dict
from app.kinematics import PRESETS, solve
from app.rooms import Room
from app.web import create_app, heavy
from app.web.api import export as export_api
from app.web.api import solve as solve_api
from app.web.api import sweep as sweep_api
from app.web.heavy import CAPACITY, WORKERS, Busy, HeavyPool

XY = {"x_param": "crank_radius_mm", "y_param": "rod_length_mm", "nx": 2, "ny": 2}
HANG_GUARD_S = 30       # a request that blocked would hang; this only bounds the test


class Gate:
    """Replaces a heavy function: each call counts itself and waits until `open()`."""

    def __init__(self, real):
        self.real, self.calls, self._open = real, 0, threading.Event()
        self._lock = threading.Lock()

    def __call__(self, *args, **kwargs):
        with self._lock:
            self.calls += 1
        self._open.wait(HANG_GUARD_S)
        return self.real(*args, **kwargs)

    def open(self) -> None:
        self._open.set()


@pytest.fixture
def served():
    """The app under uvicorn; yields (base URL, app)."""
    app = create_app(Room(PRESETS["paper-prototype"], samples=32))
    with serving(app) as host:
        yield f"http://{host}", app


@pytest.fixture
def gated_solve(monkeypatch):
    gate = Gate(solve)
    monkeypatch.setattr(solve_api, "solve", gate)
    yield gate
    gate.open()


def post_in_threads(url: str, bodies: list[dict]) -> list:
    """POST every body at once (one thread each); returns the futures of the responses."""
    pool = ThreadPoolExecutor(len(bodies))
    return [pool.submit(httpx.post, url, json=b, timeout=HANG_GUARD_S) for b in bodies]


# ---------------------------------------------------------------- the pool itself


def test_pool_admits_its_capacity_then_refuses_at_once():
    pool, release = HeavyPool(workers=2, waiting=1), threading.Event()
    try:
        futures = [pool.submit(lambda: release.wait(HANG_GUARD_S)) for _ in range(3)]
        with pytest.raises(Busy) as refused:
            pool.submit(lambda: None)
        assert refused.value.retry_after_s >= 1 and pool.admitted == 3
        release.set()
        assert all(f.result(HANG_GUARD_S) for f in futures)
        assert wait_for(lambda: pool.admitted == 0, "places given back")
        assert pool.submit(lambda: 7).result(HANG_GUARD_S) == 7
    finally:
        release.set()
        pool.close()


def test_closed_pool_refuses():
    pool = HeavyPool()
    pool.close()
    with pytest.raises(Busy):
        pool.submit(lambda: None)


# ---------------------------------------------------------------- 429 busy over HTTP


def test_heavy_requests_beyond_capacity_are_429_at_once(served, gated_solve):
    base, app = served
    admitted = post_in_threads(f"{base}/api/solve", [{"samples": 16}] * CAPACITY)
    assert wait_for(lambda: app.state.heavy.admitted == CAPACITY, "every place taken")
    assert gated_solve.calls == WORKERS           # the worker computes, the others wait
    # The pool is full: the next heavy request of any kind is refused while all are blocked.
    refused = [httpx.post(f"{base}/api/solve", json={"samples": 16}, timeout=HANG_GUARD_S),
               httpx.post(f"{base}/api/sweep", json=XY, timeout=HANG_GUARD_S),
               httpx.post(f"{base}/api/sweeps", json=XY, timeout=HANG_GUARD_S),
               httpx.get(f"{base}/api/export/cycle.csv", timeout=HANG_GUARD_S),
               httpx.get(f"{base}/api/export/mechanism.stl", timeout=HANG_GUARD_S)]
    for response in refused:
        body = assert_reason(response, 429, "busy")
        assert body["parameter"] is None and "busy" in body["message"]
        assert int(response.headers["Retry-After"]) >= 1
    assert not any(f.done() for f in admitted)    # the refusals did not wait for a place
    assert httpx.get(f"{base}/api/health", timeout=HANG_GUARD_S).status_code == 200
    gated_solve.open()
    assert [f.result().status_code for f in admitted] == [200] * CAPACITY
    assert wait_for(lambda: app.state.heavy.admitted == 0, "places given back")


def test_a_client_that_leaves_while_queued_is_dropped(served, gated_solve):
    base, app = served
    running = post_in_threads(f"{base}/api/solve", [{"samples": 16}] * WORKERS)
    assert wait_for(lambda: gated_solve.calls == WORKERS)
    with contextlib.suppress(httpx.TimeoutException):
        httpx.post(f"{base}/api/solve", json={"samples": 16}, timeout=0.5)   # leaves early
    assert wait_for(lambda: app.state.heavy.admitted == WORKERS, "the queued job dropped")
    gated_solve.open()
    assert [f.result().status_code for f in running] == [200] * WORKERS
    assert wait_for(lambda: app.state.heavy.admitted == 0)
    assert gated_solve.calls == WORKERS            # the one that left was never computed


def test_sweeps_now_and_as_jobs_share_the_pool(served, monkeypatch):
    base, app = served
    gate = Gate(sweep_api.sweep)
    monkeypatch.setattr(sweep_api, "sweep", gate)
    try:
        admitted = post_in_threads(f"{base}/api/sweep", [XY] * CAPACITY)
        assert wait_for(lambda: app.state.heavy.admitted == CAPACITY)
        assert_reason(httpx.post(f"{base}/api/sweeps", json=XY, timeout=HANG_GUARD_S),
                      429, "busy")
        gate.open()
        assert [f.result().status_code for f in admitted] == [200] * CAPACITY
    finally:
        gate.open()


def test_exports_run_in_the_pool(served, monkeypatch):
    base, app = served
    gate = Gate(export_api.mechanism_stl)
    monkeypatch.setattr(export_api, "mechanism_stl", gate)
    try:
        pool = ThreadPoolExecutor(1)
        pending = pool.submit(httpx.get, f"{base}/api/export/mechanism.stl",
                              timeout=HANG_GUARD_S)
        assert wait_for(lambda: gate.calls == 1 and app.state.heavy.admitted == 1)
        gate.open()
        assert pending.result().content.startswith(b"solid ")
    finally:
        gate.open()


# ---------------------------------------------------------------- streamed answers


def test_a_large_solve_is_streamed_in_bounded_pieces(served):
    base, _ = served
    with httpx.stream("POST", f"{base}/api/solve", json={"samples": 20_000},
                      timeout=HANG_GUARD_S) as response:
        assert response.status_code == 200
        assert response.headers["transfer-encoding"] == "chunked"
        assert "content-length" not in response.headers
        body = msgspec.json.decode(response.read())
    cycle = solve(PRESETS["paper-prototype"], 20_000)
    expected = cycle_to_dict(cycle, arrays=False)
    assert {k: body[k] for k in expected} == json.loads(json.dumps(expected))
    for group, arrays in (("arrays", cycle.arrays()), ("poses", cycle.poses)):
        assert body[group].keys() == arrays.keys()
        for name, values in arrays.items():
            np.testing.assert_array_equal(np.asarray(body[group][name]), values)


def test_json_pieces_hold_at_most_chunk_values_numbers():
    cycle = solve(PRESETS["paper-prototype"], 5000)
    pieces = list(cycle_json_chunks(cycle))
    widest = max(v[0].size for v in cycle.poses.values())     # 16 numbers per pose row
    assert max(len(p) for p in pieces) < CHUNK_VALUES * 30 + widest * 30
    assert len(b"".join(pieces)) > 20 * max(len(p) for p in pieces)


def _start_large_solve(base: str) -> socket.socket:
    """A raw client that asks for a 20,000-sample solve and reads almost nothing (a small
    receive buffer, so the server cannot finish the answer into the socket buffers)."""
    host, port = base.removeprefix("http://").split(":")
    body = b'{"samples": 20000}'
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.settimeout(HANG_GUARD_S)
    sock.connect((host, int(port)))
    sock.sendall(b"POST /api/solve HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                 b"content-type: application/json\r\ncontent-length: "
                 + str(len(body)).encode() + b"\r\n\r\n" + body)
    return sock


def test_a_client_that_leaves_mid_stream_gives_its_place_back(served):
    base, app = served
    with contextlib.closing(_start_large_solve(base)) as sock:
        assert sock.recv(4096).startswith(b"HTTP/1.1 200")
        assert app.state.heavy.admitted == 1       # held while the answer is sent
    assert wait_for(lambda: app.state.heavy.admitted == 0, "place given back")


def test_a_client_that_stops_reading_is_cut_off(served, monkeypatch):
    base, app = served
    monkeypatch.setattr(heavy, "SEND_TIMEOUT_S", 0.5)
    with contextlib.closing(_start_large_solve(base)):
        assert wait_for(lambda: app.state.heavy.admitted == 1)
        assert wait_for(lambda: app.state.heavy.admitted == 0, "a stalled reader cut off")


def test_streamed_exports_are_the_report_documents(served):
    base, _ = served
    csv = httpx.get(f"{base}/api/export/cycle.csv?samples=9000", timeout=HANG_GUARD_S)
    assert csv.headers["transfer-encoding"] == "chunked"
    assert csv.text == cycle_csv(solve(PRESETS["paper-prototype"], 9000))
