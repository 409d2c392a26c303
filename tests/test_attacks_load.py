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
SOAK_BYTES_EACH = 16 * 1024 * 1024        # what each tries to send
PART_BYTES = 48 * 1024
STAMPEDE = 31
SOAK_ROUNDS = 4


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as status:
        line = next(x for x in status if x.startswith("VmRSS:"))
    return int(line.split()[1]) / 1024


@pytest.fixture(scope="module")
def served():
    yield from start_app()


def room_socket(url: str, room: str | None = None):
    room = room or httpx.get(url + "/", timeout=30).headers["location"].rstrip("/")
    return connect(url.replace("http", "ws") + room, subprotocols=[SUBPROTOCOL],
                   origin=url, open_timeout=60, max_size=None)


def flood(url: str, room: str) -> tuple[int, int | None]:
    """Send upload parts into `room` until the server closes the socket; returns (bytes
    sent, close code)."""
    part = msgspec.msgpack.encode(_messages.FileTransferPart(
        source_component_uuid="x", transfer_uuid="t", part_index=0,
        content=b"\0" * PART_BYTES).as_serializable_dict())
    sent = 0
    with room_socket(url, room) as ws:
        ws.send(camera_message())
        with contextlib.suppress(ConnectionClosed, OSError):
            while sent < SOAK_BYTES_EACH:
                ws.send(part)
                sent += len(part)
        with contextlib.suppress(ConnectionClosed, TimeoutError):
            while True:
                ws.recv(timeout=10)
        return sent, ws.close_code


def soak_round(proc, url: str, room: str) -> tuple[float, list[tuple[int, int | None]]]:
    """`SOAK_SOCKETS` floods at once into `room`; (peak RSS MB, their results)."""
    peak = rss_mb(proc.pid)
    with concurrent.futures.ThreadPoolExecutor(SOAK_SOCKETS) as pool:
        jobs = [pool.submit(flood, url, room) for _ in range(SOAK_SOCKETS)]
        while not all(j.done() for j in jobs):
            peak = max(peak, rss_mb(proc.pid))
            time.sleep(0.05)
    return peak, [j.result() for j in jobs]


@pytest.mark.slow
def test_memory_stays_bounded_and_returns_after_a_soak(served):
    """Rounds of floods into one room: each socket is closed (1008) after its budget, and
    memory levels off: the last round leaves it about where the one before did. (The
    Python heap does not grow at all from round to round, measured with tracemalloc in
    process; what the process's RSS gains in the first rounds is the C allocator's per-thread
    arenas filling, which it keeps; MALLOC_ARENA_MAX=2 makes that ~120 MB once.)"""
    proc, url = served
    room = httpx.get(url + "/", timeout=30).headers["location"].rstrip("/")
    with room_socket(url, room) as ws:                # the room exists before the soak
        ws.send(camera_message())
        ws.recv(timeout=30)
    before = rss_mb(proc.pid)
    rounds = []
    for _ in range(SOAK_ROUNDS):
        peak, results = soak_round(proc, url, room)
        time.sleep(1.0)                               # the sockets are gone
        rounds.append((peak, rss_mb(proc.pid), sum(s for s, _ in results) / 2**20))
        assert all(code == 1008 for _, code in results), results
    shown = "; ".join(f"round {k + 1}: sent {sent:.0f} MiB, peak {peak:.0f} MB, after "
                      f"{after:.0f} MB" for k, (peak, after, sent) in enumerate(rounds))
    print(f"soak: {SOAK_SOCKETS} sockets at once into one room, {SOAK_ROUNDS} rounds: RSS "
          f"{before:.0f} MB before; {shown}")
    assert max(peak for peak, _, _ in rounds) - before < 300
    assert rounds[-1][1] - rounds[-2][1] < 30         # levelled off: no growth per round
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
