"""`python -m app --workers 2` in a real browser: one launcher (two workers behind nginx) for
the module, pages opened through the one public port as a class would.

Rooms land on both workers; an invite joins the same room on the same worker; a share link
opens a copy; a review room's follower is read-only; a worker killed while its pages are open
loses its room (its page says so) while the other worker's room keeps its design and its
animation; and nothing but the proxy's port takes connections from outside.
"""

from __future__ import annotations

import contextlib
import os
import queue
import re
import shutil
import signal
import socket
import stat
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
from browser_helpers import link_field, room_id_of
from web_helpers import listening_addresses, listening_unix_paths, wait_for

from app.kinematics import PRESETS
from app.workers import process_tree

pytestmark = pytest.mark.browser
ROOT = Path(__file__).resolve().parents[2]
START_S = 180.0
PAGE_WAIT_MS = 180_000  # a page on a loaded 2-core machine, software WebGL, two workers
RADIUS = "crank radius (mm)"
INVITE, SHARE = "Invite to this room", "Share this design (a copy)"


@dataclass
class Launch:
    url: str            # no trailing slash
    proc: subprocess.Popen

    @property
    def port(self) -> int:
        return int(self.url.rpartition(":")[2])

    def api(self, path: str, method: str = "GET", **kwargs) -> httpx.Response:
        return httpx.request(method, self.url + path, timeout=30, **kwargs)

    def design(self, room_id: str) -> dict:
        response = self.api(f"/api/rooms/{room_id}/design")
        assert response.status_code == 200, response.text
        return response.json()["design"]


@contextlib.contextmanager
def launched(*args: str) -> Iterator[Launch]:
    """`python -m app <args>` in a subprocess, once it prints its URL; stopped with SIGTERM."""
    if shutil.which("nginx") is None and not os.path.exists("/usr/sbin/nginx"):
        pytest.fail("nginx not found: install it (apt-get install nginx)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "app", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    try:
        url = None
        while url is None:
            line = lines.get(timeout=START_S)
            found = re.search(r"open (http://\S+?)/? ", line)
            url = found and found.group(1)
        yield Launch(url, proc)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(30)


def worker_pid(launch: Launch, index: int) -> int:
    for pid in process_tree(launch.proc.pid):
        with contextlib.suppress(OSError):
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            if b"app.workers" in argv and argv[argv.index(b"--index") + 1] == str(index).encode():
                return pid
    raise AssertionError(f"no worker {index}")


@pytest.fixture(scope="module")
def lab() -> Iterator[Launch]:
    with launched("--workers", "2", "--port", "0") as launch:
        yield launch


def open_room(new_context, url: str, frames: list | None = None):
    """A page of its own (a new person) at `url`, once its sliders are there."""
    page = new_context().new_page()
    page.set_default_timeout(60_000)          # a loaded machine: every step may be slow
    if frames is not None:
        page.on("websocket", lambda ws: ws.on("framereceived", lambda _: frames.append(1)))
    page.goto(url, wait_until="domcontentloaded")
    page.wait_for_selector('[role="slider"]', state="attached", timeout=PAGE_WAIT_MS)
    page.get_by_text(RADIUS, exact=True).first.wait_for(timeout=PAGE_WAIT_MS)
    return page


def radius_slider(page):
    label = page.get_by_text(RADIUS, exact=True).first
    return label.locator("xpath=ancestor::div[.//*[@role='slider']][1]//*[@role='slider']").first


def radius_shown(page) -> float:
    return float(radius_slider(page).get_attribute("aria-valuenow"))


def nudge(page, key: str = "ArrowRight") -> float:
    """Press `key` on the crank radius slider; the value the page then shows."""
    before = radius_shown(page)
    radius_slider(page).focus()
    page.keyboard.press(key)
    return wait_for(lambda: radius_shown(page) != before and radius_shown(page),
                    "the slider to move")


def test_rooms_land_on_both_workers_and_an_invite_joins_the_same_room(lab, new_context):
    first = open_room(new_context, lab.url + "/")
    second = open_room(new_context, lab.url + "/")
    ids = room_id_of(first), room_id_of(second)
    assert {i[:3] for i in ids} == {"w0-", "w1-"}, ids
    invite = link_field(first, INVITE)
    assert invite == f"{lab.url}/r/{ids[0]}/"
    guest = open_room(new_context, invite)
    assert room_id_of(guest) == ids[0]
    value = nudge(guest)
    wait_for(lambda: abs(lab.design(ids[0])["crank_radius_mm"] - value) < 1e-9,
             "the guest's change to reach the room on its worker")
    wait_for(lambda: radius_shown(first) == value, "the host's slider to follow the guest")
    assert lab.design(ids[1])["crank_radius_mm"] == PRESETS["paper-prototype"].crank_radius_mm


def test_a_share_link_opens_a_copy(lab, new_context):
    made = lab.api("/api/rooms", "POST", json={"preset": "figure-eight", "wing_span_mm": 50.0})
    assert made.status_code == 201, made.text
    owner = open_room(new_context, made.json()["invite_url"])
    link = link_field(owner, SHARE)
    assert link.startswith(lab.url + "/share?") and "wing_span_mm=50.0" in link
    reader = open_room(new_context, link)
    copy = room_id_of(reader)
    assert copy != made.json()["id"]
    assert lab.design(copy) == made.json()["design"]


def test_a_review_rooms_follower_is_read_only(lab, new_context):
    made = lab.api("/api/rooms", "POST", json={"review": True})
    assert made.status_code == 201, made.text
    room = made.json()
    follower = open_room(new_context, room["invite_url"])
    follower.get_by_text("View only", exact=False).first.wait_for(timeout=PAGE_WAIT_MS)
    radius_slider(follower).focus()
    follower.keyboard.press("ArrowRight")
    follower.wait_for_timeout(1500)
    assert lab.design(room["id"]) == room["design"]
    editor = open_room(new_context, room["editor_url"])
    value = nudge(editor)
    wait_for(lambda: lab.design(room["id"])["crank_radius_mm"] == value, "the editor's change")
    wait_for(lambda: radius_shown(follower) == value, "the follower to follow the editor")


def test_only_the_proxys_port_takes_connections(lab):
    pids = process_tree(lab.proc.pid)
    assert {port for pid in pids for _, port in listening_addresses(pid)} == {lab.port}
    paths = {path for pid in pids for path in listening_unix_paths(pid)}
    assert paths, "the workers listen on Unix sockets"
    for path in paths:
        assert stat.S_IMODE(os.stat(os.path.dirname(path)).st_mode) == 0o700, path
    worker = next(p for p in paths if re.search(r"/w\d\.sock$", p))
    with socket.socket(socket.AF_UNIX) as s:   # the launcher's user, without the secret
        s.connect(worker)
        s.sendall(b"GET /api/health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        answer = b"".join(iter(lambda: s.recv(4096), b"")).decode()
    assert answer.startswith("HTTP/1.1 403") and "proxy-only" in answer


def test_a_killed_worker_loses_its_rooms_only(lab, new_context):
    pages, frames = {}, {}
    while len(pages) < 2:              # a page in a room of each worker
        got: list = []
        page = open_room(new_context, lab.url + "/", got)
        pages.setdefault(room_id_of(page)[:3], page)
        frames.setdefault(room_id_of(page)[:3], got)
    lost, kept = pages["w1-"], pages["w0-"]
    lost_id, kept_id = room_id_of(lost), room_id_of(kept)
    kept_value, lost_value = nudge(kept), nudge(lost, "ArrowLeft")
    wait_for(lambda: lab.design(kept_id)["crank_radius_mm"] == kept_value, "the kept change")
    wait_for(lambda: lab.design(lost_id)["crank_radius_mm"] == lost_value, "the lost change")
    lost.wait_for_timeout(1500)        # the worker journals designs every 0.5 s
    os.kill(worker_pid(lab, 1), signal.SIGKILL)
    lost.get_by_text("This room was lost").first.wait_for(timeout=120_000)
    assert lab.design(kept_id)["crank_radius_mm"] == kept_value == radius_shown(kept)
    count = len(frames["w0-"])
    kept.wait_for_timeout(1500)
    assert len(frames["w0-"]) > count, "the kept room's animation goes on"

    lost.reload()
    lost.get_by_text("Open a new room with this design").first.click()
    lost.wait_for_selector('[role="slider"]', state="attached", timeout=PAGE_WAIT_MS)
    copy = room_id_of(lost)
    assert copy != lost_id and lab.design(copy)["crank_radius_mm"] == lost_value
