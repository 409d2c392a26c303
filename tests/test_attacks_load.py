"""Issue 17's load attacks against `python -m app` in a subprocess: memory stays bounded under
sockets that send without end and returns after they leave (a bounded soak), and 31 pages
opening at once all get in or are told to wait."""

from __future__ import annotations

import concurrent.futures
import contextlib
import time

import httpx
import msgspec
import pytest
from viser import _messages
from web_helpers import SUBPROTOCOL, camera_message, frame_messages, start_app
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

SOAK_SOCKETS = 12
SOAK_BYTES_EACH = 64 * 1024 * 1024        # what each would send if it were let (it is not)
PART_BYTES = 60 * 1024
STAMPEDE = 31


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as status:
        line = next(x for x in status if x.startswith("VmRSS:"))
    return int(line.split()[1]) / 1024


@pytest.fixture(scope="module")
def served():
    yield from start_app()


def room_socket(url: str):
    room = httpx.get(url + "/", timeout=30).headers["location"].rstrip("/")
    return connect(url.replace("http", "ws") + room, subprotocols=[SUBPROTOCOL],
                   origin=url, open_timeout=60, max_size=None)


def flood(url: str) -> tuple[int, int | None]:
    """Open a room and send upload parts until the server closes the socket; returns (bytes
    sent, close code)."""
    part = msgspec.msgpack.encode(_messages.FileTransferPart(
        source_component_uuid="x", transfer_uuid="t", part_index=0,
        content=b"\0" * PART_BYTES).as_serializable_dict())
    sent = 0
    with room_socket(url) as ws:
        ws.send(camera_message())
        with contextlib.suppress(ConnectionClosed, OSError):
            while sent < SOAK_BYTES_EACH:
                ws.send(part)
                sent += len(part)
        with contextlib.suppress(ConnectionClosed, TimeoutError):
            while True:
                ws.recv(timeout=10)
        return sent, ws.close_code


@pytest.mark.slow
def test_memory_stays_bounded_and_returns_after_a_soak(served):
    proc, url = served
    httpx.get(url + "/api/health", timeout=30)
    before = rss_mb(proc.pid)
    peak = before
    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        jobs = [pool.submit(flood, url) for _ in range(SOAK_SOCKETS)]
        while not all(j.done() for j in jobs):
            peak = max(peak, rss_mb(proc.pid))
            time.sleep(0.05)
        results = [j.result() for j in jobs]
    time.sleep(2.0)                                   # the rooms' sockets are gone
    after = rss_mb(proc.pid)
    sent_mb = sum(s for s, _ in results) / 2**20
    print(f"soak: {SOAK_SOCKETS} sockets sent {sent_mb:.1f} MiB before being closed; RSS "
          f"{before:.0f} MB before, {peak:.0f} MB peak, {after:.0f} MB after")
    assert all(code in (1008, 1009) for _, code in results), results
    assert sent_mb < SOAK_SOCKETS * 8                 # each was cut off early
    assert peak - before < 150 and after - before < 60
    assert httpx.get(url + "/api/health", timeout=30).status_code == 200


def open_page(url: str) -> str:
    """One page's socket opening with the others: 'in' (the GUI arrived) or 'wait' (told
    to come back: 429 at the handshake, or closed 1013 with a note)."""
    try:
        with room_socket(url) as ws:
            ws.send(camera_message())
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                frame = ws.recv(timeout=max(deadline - time.monotonic(), 0.01))
                if isinstance(frame, bytes) and any(
                        m.get("type", "").startswith("Gui") for m in frame_messages(frame)):
                    return "in"
            return "late"
    except InvalidStatus as err:
        return "wait" if err.response.status_code == 429 else f"http {err}"
    except ConnectionClosed as err:
        return "wait" if err.rcvd and err.rcvd.code == 1013 else f"closed {err}"


@pytest.mark.slow
def test_a_stampede_of_pages_all_get_in_or_are_told_to_wait(served):
    _, url = served
    with concurrent.futures.ThreadPoolExecutor(STAMPEDE) as pool:
        outcomes = list(pool.map(lambda _: open_page(url), range(STAMPEDE)))
    print("stampede:", {o: outcomes.count(o) for o in set(outcomes)})
    assert set(outcomes) <= {"in", "wait"}, outcomes
    assert outcomes.count("in") >= STAMPEDE // 2
