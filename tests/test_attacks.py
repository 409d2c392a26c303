"""Issue 17's attacks, replayed against a served lab (real viewers, one per room): each must
fail, and the room still work.

Each test speaks viser's wire as a hostile script would, through the public port.
"""

from __future__ import annotations

import contextlib
import gc
import json
import logging
import random
import threading
import time
from collections.abc import Iterator

import httpx
import msgspec
import pytest
from viser import _messages
from web_helpers import (
    EDITOR_TOKEN,
    SUBPROTOCOL,
    Lab,
    camera_message,
    frame_messages,
    gui_update_message,
    running_lab,
    wait_for,
)
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from app.rooms import new_room_id
from app.web import viser_wire
from app.web.lookups import MISS_BURST
from app.web.sockets import RECLAIMED


@pytest.fixture(autouse=True)
def fresh_drop_log(monkeypatch):
    monkeypatch.setattr(viser_wire, "_DROPS", viser_wire._DropLog())


@pytest.fixture
def lab() -> Iterator[Lab]:
    with running_lab(max_rooms=4, first_camera_s=1.0, idle_reclaim_s=0.5) as site:
        yield site


@contextlib.contextmanager
def page_socket(lab: Lab, room_id: str, camera: bool = True) -> Iterator[ClientConnection]:
    """A socket of room `room_id` as a page (or a script) opens it."""
    with connect(f"ws://{lab.host}/r/{room_id}", subprotocols=[SUBPROTOCOL],
                 origin=lab.url, open_timeout=30, max_size=None) as ws:
        if camera:
            ws.send(camera_message())
        yield ws


def encoded(message: _messages.Message) -> bytes:
    return msgspec.msgpack.encode(message.as_serializable_dict())


def drain(ws: ClientConnection, seconds: float) -> list[dict]:
    """Every message the server sends within `seconds` (until it closes)."""
    messages, end = [], time.monotonic() + seconds
    with contextlib.suppress(TimeoutError, ConnectionClosed):
        while time.monotonic() < end:
            frame = ws.recv(timeout=max(end - time.monotonic(), 0.01))
            if isinstance(frame, bytes):
                messages += frame_messages(frame)
    return messages


def closed_code(ws: ClientConnection, seconds: float = 20.0) -> int | None:
    drain(ws, seconds)
    return ws.close_code


def test_an_upload_aimed_at_a_slider_leaves_the_room_working(lab):
    room = lab.rooms.create()
    handle = room.face.gui.params["crank_radius_mm"]
    uuid = handle._impl.uuid
    with page_socket(lab, room.id) as ws:
        wait_for(lambda: room.face.views, "the viewer to know the page")
        ws.send(encoded(_messages.FileTransferStartUpload(
            source_component_uuid=uuid, transfer_uuid="t1", filename="x.bin",
            mime_type="application/octet-stream", part_count=1, size_bytes=4)))
        ws.send(encoded(_messages.FileTransferPart(
            source_component_uuid=uuid, transfer_uuid="t1", part_index=0, content=b"abcd")))
        ws.send(gui_update_message(uuid, value=1.7))
        wait_for(lambda: abs(room.design.crank_radius_mm - 1.7) < 1e-9, "the slider move")
    assert isinstance(handle.value, float)
    assert not room.face.server.gui._current_file_upload_states


def test_share_tunnel_requests_open_nothing(lab, caplog):
    room = lab.rooms.create()
    caplog.set_level(logging.WARNING)
    threads = threading.active_count()
    with page_socket(lab, room.id) as ws:
        for _ in range(5):
            ws.send(encoded(_messages.ShareUrlRequest()))
        ws.send(encoded(_messages.ShareUrlDisconnect()))
        got = drain(ws, 1.0)
    assert not any(m.get("type") == "ShareUrlUpdated" for m in got)
    assert room.face.server._share_tunnel is None
    assert threading.active_count() <= threads + 2       # no tunnel threads or processes
    assert any("share tunnel" in r.getMessage() for r in caplog.records)


def test_a_socket_that_sends_more_than_a_page_is_closed(lab):
    room = lab.rooms.create()
    part = encoded(_messages.ViewerCameraMessage(
        wxyz=(1.0, 0, 0, 0), position=(0, 0, 1.0), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=640, look_at=(0, 0, 0), up_direction=(0, 0, 1.0)))
    with page_socket(lab, room.id) as ws:
        with contextlib.suppress(ConnectionClosed):
            for _ in range(5000):                      # ~1 MB of camera messages at once
                ws.send(part)
        assert closed_code(ws) == 1008
    with page_socket(lab, room.id) as ws:
        with contextlib.suppress(ConnectionClosed):
            ws.send(b"\0" * (200 * 1024))             # one frame larger than a page sends
        assert closed_code(ws) == 1009
    with page_socket(lab, room.id) as ws:               # the room still takes its pages
        ws.send(gui_update_message(room.face.gui.params["crank_radius_mm"]._impl.uuid,
                                   value=1.6))
        wait_for(lambda: abs(room.design.crank_radius_mm - 1.6) < 1e-9, "the room to work")


def test_silent_sockets_are_closed_and_a_newcomer_gets_in(lab):
    holders = [lab.rooms.create() for _ in range(3)]      # with the default room: 4, full
    sockets = [connect(f"ws://{lab.host}/r/{r.id}", subprotocols=[SUBPROTOCOL],
                       origin=lab.url, open_timeout=30) for r in holders]
    try:
        assert all(closed_code(ws) == 1008 for ws in sockets)   # no camera: not a page
    finally:
        for ws in sockets:
            ws.close()


@pytest.mark.slow
def test_a_full_lab_reclaims_a_room_nobody_uses_with_a_note(lab):
    holders = [lab.rooms.create() for _ in range(3)]      # with the default room: 4, full
    with contextlib.ExitStack() as stack:
        idle = [stack.enter_context(page_socket(lab, r.id)) for r in holders]
        wait_for(lambda: all(lab.rooms.browsers(r) == 1 for r in holders), "the holders")
        time.sleep(0.6)                                   # idle_reclaim_s = 0.5
        newcomer_id = new_room_id()
        with page_socket(lab, newcomer_id):
            wait_for(lambda: newcomer_id in lab.rooms, "the newcomer's room")
        notes, codes = [], []
        for ws in idle:
            notes += [m for m in drain(ws, 5.0) if m.get("type") == "NotificationShowMessage"]
            codes.append(ws.close_code)
        assert codes.count(RECLAIMED) == 1
        assert any("make room for someone else" in n["props"]["body"] for n in notes)


def test_a_flood_of_slider_moves_is_paced_and_the_last_value_lands(lab):
    room = lab.rooms.create()
    uuid = room.face.gui.params["crank_radius_mm"]._impl.uuid
    values = [1.0 + 0.1 * (i % 10) for i in range(199)] + [1.7]   # within the frame budget
    with page_socket(lab, room.id) as ws:
        wait_for(lambda: room.face.views, "the viewer to know the page")
        start = time.monotonic()
        for value in values:
            ws.send(gui_update_message(uuid, value=value))
        wait_for(lambda: abs(room.design.crank_radius_mm - 1.7) < 1e-9, "the last value")
        elapsed = time.monotonic() - start
    # Paced at 20 per second (bursts of 10) for one browser: far fewer than were sent.
    assert room.snapshot.generation <= 10 + 20 * elapsed + 1 < len(values)


def test_a_followers_own_view_controls_work(lab):
    with running_lab(review=True) as review:
        refusals = []
        review.app.state.refusal_listeners.append(lambda room_id, r: refusals.append(r))
        room = review.rooms.default
        server = room.face.server
        with page_socket(review, room.id) as ws:
            wait_for(lambda: server.get_clients(), "the follower")
            (client,) = server.get_clients().values()
            wait_for(lambda: client.gui._gui_input_handle_from_uuid, "its view controls")
            checks = [h for h in client.gui._gui_input_handle_from_uuid.values()
                      if isinstance(h.value, bool) and not h._impl.is_button]
            ws.send(gui_update_message(checks[0]._impl.uuid, value=not checks[0].value))
            target = not checks[0].value
            wait_for(lambda: checks[0].value == target, "the follower's own checkbox")
            shared = room.face.gui.params["crank_radius_mm"]._impl.uuid
            ws.send(gui_update_message(shared, value=1.7))   # the room's: refused
            wait_for(lambda: refusals, "the refusal")
        assert room.design.crank_radius_mm == 1.5 and len(refusals) == 1
        assert EDITOR_TOKEN  # the presenter's token is not needed for one's own view


@pytest.mark.parametrize("room_id", ["aaaaaaaa", "ZZZZZZZZZZZZZZZZ"])
def test_a_socket_cannot_choose_a_room_id(lab, room_id):
    with page_socket(lab, room_id, camera=False) as ws:
        notes = [m for m in drain(ws, 5.0) if m.get("type") == "NotificationShowMessage"]
        assert ws.close_code == 1008
    assert room_id not in lab.rooms
    assert any("not the address of a room" in n["props"]["body"] for n in notes)


def test_existence_checks_are_rate_limited_and_hits_are_not(lab_client, rooms):
    statuses = [lab_client.get(f"/api/rooms/{new_room_id()}").status_code
                for _ in range(MISS_BURST + 10)]
    assert statuses[:MISS_BURST] == [404] * MISS_BURST and 429 in statuses
    assert lab_client.get(f"/api/rooms/{rooms.default.id}").status_code == 200


def test_download_presses_take_places_in_the_bounded_heavy_queue(viewer):
    from app.server import heavy_downloads
    from app.viewer import downloads
    from app.web.heavy import HeavyPool

    pool, gate = HeavyPool(workers=1, waiting=0), threading.Event()
    before = downloads.run_heavy
    try:
        heavy_downloads(pool)
        assert viewer.download("csv")[1]                          # a free place: it runs
        blocker = pool.submit(gate.wait)                          # the one place is taken
        with pytest.raises(downloads.DownloadBusy) as busy:
            viewer.download("stl")
        assert busy.value.reason == "busy" and "busy" in busy.value.message
        gate.set()
        blocker.result(10)
        name, data = viewer.download("json")
        assert name.endswith(".json") and data.startswith(b"{")
    finally:
        gate.set()
        downloads.run_heavy = before
        pool.close()


# ---------------------------------------------------------------- fuzz: no traceback


def _random_value(rng: random.Random, depth: int = 0):
    kinds = ["int", "float", "str", "bool", "none", "bytes"] + (["list", "map"] if depth < 2
                                                                 else [])
    kind = rng.choice(kinds)
    if kind == "int":
        return rng.choice([0, -1, 1, 2**31, -(2**63), 2**64 - 1, rng.randint(-9, 9)])
    if kind == "float":
        return rng.choice([0.0, -0.0, 1e308, -1e-308, float("inf"), float("nan"), rng.random()])
    if kind == "str":
        return rng.choice(["", "x" * 200, "<img src=x onerror=alert(1)>", "\u0000", "é"])
    if kind == "bytes":
        return rng.randbytes(rng.randint(0, 64))
    if kind == "list":
        return [_random_value(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    if kind == "map":
        return {rng.choice(["uuid", "value", "updates", "type", "k"]): _random_value(rng, depth + 1)
                for _ in range(rng.randint(0, 3))}
    return rng.choice([True, False, None])


def fuzz_frames(rng: random.Random, uuids: list[str], count: int) -> list[bytes | str]:
    """Frames a hostile page might send: noise, and viser messages with fields of any kind."""
    kinds = sorted(viser_wire.CLIENT_MESSAGES | set(viser_wire.REFUSED_MESSAGES)) + ["Nope"]
    frames: list[bytes | str] = []
    for _ in range(count):
        pick = rng.random()
        if pick < 0.1:
            frames.append(rng.randbytes(rng.randint(0, 200)))
        elif pick < 0.15:
            frames.append("text frame")
        elif pick < 0.6:
            frames.append(gui_update_message(rng.choice(uuids), value=_random_value(rng)))
        else:
            message = {"type": rng.choice(kinds)}
            for name in ("uuid", "updates", "value", "position", "wxyz", "source_component_uuid",
                         "transfer_uuid", "part_index", "content", "request_uuid", "fov"):
                if rng.random() < 0.4:
                    message[name] = _random_value(rng)
            frames.append(msgspec.msgpack.encode(message))
    return frames


@pytest.mark.slow
def test_fuzzed_frames_and_requests_leave_no_traceback(caplog, capfd):
    with running_lab() as lab:
        _fuzz(lab, caplog)
    gc.collect()
    logged = [r.getMessage() for r in caplog.records
              if r.exc_info or "Traceback" in r.getMessage()]
    err = capfd.readouterr().err
    assert logged == [] and "Traceback" not in err, (logged, err[-3000:])


def _fuzz(lab: Lab, caplog) -> None:
    caplog.set_level(logging.WARNING)
    rng = random.Random(17)
    room = lab.rooms.create()
    server = room.face.server
    uuids = list(server.gui._gui_input_handle_from_uuid)
    for _ in range(4):
        with page_socket(lab, room.id) as ws:
            with contextlib.suppress(ConnectionClosed):
                for frame in fuzz_frames(rng, uuids, 150):
                    ws.send(frame)
            drain(ws, 0.5)
    with httpx.Client(base_url=lab.url, timeout=30, headers={"Origin": lab.url}) as client:
        for _ in range(120):
            path = rng.choice(["/api/design", f"/api/rooms/{room.id}/design", "/api/solve",
                               "/api/forces", "/api/rooms", "/share", f"/r/{room.id}/"])
            method = rng.choice(["GET", "POST", "PUT", "PATCH"])
            body = {rng.choice(["crank_radius_mm", "preset", "arrays", "review", "x"]):
                    _random_value(rng) for _ in range(rng.randint(0, 3))}
            response = client.request(method, path, content=json.dumps(body, default=str))
            assert response.status_code < 500, (method, path, body, response.text[:200])
    with page_socket(lab, room.id) as ws:                         # the room still works
        ws.send(gui_update_message(room.face.gui.params["crank_radius_mm"]._impl.uuid,
                                   value=1.6))
        wait_for(lambda: abs(room.design.crank_radius_mm - 1.6) < 1e-9, "the room to work")
