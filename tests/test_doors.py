"""The doors (issue 9): no listener but the public port takes a client; the public port
answers only allowed Host names (DNS rebinding), takes state changes only from its own pages
(Origin), changes nothing on a GET, and caps viewer sockets per room and in all."""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import socket
import stat
import time
from urllib.parse import urlencode

import httpx
import pytest
import viser
from fastapi.testclient import TestClient
from hypothesis import given
from hypothesis import strategies as st
from web_helpers import (
    SUBPROTOCOL,
    assert_reason,
    bare_lab,
    bare_server,
    frame_messages,
    listening_addresses,
    listening_unix_paths,
    serving,
    start_app,
    wait_for,
)
from websockets.asyncio.client import unix_connect
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app import guarded_viser
from app.kinematics import PRESETS
from app.rooms import RoomRegistry, new_room_id
from app.web import create_app, pages
from app.web.doors import allowed_hosts, link_base, normal_host, same_origin
from app.web.sockets import SocketBook

PROTOTYPE = PRESETS["paper-prototype"]
EVIL = "rebind.evil.example"


# ---------------------------------------------------------------- internal viser servers


def unix_http_get(path: str, headers: dict | None = None) -> bytes:
    """A plain HTTP GET / over a Unix socket; the raw answer."""
    lines = ["GET / HTTP/1.1", "Host: localhost",
             *(f"{k}: {v}" for k, v in (headers or {}).items()), "", ""]
    with socket.socket(socket.AF_UNIX) as sock:
        sock.settimeout(10)
        sock.connect(path)
        sock.sendall("\r\n".join(lines).encode())
        answer = b""
        while b"\r\n\r\n" not in answer:
            chunk = sock.recv(4096)
            if not chunk:
                break
            answer += chunk
    return answer


async def websocket_refusal(path: str) -> int:
    """The HTTP status a websocket handshake without the secret gets on a Unix socket."""
    try:
        async with unix_connect(path, uri="ws://localhost/", subprotocols=[SUBPROTOCOL],
                                open_timeout=10):
            return 101
    except InvalidStatus as err:
        return err.response.status_code


def run_async(coro):
    """`asyncio.run(coro)` in a thread of its own (the test thread may have a loop already:
    Playwright's sync API leaves one running for the session's browser)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def assert_refuses(path: str) -> None:
    """An internal socket refuses a websocket without the secret and any HTTP GET."""
    assert run_async(websocket_refusal(path)) == 403
    for headers in ({}, guarded_viser.door_header()):      # even with the secret: no page
        answer = unix_http_get(path, headers)
        assert answer.startswith(b"HTTP/1.1 403"), answer[:80]
        assert b"<html" not in answer.lower() and b"internal FlapLab port" in answer


@pytest.fixture(scope="module")
def internal():
    server = bare_server()
    yield server
    server.stop()


def test_an_internal_server_has_no_tcp_listener(internal):
    before = listening_addresses(os.getpid())
    extra = bare_server()
    try:
        assert listening_addresses(os.getpid()) == before
        assert extra.address in listening_unix_paths(os.getpid())
    finally:
        extra.stop()
    assert not os.path.exists(extra.address)


def test_its_socket_is_in_a_private_directory(internal):
    mode = os.stat(os.path.dirname(internal.address)).st_mode
    assert stat.S_IMODE(mode) == 0o700 and stat.S_ISSOCK(os.stat(internal.address).st_mode)


def test_it_refuses_a_websocket_without_the_secret_and_every_http_get(internal):
    assert_refuses(internal.address)


def test_the_proxy_side_opens_it(internal):
    async def first_frame() -> bytes:
        async with guarded_viser.connect(internal.address, [SUBPROTOCOL]) as ws:
            return await ws.recv()

    assert frame_messages(run_async(first_frame()))


def test_other_viser_servers_of_the_process_are_not_changed(internal):
    plain = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        port = plain.get_port()
        assert isinstance(port, int)
        assert ("0100007F", port) in listening_addresses(os.getpid())
    finally:
        plain.stop()


@pytest.fixture
def running_app():
    yield from start_app()


def test_the_whole_process_listens_on_the_public_port_only(running_app):
    proc, url = running_app
    with httpx.Client(base_url=url, timeout=30) as client:
        room_path = client.get("/").headers["location"]
        ws = connect(url.replace("http", "ws") + room_path.rstrip("/"),
                     subprotocols=[SUBPROTOCOL], open_timeout=30)
        ws.recv(timeout=30)                                  # a room with its viewer
        assert client.get("/api/export/cycle.html?seconds=0.5").status_code == 200   # recorder
    try:
        port = int(url.rsplit(":", 1)[1])
        assert listening_addresses(proc.pid) == [("0100007F", port)]
        internal = wait_for(lambda: len(listening_unix_paths(proc.pid)) >= 3
                            and listening_unix_paths(proc.pid))
        assert internal, "the default room's viewer, the new room's, the recorder"
        for path in internal:
            assert_refuses(path)
    finally:
        ws.close()


# ---------------------------------------------------------------- Host and Origin


@pytest.fixture
def lab():
    """The app (rooms without viewers) on loopback; yields (host:port, rooms)."""
    rooms = RoomRegistry(PROTOTYPE, max_rooms=4)
    with serving(create_app(rooms, hosts=allowed_hosts(extra=["lab.example"]))) as host:
        yield host, rooms


def port_of(host: str) -> str:
    return host.rsplit(":", 1)[1]


def test_a_foreign_host_name_is_400_for_every_route(lab):
    host, rooms = lab
    port = port_of(host)
    for path in ("/api/health", "/", "/api/share-link", f"/r/{rooms.default.id}/", "/about"):
        response = httpx.get(f"http://{host}{path}", headers={"Host": f"{EVIL}:{port}"},
                             timeout=10)
        assert_reason(response, 400, "host-not-allowed")
        assert EVIL in response.json()["message"]
        assert "location" not in response.headers


def test_dns_rebinding_cannot_open_a_viewer_socket(lab):
    host, rooms = lab
    port = port_of(host)
    loopback = socket.create_connection(("127.0.0.1", int(port)), timeout=10)
    with pytest.raises(InvalidStatus) as info:     # what a rebound name sends to loopback
        connect(f"ws://{EVIL}:{port}/r/{new_room_id()}", sock=loopback,
                subprotocols=[SUBPROTOCOL], open_timeout=10, origin=f"http://{EVIL}:{port}")
    assert info.value.response.status_code == 400
    assert b"host-not-allowed" in info.value.response.body and len(rooms) == 1


@pytest.mark.parametrize("name", ["localhost", "127.0.0.1", "[::1]", "LocalHost",
                                  "lab.example"])
def test_allowed_host_names_are_answered(lab, name):
    host, _ = lab
    response = httpx.get(f"http://{host}/api/share-link",
                         headers={"Host": f"{name}:{port_of(host)}"}, timeout=10)
    assert response.status_code == 200
    assert response.json()["url"].startswith(f"http://{name}:{port_of(host)}/share?")


def test_host_names_are_compared_without_port_case_brackets_or_final_dot():
    assert normal_host("LocalHost.:8000") == "localhost"
    assert normal_host("[::1]:8000") == "::1" and normal_host("::1") == "::1"
    hosts = allowed_hosts("192.168.1.5", ["Lab.Example", "[fe80::1]"])
    assert {"localhost", "127.0.0.1", "::1", "192.168.1.5", "lab.example", "fe80::1"} == hosts
    assert allowed_hosts("0.0.0.0") == allowed_hosts()       # a wildcard adds no name


def test_links_use_an_allowed_host_and_never_echo_another():
    hosts = allowed_hosts()
    assert link_base("localhost:8000", hosts, "http://127.0.0.1:8000/") == \
        "http://localhost:8000/"
    assert link_base(f"{EVIL}:8000", hosts, "http://127.0.0.1:8000/") == \
        "http://127.0.0.1:8000/"
    assert link_base(None, hosts, "http://127.0.0.1:8000") == "http://127.0.0.1:8000/"


@given(origin_host=st.sampled_from(["127.0.0.1", "localhost", EVIL]),
       origin_port=st.sampled_from(["8000", "8001", ""]),
       scheme=st.sampled_from(["http", "https", "null", "file"]))
def test_same_origin_means_scheme_host_and_port(origin_host, origin_port, scheme):
    origin = f"{scheme}://{origin_host}" + (f":{origin_port}" if origin_port else "")
    expected = scheme == "http" and origin_host == "127.0.0.1" and origin_port == "8000"
    assert same_origin(origin, "127.0.0.1:8000") == expected


def foreign_origins(host: str) -> list[str]:
    return [f"http://{EVIL}", f"http://127.0.0.1:{int(port_of(host)) + 1}", "null",
            f"https://{host}"]


def test_a_state_change_from_another_origin_is_403_and_changes_nothing(lab):
    host, rooms = lab
    base = f"http://{host}"
    for origin in foreign_origins(host):
        headers = {"Origin": origin}
        assert_reason(httpx.put(f"{base}/api/design", json={"crank_radius_mm": 2.0},
                                headers=headers, timeout=10), 403, "cross-origin")
        assert_reason(httpx.post(f"{base}/api/rooms", json={}, headers=headers, timeout=10),
                      403, "cross-origin")
        assert httpx.post(f"{base}/share?preset=figure-eight", headers=headers,
                          timeout=10).status_code == 403
    assert rooms.default.snapshot.generation == 0 and len(rooms) == 1


def test_a_state_change_from_the_labs_own_page_or_a_script_passes(lab):
    host, rooms = lab
    base = f"http://{host}"
    for headers in ({"Origin": base}, {}):
        assert httpx.put(f"{base}/api/design", json={"crank_radius_mm": 2.0},
                         headers=headers, timeout=10).status_code == 200
    opened = httpx.post(f"{base}/share?preset=figure-eight", headers={"Origin": base},
                        timeout=10)
    assert opened.status_code == 303 and len(rooms) == 2


def test_reading_from_another_origin_is_allowed(lab):
    host, _ = lab
    response = httpx.get(f"http://{host}/api/health", headers={"Origin": f"http://{EVIL}"},
                         timeout=10)
    assert response.status_code == 200


# ---------------------------------------------------------------- no GET changes state


QUERY = urlencode({"preset": "figure-eight", "crank_radius_mm": "2.0", "crank_deg": "10",
                   "samples": "24", "editor": "guess", "seconds": "0.5"})


def state_of(rooms: RoomRegistry) -> dict:
    return {rid: (rooms.get(rid).snapshot.generation, rooms.get(rid).design)
            for rid in list(rooms._rooms)}


def test_no_get_changes_any_room():
    rooms = RoomRegistry(PROTOTYPE, max_rooms=8)
    app = create_app(rooms)
    room = rooms.create(PRESETS["quick-return"])
    values = {"room_id": room.id, "job_id": "nonexistent-job", "path": "style.css"}
    with TestClient(app, base_url="http://127.0.0.1") as client:
        before = state_of(rooms)
        api = client.get("/openapi.json").json()["paths"]
        paths = [p for p, methods in api.items() if "get" in methods]
        paths += [r.path for r in pages.build_router().routes if "GET" in r.methods]
        assert {"/", "/share", "/r/{room_id}/", "/viewer/", "/api/design",
                "/api/rooms/{room_id}", "/api/share-link"} <= set(paths)
        for path in paths + [f"/r/{new_room_id()}/", "/static/style.css"]:
            url = path.format(**values)
            for query in ("", QUERY, "preset=paper-prototype&hinge_angle_deg=5"):
                response = client.get(f"{url}?{query}", follow_redirects=False)
                assert response.status_code < 500, (url, response.text)
        assert state_of(rooms) == before


# ---------------------------------------------------------------- caps on viewer sockets


@pytest.fixture(scope="module")
def capped_face():
    server = bare_server()
    notice = server.viser.gui.add_markdown("", visible=False)
    yield server, notice
    server.stop()


@pytest.fixture
def capped(capped_face):
    """At most 2 sockets per room and 3 in all; yields (host, rooms)."""
    with bare_lab(*capped_face, max_viewers=3, max_viewers_per_room=2) as (host, rooms, _):
        yield host, rooms


def viewer_socket(host: str, room_id: str):
    ws = connect(f"ws://{host}/r/{room_id}", subprotocols=[SUBPROTOCOL], open_timeout=10)
    ws.recv(timeout=10)
    return ws


def turned_away(host: str, room_id: str) -> tuple[int, str, str]:
    """(close code, close reason, notification text) of a socket the proxy refuses."""
    notes = []
    with connect(f"ws://{host}/r/{room_id}", subprotocols=[SUBPROTOCOL],
                 open_timeout=10) as ws:
        try:
            while True:
                notes += [m["props"]["body"] for m in frame_messages(ws.recv(timeout=10))
                          if m["type"] == "NotificationShowMessage"]
        except ConnectionClosed as closed:
            return closed.rcvd.code, closed.rcvd.reason, " ".join(notes)
    raise AssertionError("not closed")


def test_a_room_holds_at_most_its_cap_and_says_so(capped):
    host, rooms = capped
    room_id = new_room_id()
    held = [viewer_socket(host, room_id) for _ in range(2)]
    try:
        code, reason, note = turned_away(host, room_id)
        assert code == 1013 and "room is full" in reason and "room is full" in note
        assert rooms.browsers(rooms.get(room_id)) == 2
        page = httpx.get(f"http://{host}/r/{room_id}/", timeout=10)
        assert page.status_code == 503 and "room is full" in page.text
    finally:
        for ws in held:
            ws.close()
    assert wait_for(lambda: rooms.browsers(rooms.get(room_id)) == 0)
    viewer_socket(host, room_id).close()          # room again once one has left


def test_the_lab_holds_at_most_its_cap_in_all(capped):
    host, rooms = capped
    held = [viewer_socket(host, new_room_id()) for _ in range(3)]
    try:
        count = len(rooms)
        code, reason, note = turned_away(host, new_room_id())
        assert code == 1013 and "limit of 3" in reason and "limit of 3" in note
        assert len(rooms) == count                # no room opened for a refused socket
    finally:
        for ws in held:
            ws.close()


def test_a_burst_of_sockets_never_passes_the_caps(capped):
    host, rooms = capped

    async def burst() -> list[int]:
        from websockets.asyncio.client import connect as async_connect

        async def one() -> int:
            try:
                async with async_connect(f"ws://{host}/r/{room_id}",
                                         subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
                    await ws.recv()
                    await asyncio.sleep(0.5)
                    return 0 if ws.close_code is None else ws.close_code
            except ConnectionClosed as closed:
                return closed.rcvd.code
        return await asyncio.gather(*(one() for _ in range(12)))

    room_id = new_room_id()
    codes = run_async(burst())
    assert codes.count(0) == 2 and codes.count(1013) == 10, codes
    time.sleep(0.1)


def test_new_sockets_are_admitted_at_a_bounded_rate():
    now = [0.0]
    book = SocketBook(rate=2.0, burst=3, clock=lambda: now[0])
    assert [book.admit() for _ in range(4)] == [True, True, True, False]
    now[0] += 0.5                                   # one token back
    assert book.admit() and not book.admit()
    now[0] += 100.0                                 # never more than the burst
    assert sum(book.admit() for _ in range(10)) == 3


def test_a_flood_of_sockets_is_refused_at_the_handshake_with_429(capped_face):
    with bare_lab(*capped_face) as (host, rooms, app):
        app.state.sockets = SocketBook(rate=0.001, burst=2)
        room_id = new_room_id()
        held = [viewer_socket(host, room_id) for _ in range(2)]
        try:
            with pytest.raises(InvalidStatus) as info:
                connect(f"ws://{host}/r/{room_id}", subprotocols=[SUBPROTOCOL],
                        open_timeout=10)
            assert info.value.response.status_code == 429
            assert b'"busy"' in info.value.response.body
            assert rooms.browsers(rooms.get(room_id)) == 2
        finally:
            for ws in held:
                ws.close()


@pytest.mark.parametrize("port_text", ["1", "65535", "8000x", "0"])
def test_an_allowed_name_on_another_port_is_400(lab, port_text):
    host, _ = lab
    if port_text == port_of(host):
        return
    response = httpx.get(f"http://{host}/api/share-link",
                         headers={"Host": f"localhost:{port_text}"}, timeout=10)
    assert_reason(response, 400, "host-not-allowed")
    assert httpx.get(f"http://{host}/api/share-link", headers={"Host": "localhost"},
                     timeout=10).status_code == 200       # no port: a proxy's default port


def test_two_host_or_origin_headers_are_refused(lab):
    host, _ = lab
    port = int(port_of(host))
    # Two Hosts: h11 answers 400 before the app sees the request; two Origins: the doors.
    for extra, status, body in ((b"Host: localhost\r\n", b"400", b""),
                                (b"Origin: http://a.example\r\nOrigin: http://b.example"
                                 b"\r\n", b"403", b"duplicate-header")):
        with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
            sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: " + host.encode() + b"\r\n"
                         + extra + b"Connection: close\r\n\r\n")
            answer = b"".join(iter(lambda: sock.recv(4096), b""))   # to the server's close
        assert answer.split(b" ")[1] == status and body in answer


def test_two_door_headers_are_403_not_500(internal):
    secret = guarded_viser.door_header()[guarded_viser.DOOR_HEADER]
    request = (b"GET / HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\n"
               b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
               b"Sec-WebSocket-Version: 13\r\n"
               + b"".join(f"{guarded_viser.DOOR_HEADER}: {secret}\r\n".encode()
                          for _ in range(2)) + b"\r\n")
    with socket.socket(socket.AF_UNIX) as sock:
        sock.settimeout(10)
        sock.connect(internal.address)
        sock.sendall(request)
        answer = sock.recv(4096)
    assert answer.startswith(b"HTTP/1.1 403"), answer[:80]
