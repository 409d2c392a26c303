"""Review mode, enforced on the server: HTTP routes refuse non-editors with 403 read-only, and
the viewer websocket proxy drops a read-only browser's GUI messages (and re-syncs its widget)
while an editor's pass. The proxy is tested against a bare viser server with one slider."""

from __future__ import annotations

import contextlib
import time

import msgspec
import pytest
import viser
from fastapi.testclient import TestClient
from viser import _messages
from web_helpers import (
    SUBPROTOCOL,
    camera_message,
    decoded,
    frame_messages,
    gui_update_message,
    serving,
    wait_for,
)
from websockets.sync.client import connect

from app.kinematics import PRESETS
from app.state import SharedDesign
from app.web import create_app, share_query
from app.web.review import EDITOR_COOKIE, Refusal, ReviewGate
from app.web.viser_wire import (
    READ_ONLY_ALLOWED,
    allowed_read_only,
    gui_update_frame,
    read_client_message,
)

PROTOTYPE = PRESETS["paper-prototype"]
TOKEN = "test-editor-token-0123456789abcdef"


@pytest.fixture
def shared() -> SharedDesign:
    return SharedDesign(PROTOTYPE)


@pytest.fixture
def gate() -> ReviewGate:
    return ReviewGate(TOKEN)


@pytest.fixture
def client(shared, gate):
    with TestClient(create_app(shared, viewer_port=1, review=gate)) as c:
        yield c


def assert_read_only(response) -> None:
    assert response.status_code == 403, response.text
    assert response.json()["reason"] == "read-only" and response.json()["message"]


def bearer(token: str = TOKEN) -> dict:
    return {"Authorization": f"Bearer {token}"}


# ---------------------------------------------------------------- HTTP


def test_start_makes_a_long_random_token():
    first, second = ReviewGate.start(), ReviewGate.start()
    assert first.enabled and len(first.token) >= 32 and first.token != second.token
    assert not ReviewGate().enabled


def test_session_outside_review_mode_is_an_editor(shared):
    with TestClient(create_app(shared, viewer_port=1)) as c:
        assert c.get("/api/session").json() == {"review": False, "editor": True}
        assert c.put("/api/design", json={"crank_radius_mm": 2.0}).status_code == 200


def test_put_design_is_refused_without_the_token(client, shared):
    assert_read_only(client.put("/api/design", json={"crank_radius_mm": 2.0}))
    assert shared.design == PROTOTYPE and shared.snapshot.generation == 0


def test_put_design_refuses_a_wrong_token_and_a_wrong_scheme(client, shared):
    assert_read_only(client.put("/api/design", json={"crank_radius_mm": 2.0},
                                headers=bearer("not-the-token")))
    assert_read_only(client.put("/api/design", json={"crank_radius_mm": 2.0},
                                headers={"Authorization": f"Basic {TOKEN}"}))
    assert shared.design == PROTOTYPE


def test_read_only_is_checked_before_the_body(client):
    assert_read_only(client.put("/api/design", json={"crank_radius_mm": "nonsense"}))


def test_put_design_with_bearer_token_changes_the_design(client, shared):
    response = client.put("/api/design", json={"crank_radius_mm": 2.0}, headers=bearer())
    assert response.status_code == 200
    assert shared.design.crank_radius_mm == 2.0


def test_editor_link_sets_a_strict_httponly_cookie_and_redirects(client, shared):
    response = client.get(f"/viewer/?editor={TOKEN}", follow_redirects=False)
    assert response.status_code == 303 and response.headers["location"] == "/viewer/"
    cookie = response.headers["set-cookie"]
    assert cookie.startswith(f"{EDITOR_COOKIE}={TOKEN};")
    assert "HttpOnly" in cookie and "samesite=strict" in cookie.lower() and "Path=/" in cookie
    assert client.get("/api/session").json() == {"review": True, "editor": True}
    assert client.put("/api/design", json={"crank_radius_mm": 2.0}).status_code == 200
    assert shared.design.crank_radius_mm == 2.0


def test_wrong_editor_link_is_403_and_sets_no_cookie(client):
    response = client.get("/viewer/?editor=guess", follow_redirects=False)
    assert response.status_code == 403 and response.json()["reason"] == "invalid-token"
    assert "set-cookie" not in response.headers
    assert client.get("/api/session").json() == {"review": True, "editor": False}


def test_editor_link_outside_review_mode_just_shows_the_viewer(shared):
    with TestClient(create_app(shared, viewer_port=1)) as c:
        response = c.get("/viewer/?editor=anything", follow_redirects=False)
        assert response.status_code == 303 and "set-cookie" not in response.headers


def test_share_link_is_refused_for_a_viewer_and_applied_for_the_editor(client, shared):
    target = PROTOTYPE.replace(crank_radius_mm=2.0)
    link = f"/share?{share_query(target)}"
    assert_read_only(client.get(link, follow_redirects=False))
    assert_read_only(client.get(f"/viewer/?{share_query(target)}"))   # via /share
    assert shared.design == PROTOTYPE
    response = client.get(link, headers=bearer(), follow_redirects=False)
    assert response.status_code == 303 and shared.design == target


def test_synthesize_apply_is_refused_for_a_viewer_but_a_proposal_is_not(client, shared):
    body = {"target_pp_deg": 20.0}
    assert client.post("/api/synthesize", json=body).status_code == 200
    assert_read_only(client.post("/api/synthesize", json={**body, "apply": True}))
    assert shared.design == PROTOTYPE
    applied = client.post("/api/synthesize", json={**body, "apply": True}, headers=bearer())
    assert applied.status_code == 200 and applied.json()["applied"] is True
    assert shared.design.rod_length_mm == pytest.approx(applied.json()["value"])


def test_read_routes_stay_open_to_viewers(client):
    assert client.get("/api/design").status_code == 200
    assert client.post("/api/solve", json={"arrays": False}).status_code == 200
    assert client.get("/api/jacobian?crank_deg=10").status_code == 200
    assert client.post("/api/sweep", json={"x_param": "crank_radius_mm",
                                           "y_param": "rod_length_mm", "nx": 2,
                                           "ny": 2}).status_code == 200


# ---------------------------------------------------------------- viser's wire format


def test_client_messages_are_read_as_viser_encodes_them():
    message = read_client_message(gui_update_message("abc", value=1.7))
    assert message.type == "GuiUpdateMessage" and message.uuid == "abc"
    assert message.updates == {"value": 1.7}
    assert read_client_message(camera_message()).type == "ViewerCameraMessage"
    assert allowed_read_only(read_client_message(camera_message()))
    assert not allowed_read_only(read_client_message(gui_update_message("abc", value=1.0)))
    for junk in (b"\xc1garbage", "text frame", msgspec.msgpack.encode([1, 2])):
        assert read_client_message(junk) is None and not allowed_read_only(None)


def test_every_allowed_message_type_exists_in_this_viser():
    known = _messages.Message._subclass_from_type_string()
    assert READ_ONLY_ALLOWED.issubset(known)
    for name in ("GuiUpdateMessage", "GuiButtonHoldMessage", "SceneNodeClickMessage",
                 "TransformControlsUpdateMessage", "CommandTriggerMessage",
                 "FileTransferStartUpload", "ShareUrlRequest"):
        assert name in known and name not in READ_ONLY_ALLOWED


def test_resync_frame_is_a_window_viser_can_read():
    frame = gui_update_frame("abc", {"value": 1.5})
    inner_length = int.from_bytes(frame[:8], "little")
    assert int.from_bytes(frame[8:16], "little") == len(frame) - 16
    assert len(decoded(frame)) == inner_length
    (message,) = frame_messages(frame)
    parsed = _messages.Message._subclass_from_type_string()[message.pop("type")](**message)
    assert isinstance(parsed, _messages.GuiUpdateMessage)
    assert parsed.uuid == "abc" and parsed.updates == {"value": 1.5}


def test_a_failing_listener_does_not_break_the_others():
    gate, seen = ReviewGate(TOKEN), []
    gate.on_refused(lambda r: 1 / 0)
    gate.on_refused(seen.append)
    gate.refused(Refusal("GuiUpdateMessage", "abc"))
    assert seen == [Refusal("GuiUpdateMessage", "abc")]


# ---------------------------------------------------------------- the websocket proxy


@pytest.fixture(scope="module")
def slider_server():
    """A bare viser server with one slider (value 1.0)."""
    with contextlib.redirect_stdout(None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    slider = server.gui.add_slider("radius", min=0.0, max=5.0, step=0.1, initial_value=1.0)
    yield server, slider
    server.stop()


@pytest.fixture
def review_proxy(slider_server):
    """The app in review mode in front of `slider_server`; yields (host, gate, refusals)."""
    server, slider = slider_server
    slider.value = 1.0
    gate, refusals = ReviewGate(TOKEN), []
    gate.gui_state = lambda uuid: {"value": slider.value} if uuid == slider._impl.uuid else None
    gate.on_refused(refusals.append)
    with serving(create_app(SharedDesign(), server.get_port(), review=gate)) as host:
        yield host, gate, refusals
    assert wait_for(lambda: not server.get_clients())


def open_socket(host: str, headers: dict | None = None):
    return connect(f"ws://{host}/viewer", subprotocols=[SUBPROTOCOL], open_timeout=10,
                   additional_headers=headers or {})


def camera_at(server: viser.ViserServer, z: float) -> bool:
    clients = list(server.get_clients().values())
    return len(clients) == 1 and clients[0].camera.position[2] == pytest.approx(z)


def frames_until(ws, predicate, timeout: float = 10.0) -> list[dict]:
    """Browser-side messages received until one satisfies `predicate`."""
    seen, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        for message in frame_messages(ws.recv(timeout=timeout)):
            seen.append(message)
            if predicate(message):
                return seen
    raise AssertionError("no such message arrived")


def test_read_only_socket_gui_update_is_dropped_and_resynced(review_proxy, slider_server):
    host, _, refusals = review_proxy
    server, slider = slider_server
    uuid = slider._impl.uuid
    with open_socket(host) as ws:
        ws.send(camera_message((0.0, 0.0, 1.0)))
        assert wait_for(lambda: camera_at(server, 1.0)), "camera messages must pass"
        ws.send(gui_update_message(uuid, value=3.0))
        ws.send(camera_message((0.0, 0.0, 2.0)))     # sent after the update: arrives after it
        assert wait_for(lambda: camera_at(server, 2.0))
        time.sleep(0.2)
        assert slider.value == 1.0
        resync = frames_until(ws, lambda m: m.get("type") == "GuiUpdateMessage"
                              and m.get("uuid") == uuid and m["updates"].get("value") == 1.0)
        assert resync[-1]["updates"] == {"value": 1.0}
    assert wait_for(lambda: refusals == [Refusal("GuiUpdateMessage", uuid, {"value": 3.0})])


@pytest.mark.parametrize("credentials", ["cookie", "bearer"])
def test_editor_socket_gui_update_reaches_viser(review_proxy, slider_server, credentials):
    host, _, refusals = review_proxy
    server, slider = slider_server
    headers = ({"Cookie": f"{EDITOR_COOKIE}={TOKEN}"} if credentials == "cookie"
               else bearer())
    with open_socket(host, headers) as ws:
        ws.send(camera_message())
        assert wait_for(lambda: len(server.get_clients()) == 1)
        ws.send(gui_update_message(slider._impl.uuid, value=3.0))
        assert wait_for(lambda: slider.value == 3.0)
    assert refusals == []


def test_wrong_cookie_is_read_only(review_proxy, slider_server):
    host, _, refusals = review_proxy
    server, slider = slider_server
    with open_socket(host, {"Cookie": f"{EDITOR_COOKIE}=guess"}) as ws:
        ws.send(camera_message((0.0, 0.0, 3.0)))
        ws.send(gui_update_message(slider._impl.uuid, value=4.0))
        ws.send(camera_message((0.0, 0.0, 4.0)))
        assert wait_for(lambda: camera_at(server, 4.0))
        assert slider.value == 1.0
    assert wait_for(lambda: len(refusals) == 1)


def test_outside_review_mode_every_socket_edits(slider_server):
    server, slider = slider_server
    slider.value = 1.0
    with serving(create_app(SharedDesign(), server.get_port())) as host, \
            open_socket(host) as ws:
        ws.send(camera_message())
        ws.send(gui_update_message(slider._impl.uuid, value=2.5))
        assert wait_for(lambda: slider.value == 2.5)
    assert wait_for(lambda: not server.get_clients())
    slider.value = 1.0
