"""The public server: the viewer websocket proxy, and `python -m app` end to end."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import httpx
import pytest
import viser
from web_helpers import DEADLINE_S, SUBPROTOCOL, camera_message, decoded, serving, wait_for
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from app.server import bind_socket, public_url, run
from app.state import SharedDesign
from app.web import create_app


@pytest.fixture(scope="module")
def bare_viser():
    """A plain viser server (no FlapLab viewer) with one box in its scene."""
    import trimesh

    with contextlib.redirect_stdout(None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    server.scene.add_mesh_trimesh("/box", trimesh.creation.box((1.0, 1.0, 1.0)))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def proxied(bare_viser):
    with serving(create_app(SharedDesign(), bare_viser.get_port())) as host:
        yield host


def receive_some(ws, count: int = 1) -> list[bytes | str]:
    return [ws.recv(timeout=10) for _ in range(count)]


def test_proxy_echoes_the_viser_subprotocol_and_relays_the_scene(proxied):
    with connect(f"ws://{proxied}/viewer", subprotocols=[SUBPROTOCOL],
                 open_timeout=10) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        assert isinstance(receive_some(ws)[0], bytes)


@contextlib.contextmanager
def camera_sent(proxied, bare_viser):
    """A browser-like socket through the proxy that has sent one camera message."""
    with connect(f"ws://{proxied}/viewer", subprotocols=[SUBPROTOCOL],
                 open_timeout=10) as ws:
        receive_some(ws)
        ws.send(camera_message())
        assert wait_for(lambda: len(bare_viser.get_clients()) == 1)
        yield ws


def test_proxy_relays_browser_messages_to_viser(proxied, bare_viser):
    with camera_sent(proxied, bare_viser):
        camera = next(iter(bare_viser.get_clients().values())).camera
        assert tuple(camera.position) == pytest.approx((0.0, 0.0, 1.0))


def test_proxy_relays_later_scene_updates_to_the_browser(proxied, bare_viser):
    with camera_sent(proxied, bare_viser) as ws:
        bare_viser.scene.add_label("/proxy-marker", text="proxied-marker-7341")
        deadline = time.monotonic() + 10
        seen = b""
        while b"proxied-marker-7341" not in seen and time.monotonic() < deadline:
            seen += decoded(ws.recv(timeout=10))
        assert b"proxied-marker-7341" in seen


def test_disconnecting_the_browser_disconnects_viser(proxied, bare_viser):
    with connect(f"ws://{proxied}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
        receive_some(ws)
        ws.send(camera_message())
        assert wait_for(lambda: len(bare_viser.get_clients()) == 1)
    assert wait_for(lambda: not bare_viser.get_clients())


def test_cross_origin_socket_is_refused_at_the_handshake(proxied, bare_viser):
    with pytest.raises(InvalidStatus) as info:
        connect(f"ws://{proxied}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10,
                origin="http://evil.example")
    assert info.value.response.status_code == 403


def test_same_origin_socket_is_accepted(proxied):
    with connect(f"ws://{proxied}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10,
                 origin=f"http://{proxied}") as ws:
        assert receive_some(ws)


def test_viewer_down_closes_the_socket_with_1011():
    with serving(create_app(SharedDesign(), viewer_port=free_port())) as host, \
            pytest.raises(ConnectionClosed) as info, \
            connect(f"ws://{host}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
        ws.recv(timeout=10)
    assert info.value.rcvd.code == 1011


def test_proxied_page_and_api_share_the_one_port(proxied):
    page = httpx.get(f"http://{proxied}/viewer/", timeout=10)
    assert page.status_code == 200 and "<title>FlapLab</title>" in page.text
    assert httpx.get(f"http://{proxied}/api/health", timeout=10).json()["status"] == "ok"


def free_port() -> int:
    with contextlib.closing(socket.socket()) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


# ---------------------------------------------------------------- run()


def test_small_responses_do_not_wait_for_a_delayed_ack(proxied):
    """bind_socket's sockets get TCP_NODELAY from asyncio (a bare socket would add ~40 ms)."""
    with contextlib.closing(bind_socket("127.0.0.1", 0)) as sock:
        assert sock.proto == socket.IPPROTO_TCP
    with httpx.Client(base_url=f"http://{proxied}", timeout=10) as client:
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


def test_run_defaults_to_loopback():
    import inspect

    assert inspect.signature(run).parameters["host"].default == "127.0.0.1"


def test_busy_port_is_an_error_not_a_silent_move(capsys):
    with contextlib.closing(bind_socket("127.0.0.1", 0)) as taken:
        assert run(port=taken.getsockname()[1]) == 1
    assert "cannot listen" in capsys.readouterr().err


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(address hex, port) of every TCP socket process `pid` listens on (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        with contextlib.suppress(OSError):
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                local, state, inode = cols[1], cols[3], cols[9]
                if state == "0A" and inode in inodes:
                    address, port = local.split(":")
                    found.append((address, int(port, 16)))
    return found


def start_app(*options: str):
    """`python -m app --port 0 <options>` in a subprocess; yields (process, base URL)."""
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0", *options],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()   # blocks until the first line; the process flushes it
        match = re.search(r"open (http://\S+)/", line)
        assert match, line + proc.stderr.read()
        yield proc, match.group(1)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(DEADLINE_S)


@pytest.fixture
def running_app():
    yield from start_app()


@pytest.fixture
def running_review():
    yield from start_app("--review")


def test_python_m_app_serves_everything_on_loopback_and_stops_on_ctrl_c(running_app):
    proc, url = running_app
    assert url.startswith("http://127.0.0.1:")
    solved = json.load(urllib.request.urlopen(urllib.request.Request(
        f"{url}/api/solve", data=b'{"arrays": false}',
        headers={"content-type": "application/json"}), timeout=30))
    assert round(solved["summary"]["flap_pp_deg"], 3) == 17.945
    rejected = httpx.post(f"{url}/api/solve", json={"hinge_angle_deg": 5}, timeout=30)
    assert rejected.status_code == 422 and rejected.json()["reason"] == "output-rotates"
    addresses = listening_addresses(proc.pid)
    assert len(addresses) == 2, addresses          # the public port and the viewer's
    assert all(a == "0100007F" for a, _ in addresses), addresses
    ws = connect(url.replace("http", "ws") + "/viewer", subprotocols=[SUBPROTOCOL],
                 open_timeout=10)
    assert ws.recv(timeout=10)                    # a browser is connected during Ctrl-C
    proc.send_signal(signal.SIGINT)
    assert proc.wait(DEADLINE_S) == 0
    assert "FlapLab stopped." in proc.stdout.read()
    ws.close()


def test_python_m_app_review_prints_both_links_and_refuses_others(running_review):
    proc, url = running_review
    lines = [proc.stdout.readline() for _ in range(3)]
    editor = re.search(r"editor link.*?(http://\S+/viewer/\?editor=(\S+))", "".join(lines))
    viewer = re.search(r"viewer link.*?(http://\S+/viewer/)\s", "".join(lines))
    assert editor and viewer, lines
    token = editor.group(2)
    assert len(token) >= 32 and viewer.group(1) == f"{url}/viewer/"
    refused = httpx.put(f"{url}/api/design", json={"crank_radius_mm": 2.0}, timeout=30)
    assert refused.status_code == 403 and refused.json()["reason"] == "read-only"
    accepted = httpx.put(f"{url}/api/design", json={"crank_radius_mm": 2.0}, timeout=30,
                         headers={"Authorization": f"Bearer {token}"})
    assert accepted.status_code == 200 and accepted.json()["design"]["crank_radius_mm"] == 2.0
    with httpx.Client(timeout=30) as browser:
        login = browser.get(editor.group(1), follow_redirects=False)
        assert login.status_code == 303 and login.headers["location"] == "/viewer/"
        assert browser.get(f"{url}/api/session").json() == {"review": True, "editor": True}
    assert httpx.get(f"{url}/api/session", timeout=30).json() == {"review": True,
                                                                   "editor": False}
