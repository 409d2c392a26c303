"""The public server's limits: a request's head must arrive within the header timeout (from
the connection, or from the request's first byte on a kept-alive one), its body within the
body timeout; `serve` runs with these settings. Real uvicorn on a loopback port, real
sockets."""

from __future__ import annotations

import contextlib
import gc
import io
import json
import socket
import time

import pytest
import uvicorn
from web_helpers import serving

from app.kinematics import PRESETS
from app.rooms import Room, RoomRegistry
from app.server import bind_socket, serve
from app.turn_recorder import TurnRecorder
from app.web import create_app
from app.web.limits import (
    BodyLimit,
    TimedH11Protocol,
    uvicorn_config,
)

SHORT_S = 0.5
GUARD_S = 15        # a connection the server never closes would hang the test; this bounds it


@pytest.fixture(scope="module")
def host():
    with serving(create_app(Room()), header_timeout_s=SHORT_S) as h:
        yield h


def connect(host: str) -> socket.socket:
    name, port = host.split(":")
    return socket.create_connection((name, int(port)), timeout=GUARD_S)


def read_all(sock: socket.socket) -> bytes:
    """Everything the server sends until it closes the connection."""
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return data


def answer(data: bytes) -> tuple[int, dict]:
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body)


def test_the_public_server_config_has_the_documented_limits():
    """The figures docs/using.md gives users (10 s for a request's head or body, 64 KiB of
    body), written here as the specification rather than read from the module: changing one
    is a change of what users were told."""
    config = uvicorn_config(create_app(Room()))
    assert config.http is TimedH11Protocol and config.header_timeout_s == 10.0
    assert config.timeout_keep_alive == 5
    assert config.ws_ping_interval == config.ws_ping_timeout == 20.0
    assert uvicorn_config(create_app(Room()), header_timeout_s=3.0).header_timeout_s == 3.0
    limit = BodyLimit(echo)
    assert (limit.limit, limit.timeout_s) == (64 * 1024, 10.0)


def test_a_connection_that_sends_nothing_is_closed(host):
    with connect(host) as sock:
        start = time.monotonic()
        assert read_all(sock) == b""                  # closed without an answer
        assert time.monotonic() - start < GUARD_S


def test_a_request_head_that_stops_halfway_is_408(host):
    with connect(host) as sock:
        sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
        status, body = answer(read_all(sock))
    assert status == 408 and body["reason"] == "request-timeout" and body["message"]


def test_a_slow_loris_is_closed_however_steadily_it_trickles(host):
    request = b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Padding: " + b"a" * 100
    with connect(host) as sock:
        sent, closed = 0, False
        for byte in request:                          # one byte every 50 ms: 5 s in all
            try:
                sock.sendall(bytes([byte]))
            except OSError:
                closed = True
                break
            sent += 1
            time.sleep(0.05)
        data = b"" if closed else read_all(sock)
    assert closed or data.startswith(b"HTTP/1.1 408"), data
    assert sent < len(request)                        # cut before the head was done


def test_a_kept_alive_connection_times_its_next_head_too(host):
    with connect(host) as sock:
        sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        first = sock.recv(65536)
        assert first.startswith(b"HTTP/1.1 200")
        sock.sendall(b"GET /api/health HTTP/1.1\r\n")
        status, body = answer(read_all(sock))
    assert status == 408 and body["reason"] == "request-timeout"


def test_a_prompt_request_is_answered_as_usual(host):
    with connect(host) as sock:
        time.sleep(SHORT_S / 2)
        sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        data = read_all(sock)
    assert data.startswith(b"HTTP/1.1 200") and b'"status":"ok"' in data


async def echo(scope, receive, send):
    """An ASGI app that answers with the body it got."""
    message = await receive()
    await send({"type": "http.response.start", "status": 200, "headers": []})
    await send({"type": "http.response.body", "body": message.get("body", b"")})


@pytest.fixture(scope="module")
def body_host():
    with serving(BodyLimit(echo, timeout_s=SHORT_S)) as h:
        yield h


def test_a_body_that_stops_halfway_is_408(body_host):
    with connect(body_host) as sock:
        sock.sendall(b"POST / HTTP/1.1\r\nHost: x\r\ncontent-length: 100\r\n\r\n" + b"x" * 10)
        status, body = answer(read_all(sock))
    assert status == 408 and body["reason"] == "request-timeout"


def test_a_whole_body_reaches_the_app(body_host):
    with connect(body_host) as sock:
        sock.sendall(b"POST / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                     b"content-length: 5\r\n\r\nhello")
        assert read_all(sock).endswith(b"\r\n5\r\nhello\r\n0\r\n\r\n")   # chunked


def test_a_body_over_the_limit_is_413_unread(body_host):
    with connect(body_host) as sock:
        sock.sendall(b"POST / HTTP/1.1\r\nHost: 127.0.0.1\r\ncontent-length: 10000000\r\n\r\n")
        status, body = answer(read_all(sock))
    assert status == 413 and body["reason"] == "body-too-large"


def test_serve_uses_the_public_config_and_freezes_the_startup_heap(monkeypatch):
    seen = {}

    def run(self, sockets):
        seen["http"], seen["frozen"] = self.config.http, gc.get_freeze_count()

    monkeypatch.setattr(uvicorn.Server, "run", run)
    gc.unfreeze()
    sock = bind_socket("127.0.0.1", 0)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            serve(RoomRegistry(PRESETS["paper-prototype"]), sock, "http://127.0.0.1:1/",
                  TurnRecorder(), frozenset({"127.0.0.1"}))
    finally:
        sock.close()
        gc.unfreeze()
    assert seen["http"] is TimedH11Protocol and seen["frozen"] > 10_000
