"""The public server: the viewer websocket proxy (one room per socket path), and
`python -m app` end to end."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import socket
import time
import urllib.request

import httpx
import pytest
import trimesh
from web_helpers import (
    DEADLINE_S,
    SUBPROTOCOL,
    BareFace,
    bare_lab,
    bare_server,
    camera_message,
    decoded,
    frame_messages,
    listening_addresses,
    listening_unix_paths,
    serving,
    start_app,
    wait_for,
)
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app.kinematics import PRESETS
from app.rooms import RoomRegistry, new_room_id
from app.server import bind_socket, lab_url, public_url, run
from app.web import create_app

PROTOTYPE = PRESETS["paper-prototype"]


@pytest.fixture(scope="module")
def bare():
    """A bare guarded viser server (no FlapLab viewer) with one box and a hidden notice."""
    internal = bare_server()
    internal.viser.scene.add_mesh_trimesh("/box", trimesh.creation.box((1.0, 1.0, 1.0)))
    notice = internal.viser.gui.add_markdown("", visible=False)
    yield internal, notice
    internal.stop()


@pytest.fixture
def proxied(bare):
    """The app, every room's face the bare server; yields (host, rooms)."""
    internal, notice = bare
    with bare_lab(internal, notice) as (host, rooms, _):
        yield host, rooms
    assert wait_for(lambda: not internal.viser.get_clients())


def room_socket(host: str, room_id: str | None = None, **options):
    return connect(f"ws://{host}/r/{room_id or new_room_id()}", subprotocols=[SUBPROTOCOL],
                   open_timeout=10, **options)


def receive_some(ws, count: int = 1) -> list[bytes | str]:
    return [ws.recv(timeout=10) for _ in range(count)]


def test_proxy_echoes_the_viser_subprotocol_and_relays_the_scene(proxied):
    host, _ = proxied
    with room_socket(host) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        assert isinstance(receive_some(ws)[0], bytes)


def test_the_first_socket_opens_its_room_and_leaving_empties_it(proxied):
    host, rooms = proxied
    room_id = new_room_id()
    assert room_id not in rooms
    with room_socket(host, room_id) as ws, room_socket(host, room_id) as ws2:
        receive_some(ws), receive_some(ws2)
        room = rooms.get(room_id)
        assert room is not None and room.design == PROTOTYPE
        assert rooms.browsers(room) == 2 and len(rooms) == 2     # and the default room
    assert wait_for(lambda: rooms.browsers(room) == 0)
    assert room_id in rooms                                    # until it has been idle


@contextlib.contextmanager
def camera_sent(host, internal):
    """A browser-like socket through the proxy that has sent one camera message."""
    with room_socket(host) as ws:
        receive_some(ws)
        ws.send(camera_message())
        assert wait_for(lambda: len(internal.viser.get_clients()) == 1)
        yield ws


def test_proxy_relays_browser_messages_to_viser(proxied, bare):
    internal, _ = bare
    with camera_sent(proxied[0], internal):
        camera = next(iter(internal.viser.get_clients().values())).camera
        assert tuple(camera.position) == pytest.approx((0.0, 0.0, 1.0))


def test_proxy_relays_later_scene_updates_to_the_browser(proxied, bare):
    internal, _ = bare
    with camera_sent(proxied[0], internal) as ws:
        internal.viser.scene.add_label("/proxy-marker", text="proxied-marker-7341")
        deadline = time.monotonic() + 10
        seen = b""
        while b"proxied-marker-7341" not in seen and time.monotonic() < deadline:
            seen += decoded(ws.recv(timeout=10))
        assert b"proxied-marker-7341" in seen


def test_disconnecting_the_browser_disconnects_viser(proxied, bare):
    internal, _ = bare
    with room_socket(proxied[0]) as ws:
        receive_some(ws)
        ws.send(camera_message())
        assert wait_for(lambda: len(internal.viser.get_clients()) == 1)
    assert wait_for(lambda: not internal.viser.get_clients())


def test_cross_origin_socket_is_refused_at_the_handshake(proxied):
    host, rooms = proxied
    count = len(rooms)
    with pytest.raises(InvalidStatus) as info:
        room_socket(host, origin="http://evil.example")
    assert info.value.response.status_code == 403
    assert b"cross-origin" in info.value.response.body and len(rooms) == count


def test_same_origin_socket_is_accepted(proxied):
    host, _ = proxied
    with room_socket(host, origin=f"http://{host}") as ws:
        assert receive_some(ws)


def test_an_invalid_room_id_is_closed_without_opening_anything(proxied):
    host, rooms = proxied
    count = len(rooms)
    with pytest.raises(ConnectionClosed) as info, room_socket(host, "bad.id") as ws:
        while True:
            ws.recv(timeout=10)
    assert info.value.rcvd.code == 1008 and len(rooms) == count


def test_the_old_viewer_socket_joins_the_default_room(proxied):
    host, rooms = proxied
    with connect(f"ws://{host}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
        receive_some(ws)
        assert wait_for(lambda: rooms.browsers(rooms.default) == 1)


def test_a_closed_room_comes_back_new_and_says_so(proxied):
    host, rooms = proxied
    room_id = new_room_id()
    with room_socket(host, room_id) as ws:
        receive_some(ws)
    old = rooms.get(room_id)
    old.propose(crank_radius_mm=2.0)
    assert wait_for(lambda: rooms.browsers(old) == 0) and rooms.close(room_id)
    with room_socket(host, room_id) as ws:
        notes = []
        deadline = time.monotonic() + 10
        while not notes and time.monotonic() < deadline:
            notes = [m for m in frame_messages(ws.recv(timeout=10))
                     if m["type"] == "NotificationShowMessage"]
        assert "had closed" in notes[0]["props"]["body"]
        assert rooms.get(room_id) is not old and rooms.get(room_id).design == PROTOTYPE


def test_viewer_down_closes_the_socket_with_1011():
    class Gone(BareFace):
        def __init__(self):
            self.address, self.notice_id = "/nonexistent/viser.sock", "n"

    rooms = RoomRegistry(PROTOTYPE, lambda room: Gone())
    with serving(create_app(rooms)) as host, pytest.raises(ConnectionClosed) as info, \
            room_socket(host) as ws:
        while True:
            ws.recv(timeout=10)
    assert info.value.rcvd.code == 1011 and "not available" in info.value.rcvd.reason


def test_proxied_page_and_api_share_the_one_port(proxied):
    host, _ = proxied
    page = httpx.get(f"http://{host}/r/{new_room_id()}/", timeout=10)
    assert page.status_code == 200 and "<title>FlapLab</title>" in page.text
    assert httpx.get(f"http://{host}/api/health", timeout=10).json()["status"] == "ok"


# ---------------------------------------------------------------- run()


def test_small_responses_do_not_wait_for_a_delayed_ack(proxied):
    """bind_socket's sockets get TCP_NODELAY from asyncio (a bare socket would add ~40 ms)."""
    with contextlib.closing(bind_socket("127.0.0.1", 0)) as sock:
        assert sock.proto == socket.IPPROTO_TCP
    with httpx.Client(base_url=f"http://{proxied[0]}", timeout=10) as client:
        times = []
        for _ in range(9):
            start = time.perf_counter()
            client.get("/api/health")
            times.append(time.perf_counter() - start)
    assert sorted(times)[4] < 0.025, times


def test_public_url():
    assert public_url("127.0.0.1", 8000) == "http://127.0.0.1:8000/"
    assert public_url("0.0.0.0", 80) == "http://localhost:80/"
    assert public_url("::1", 8000) == "http://[::1]:8000/"
    assert public_url("[fe80::1]", 8000) == "http://[fe80::1]:8000/"


def test_on_a_wildcard_address_the_first_allowed_name_is_the_labs_address():
    assert lab_url("0.0.0.0", 8000, ["lab.example", "10.1.2.3"]) == "http://lab.example:8000/"
    assert lab_url("0.0.0.0", 8000, []) == "http://localhost:8000/"
    assert lab_url("127.0.0.1", 8000, ["lab.example"]) == "http://127.0.0.1:8000/"


def test_run_defaults_to_loopback_and_32_rooms():
    import inspect

    parameters = inspect.signature(run).parameters
    assert parameters["host"].default == "127.0.0.1"
    assert parameters["max_rooms"].default == 32 and parameters["idle_minutes"].default == 15


def test_busy_port_is_an_error_not_a_silent_move(capsys):
    with contextlib.closing(bind_socket("127.0.0.1", 0)) as taken:
        assert run(port=taken.getsockname()[1]) == 1
    assert "cannot listen" in capsys.readouterr().err


@pytest.fixture
def running_app():
    yield from start_app()


@pytest.fixture
def running_review():
    yield from start_app("--review")


def test_python_m_app_serves_everything_on_one_loopback_port_and_stops_on_ctrl_c(
        running_app):
    proc, url = running_app
    assert url.startswith("http://127.0.0.1:")
    solved = json.load(urllib.request.urlopen(urllib.request.Request(
        f"{url}/api/solve", data=b'{"arrays": false}',
        headers={"content-type": "application/json"}), timeout=30))
    assert round(solved["summary"]["flap_pp_deg"], 3) == 17.945
    rejected = httpx.post(f"{url}/api/solve", json={"hinge_angle_deg": 5}, timeout=30)
    assert rejected.status_code == 422 and rejected.json()["reason"] == "output-rotates"
    entrance = httpx.get(url + "/", timeout=30)
    room_path = entrance.headers["location"]
    assert entrance.status_code == 303 and re.fullmatch(r"/r/[\w-]{24}/", room_path)
    ws = connect(url.replace("http", "ws") + room_path.rstrip("/"),
                 subprotocols=[SUBPROTOCOL], open_timeout=30)
    assert ws.recv(timeout=30)                    # a browser is connected during Ctrl-C
    port = int(url.rsplit(":", 1)[1])
    assert listening_addresses(proc.pid) == [("0100007F", port)]   # one TCP port: public
    proc.send_signal(signal.SIGINT)
    assert proc.wait(DEADLINE_S) == 0
    assert "FlapLab stopped." in proc.stdout.read()
    ws.close()


def test_python_m_app_review_prints_both_links_and_refuses_others(running_review):
    proc, url = running_review
    lines = "".join(proc.stdout.readline() for _ in range(3))
    editor = re.search(r"editor link.*?(http://\S+/r/([\w-]+)/\?editor=(\S+))", lines)
    viewer = re.search(r"viewer link.*?(http://\S+/r/[\w-]+/)\s", lines)
    assert editor and viewer, lines
    room_id, token = editor.group(2), editor.group(3)
    assert len(token) >= 32 and viewer.group(1) == f"{url}/r/{room_id}/"
    assert httpx.get(url + "/", timeout=30).headers["location"] == f"/r/{room_id}/"
    refused = httpx.put(f"{url}/api/design", json={"crank_radius_mm": 2.0}, timeout=30)
    assert refused.status_code == 403 and refused.json()["reason"] == "read-only"
    accepted = httpx.put(f"{url}/api/design", json={"crank_radius_mm": 2.0}, timeout=30,
                         headers={"Authorization": f"Bearer {token}"})
    assert accepted.status_code == 200 and accepted.json()["design"]["crank_radius_mm"] == 2.0
    assert accepted.json()["room"] == room_id
    with httpx.Client(timeout=30) as browser:
        login = browser.get(editor.group(1), follow_redirects=False)
        assert login.status_code == 303 and login.headers["location"] == f"/r/{room_id}/"
        (cookie,) = browser.cookies.jar
        assert cookie.path == f"/r/{room_id}"          # the room's page and socket only
        assert browser.get(f"{url}/api/session", headers={
            "Authorization": f"Bearer {token}"}).json() == {"review": True, "editor": True}
    assert httpx.get(f"{url}/api/session", timeout=30).json() == {"review": True,
                                                                   "editor": False}


def test_sigterm_stops_as_cleanly_as_ctrl_c(running_app):
    proc, url = running_app
    entrance = httpx.get(url + "/", timeout=30).headers["location"]
    ws = connect(url.replace("http", "ws") + entrance.rstrip("/"),
                 subprotocols=[SUBPROTOCOL], open_timeout=30)
    assert ws.recv(timeout=30)
    (socket_dir,) = {os.path.dirname(p) for p in listening_unix_paths(proc.pid)}
    assert os.path.isdir(socket_dir)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(DEADLINE_S) == 0                 # not 143: cleanup ran
    assert "FlapLab stopped." in proc.stdout.read()
    assert not os.path.exists(socket_dir)
    ws.close()
