"""Workers mode without a running lab: nginx's generated config (checked by `nginx -t`, the
proxy's own test, and its routing table read as nginx reads it), the sample in deploy/, the
limits spread over the workers, the worker's door (the proxy's secret, lost rooms, the
journal), and the launcher's refusals (no nginx: exit 2; a taken port). The lab itself
through nginx: tests/browser/test_workers_browser.py.
"""

from __future__ import annotations

import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi import FastAPI, Request
from fastapi.testclient import TestClient
from hypothesis import given
from hypothesis import strategies as st
from web_helpers import frame_messages

from app import cli, workers
from app.kinematics import PRESETS
from app.rooms import Room, RoomRegistry
from app.web.proxy_door import Journal, ProxyDoor
from app.workers import ProxyConfig, nginx_config, share

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "deploy" / "nginx-flaplab.conf"
#: The command that made deploy/nginx-flaplab.conf (also in docs/deploying.md).
SAMPLE_COMMAND = ("python -m app.workers config --listen 443 "
                  "--secret REPLACE-WITH-THE-CONTENT-OF-/etc/flaplab/proxy-secret "
                  "--tls /etc/ssl/certs/flaplab.pem /etc/ssl/private/flaplab.key "
                  "--server-name lab.example.org 10.0.0.11:8001 10.0.0.12:8001")
SECRET = "s3cret-Of-This-Launch_0123456789"


def nginx() -> str:
    found = workers.find_nginx()
    if found is None:
        pytest.fail("nginx not found: install it (apt-get install nginx), as .ci/run does")
    return found


def nginx_test(conf: Path, prefix: Path) -> subprocess.CompletedProcess:
    return subprocess.run([nginx(), "-t", "-c", str(conf), "-p", str(prefix), "-e", "stderr"],
                          capture_output=True, text=True, timeout=60)


def private_config(directory: Path, n: int = 2, **options) -> str:
    return nginx_config(ProxyConfig(
        "127.0.0.1:18399", tuple(f"unix:{directory}/w{k}.sock" for k in range(n)), SECRET,
        str(directory), user=workers._nginx_user(), **options))


def test_the_launchers_config_passes_nginxs_own_test(tmp_path: Path):
    conf = tmp_path / "nginx.conf"
    conf.write_text(private_config(tmp_path, 3))
    result = nginx_test(conf, tmp_path)
    assert result.returncode == 0, result.stderr
    assert "test is successful" in result.stderr


def test_the_deploy_sample_is_the_generators_and_passes_nginxs_test(tmp_path: Path):
    made = subprocess.run([sys.executable, *shlex.split(SAMPLE_COMMAND)[1:]], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    assert made.stdout == SAMPLE.read_text()
    assert SAMPLE_COMMAND in (ROOT / "docs" / "deploying.md").read_text()
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                    "-subj", "/CN=lab.example.org", "-keyout", str(key), "-out", str(cert)],
                   check=True, capture_output=True, timeout=60)
    sample = SAMPLE.read_text().replace("/etc/ssl/certs/flaplab.pem", str(cert)) \
        .replace("/etc/ssl/private/flaplab.key", str(key)).replace("listen 443", "listen 18398")
    (tmp_path / "flaplab.conf").write_text(sample)
    conf = tmp_path / "nginx.conf"
    temp = workers._temp_paths(str(tmp_path))
    conf.write_text(f"pid {tmp_path}/nginx.pid;\nerror_log stderr;\nevents {{}}\nhttp {{\n"
                    f"{temp}    include {tmp_path}/flaplab.conf;\n}}\n")
    result = nginx_test(conf, tmp_path)
    assert result.returncode == 0, result.stderr


def routing_table(config: str) -> list[tuple[re.Pattern | None, str]]:
    """The `$flaplab_upstream` map, in order (None: the default)."""
    body = config.split('map "$request_method $uri" $flaplab_upstream {', 1)[1].split("}", 1)[0]
    rows = []
    for line in body.strip().splitlines():
        key, value = line.strip().rsplit(None, 1)
        value = value.rstrip(";")
        rows.append((None if key == "default" else re.compile(key[1:].replace("\\ ", " ")),
                     value))
    return rows


def route(table, method: str, path: str) -> str:
    """Which upstream nginx picks: the first regex that matches, else the default."""
    subject = f"{method} {path}"
    default = next(v for k, v in table if k is None)
    return next((v for k, v in table if k is not None and k.search(subject)), default)


ROUTES = [("GET", "/r/w1-abcdEFGH1234ijkl/", "flaplab_w1"),
          ("GET", "/r/w0-abcdEFGH1234ijkl", "flaplab_w0"),          # the room's websocket
          ("GET", "/api/rooms/w1-abcdEFGH1234ijkl/design", "flaplab_w1"),
          ("PUT", "/api/rooms/w0-abcdEFGH1234ijkl/design", "flaplab_w0"),
          ("GET", "/r/abcdEFGH1234ijklmn/", "flaplab_hashed"),   # an id without a worker
          ("GET", "/", "flaplab_entrance"),
          ("POST", "/share", "flaplab_entrance"),
          ("POST", "/api/rooms", "flaplab_entrance"),
          ("GET", "/share", "flaplab_any"),
          ("POST", "/api/solve", "flaplab_any"),
          ("POST", "/api/sweep", "flaplab_any"),
          ("POST", "/api/sweeps", "flaplab_w0"),            # a job: asked for again later
          ("GET", "/api/sweeps/123", "flaplab_w0"),
          ("PUT", "/api/design", "flaplab_w0"),             # the default room
          ("GET", "/api/export/cycle.csv", "flaplab_w0"),   # of the default room's design
          ("GET", "/viewer", "flaplab_w0"),
          ("GET", "/static/style.css", "flaplab_any"),
          ("GET", "/docs", "flaplab_any")]


@pytest.mark.parametrize(("method", "path", "upstream"), ROUTES)
def test_the_routing_table(tmp_path: Path, method: str, path: str, upstream: str):
    assert route(routing_table(private_config(tmp_path)), method, path) == upstream


def test_review_mode_sends_everything_but_rooms_to_worker_0(tmp_path: Path):
    table = routing_table(private_config(tmp_path, review=True))
    for method, path, upstream in ROUTES:
        expected = upstream if upstream in ("flaplab_w1", "flaplab_hashed") else "flaplab_w0"
        assert route(table, method, path) == expected, path


def test_a_secret_that_would_break_the_config_is_refused(tmp_path: Path):
    with pytest.raises(ValueError, match="URL-safe"):
        nginx_config(ProxyConfig("127.0.0.1:1", ("unix:/x",), 'a"; evil', str(tmp_path)))


@given(st.integers(1, 500), st.integers(1, 16))
def test_limits_are_spread_over_the_workers(total: int, n: int):
    parts = [share(total, n, k) for k in range(n)]
    assert min(parts) >= 1 and max(parts) - min(parts) <= 1
    assert sum(parts) == max(total, n)


def test_without_nginx_it_says_how_to_install_it_and_exits_2(monkeypatch, capsys):
    monkeypatch.setattr(workers, "find_nginx", lambda: None)
    assert cli.main(["--workers", "2", "--port", "0"]) == 2
    assert "apt-get install nginx" in capsys.readouterr().err


def test_a_taken_port_is_said_so(capsys):
    nginx()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert cli.main(["--workers", "2", "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{port}" in err and "in use" in err


def test_one_process_stays_the_default():
    assert cli._parser().parse_args([]).workers is None
    assert cli._parser().parse_args(["serve", "--workers", "3"]).workers == 3


# ---------------------------------------------------------------- the worker's door


def door_client(tmp_path: Path, restarted: bool = False, lost: dict | None = None):
    for room_id, query in (lost or {}).items():
        (tmp_path / room_id).write_text(query)
    journal = Journal(tmp_path, restarted)
    rooms = RoomRegistry(PRESETS["paper-prototype"], id_prefix="w0-")
    inner = FastAPI()

    @inner.get("/echo")
    def echo(request: Request) -> dict:
        return {"headers": dict(request.headers), "scheme": request.url.scheme}

    return TestClient(ProxyDoor(inner, SECRET, journal, rooms)), journal, rooms


def test_the_door_takes_only_the_proxys_requests(tmp_path: Path):
    client, journal, _ = door_client(tmp_path)
    try:
        for headers in ({}, {"X-FlapLab-Proxy": "wrong"}, {"X-FlapLab-Proxy": SECRET + "x"}):
            refused = client.get("/echo", headers=headers)
            assert refused.status_code == 403 and refused.json()["reason"] == "proxy-only"
        passed = client.get("/echo", headers={"X-FlapLab-Proxy": SECRET,
                                              "X-Forwarded-Proto": "https"})
        assert passed.status_code == 200
        assert "x-flaplab-proxy" not in passed.json()["headers"]   # not passed on
        assert passed.json()["scheme"] == "https"                  # TLS ended at the proxy
    finally:
        journal.close()


def test_lost_rooms_say_so_and_offer_their_design(tmp_path: Path):
    lost = {"w0-LostRoom0123456": "preset=figure-eight&crank_radius_mm=2.0"}
    client, journal, _ = door_client(tmp_path, restarted=True, lost=lost)
    secret = {"X-FlapLab-Proxy": SECRET}
    try:
        page = client.get("/r/w0-LostRoom0123456/", headers=secret)
        assert page.status_code == 410 and "This room was lost" in page.text
        assert 'href="/share?preset=figure-eight&amp;crank_radius_mm=2.0"' in page.text
        api = client.get("/api/rooms/w0-LostRoom0123456/design", headers=secret)
        assert api.status_code == 410 and api.json()["reason"] == "room-lost"
        assert api.json()["share_path"] == "/share?preset=figure-eight&crank_radius_mm=2.0"
        with client.websocket_connect("/r/w0-LostRoom0123456", headers=secret,
                                      subprotocols=["viser-v1.1.1"]) as ws:
            note = frame_messages(ws.receive_bytes())[0]
            assert note["type"] == "NotificationShowMessage"
            assert note["props"]["title"] == "This room was lost"
        assert client.get("/r/w0-OtherRoom0123456/", headers=secret).status_code == 404
    finally:
        journal.close()


def test_a_fresh_start_forgets_the_journal(tmp_path: Path):
    _, journal, _ = door_client(tmp_path, restarted=False, lost={"w0-Old0123456789ab": "x"})
    journal.close()
    assert journal.lost == {} and list(tmp_path.iterdir()) == []


def test_the_journal_keeps_each_rooms_design_until_it_closes(tmp_path: Path):
    journal = Journal(tmp_path, restarted=False)
    stopped = []

    class Face:
        address = "unused"

        def stop(self) -> None:
            stopped.append(True)

    try:
        room = Room(PRESETS["paper-prototype"], room_id="w0-Journal01234567")
        room.face = journal.faces(lambda r: Face())(room)
        assert room.face.address == "unused"
        room.propose(crank_radius_mm=2.0)
        path = tmp_path / room.id
        deadline = time.monotonic() + 10
        while not (path.exists() and "crank_radius_mm=2.0" in path.read_text()):
            assert time.monotonic() < deadline, "the journal was not written"
            time.sleep(0.05)
        room.face.stop()
        assert stopped == [True] and not path.exists()
    finally:
        journal.close()


def test_nginx_is_found_where_debian_puts_it():
    found = workers.find_nginx()
    assert found is not None and Path(found).name == "nginx" and shutil.which(found)
