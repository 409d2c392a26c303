"""Review rooms, enforced on the server: HTTP routes refuse non-editors with 403 read-only, and
the viewer websocket proxy drops a read-only browser's GUI messages (snapping its widget back
and saying why) while an editor's pass. Each browser sees the shared GUI through its own
rewrite: controls disabled for a follower, and a notice that says who it is. The proxy is
tested against a bare viser server with one slider."""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import msgspec
import numpy as np
import pytest
import viser
from fastapi.testclient import TestClient
from viser import _messages
from web_helpers import (
    EDITOR_TOKEN,
    SUBPROTOCOL,
    assert_page,
    bare_lab,
    bare_server,
    camera_message,
    decoded,
    frame_messages,
    gui_update_message,
    wait_for,
)
from websockets.sync.client import connect

from app.guarded_viser import InternalServer
from app.kinematics import PRESETS
from app.rooms import Room
from app.web import create_app, share_query
from app.web.review import Refusal, editor_cookie
from app.web.viser_frames import (
    GuiRewrite,
    markdown_props,
    messages_frame,
    notification_frame,
    read_window,
    window_messages,
    write_window,
)
from app.web.viser_wire import (
    READ_ONLY_ALLOWED,
    allowed_read_only,
    gui_update_frame,
    read_client_message,
)

PROTOTYPE = PRESETS["paper-prototype"]
TOKEN = EDITOR_TOKEN
BASE = "http://127.0.0.1"


@pytest.fixture
def shared() -> Room:
    """The presenter's room."""
    return Room(PROTOTYPE, editor_token=TOKEN)


@pytest.fixture
def client(shared):
    with TestClient(create_app(shared, review_mode=True), base_url=BASE) as c:
        yield c


def assert_read_only(response) -> None:
    assert response.status_code == 403, response.text
    assert response.json()["reason"] == "read-only" and response.json()["message"]


def bearer(token: str = TOKEN) -> dict:
    return {"Authorization": f"Bearer {token}"}


# ---------------------------------------------------------------- HTTP


def test_outside_review_rooms_everyone_is_an_editor():
    with TestClient(create_app(Room(PROTOTYPE)), base_url=BASE) as c:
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


def test_read_only_is_checked_before_the_body(client, shared):
    assert_read_only(client.put("/api/design", json={"crank_radius_mm": "nonsense"}))
    assert_read_only(client.put(f"/api/rooms/{shared.id}/design",
                                json={"crank_radius_mm": "nonsense"}))


def test_put_design_with_bearer_token_changes_the_design(client, shared):
    response = client.put("/api/design", json={"crank_radius_mm": 2.0}, headers=bearer())
    assert response.status_code == 200
    assert shared.design.crank_radius_mm == 2.0


def test_editor_link_sets_a_strict_httponly_room_cookie_and_redirects(client, shared):
    response = client.get(f"/r/{shared.id}/?editor={TOKEN}", follow_redirects=False)
    assert response.status_code == 303 and response.headers["location"] == f"/r/{shared.id}/"
    cookie = response.headers["set-cookie"]
    assert cookie.startswith(f"{editor_cookie(shared.id)}={TOKEN};")
    assert "HttpOnly" in cookie and "samesite=strict" in cookie.lower()
    # Scoped to the room's page and socket: a script on any other path of the lab (or a page
    # that got into the origin) does not send it to the API.
    assert f"Path=/r/{shared.id};" in cookie
    assert client.get("/api/session").json() == {"review": True, "editor": False}
    assert client.put("/api/design", json={"crank_radius_mm": 2.0}).status_code == 403
    assert client.put("/api/design", json={"crank_radius_mm": 2.0},
                      headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
    assert shared.design.crank_radius_mm == 2.0


def test_the_old_editor_link_logs_into_the_presenter_room(client, shared):
    response = client.get(f"/viewer/?editor={TOKEN}", follow_redirects=False)
    assert response.status_code == 303 and response.headers["location"] == f"/r/{shared.id}/"
    assert editor_cookie(shared.id) in response.headers["set-cookie"]


def test_wrong_editor_link_is_a_403_page_and_sets_no_cookie(client, shared):
    response = client.get(f"/r/{shared.id}/?editor=guess", follow_redirects=False)
    assert_page(response, 403, "invalid-token", "not valid", f'href="/r/{shared.id}/"')
    assert "set-cookie" not in response.headers
    assert client.get("/api/session").json() == {"review": True, "editor": False}


def test_editor_link_outside_review_rooms_just_shows_the_room():
    room = Room(PROTOTYPE)
    with TestClient(create_app(room), base_url=BASE) as c:
        response = c.get(f"/r/{room.id}/?editor=anything", follow_redirects=False)
        assert response.status_code == 303 and "set-cookie" not in response.headers


def test_a_share_link_opened_by_a_follower_is_a_page_that_explains(client, shared):
    rooms = client.app.state.rooms
    link = f"/share?{share_query(PROTOTYPE.replace(crank_radius_mm=2.0))}"
    for response in (client.get(link), client.post(link),
                     client.get(f"/viewer/?{link.partition('?')[2]}")):
        assert_page(response, 403, "read-only", "review", "follows the presenter",
                    f'href="/r/{shared.id}/"')
    assert shared.design == PROTOTYPE and len(rooms) == 1


def test_the_presenter_opens_a_share_link_as_a_copy(client, shared):
    target = PROTOTYPE.replace(crank_radius_mm=2.0)
    link = f"/share?{share_query(target)}"
    assert client.get(link, headers=bearer()).status_code == 200
    opened = client.post(link, headers=bearer(), follow_redirects=False)
    assert opened.status_code == 303
    copy = client.app.state.rooms.get(opened.headers["location"].split("/")[2])
    assert copy.design == target and not copy.review and shared.design == PROTOTYPE


def test_in_review_mode_the_entrance_and_unknown_rooms_lead_to_the_presenter(client, shared):
    assert client.get("/", follow_redirects=False).headers["location"] == f"/r/{shared.id}/"
    other = client.get("/r/abcdefghijklmnop/", follow_redirects=False)
    assert other.status_code == 303 and other.headers["location"] == f"/r/{shared.id}/"


def test_only_the_presenter_opens_rooms_in_review_mode(client):
    assert_read_only(client.post("/api/rooms", json={}))
    assert client.post("/api/rooms", json={}, headers=bearer()).status_code == 201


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


def test_one_review_room_cookie_is_not_another_rooms_right(client):
    made = client.post("/api/rooms", json={"review": True}, headers=bearer()).json()
    other = made["id"]
    client.cookies.set(editor_cookie(client.app.state.rooms.default.id), TOKEN)
    assert_read_only(client.put(f"/api/rooms/{other}/design", json={"crank_radius_mm": 2.0}))
    client.cookies.set(editor_cookie(other), made["editor_token"])
    assert client.put(f"/api/rooms/{other}/design",
                      json={"crank_radius_mm": 2.0}).status_code == 200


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


def parsed(message: dict) -> _messages.Message:
    """A server -> browser message read back by viser's own class."""
    message = dict(message)
    return _messages.Message._subclass_from_type_string()[message.pop("type")](**message)


def test_resync_frame_is_a_window_viser_can_read():
    frame = gui_update_frame("abc", {"value": 1.5})
    inner_length = int.from_bytes(frame[:8], "little")
    assert int.from_bytes(frame[8:16], "little") == len(frame) - 16
    assert len(decoded(frame)) == inner_length
    (message,) = frame_messages(frame)
    update = parsed(message)
    assert isinstance(update, _messages.GuiUpdateMessage)
    assert update.uuid == "abc" and update.updates == {"value": 1.5}


def test_notification_frame_is_viser_notification():
    (message,) = window_messages(notification_frame("View only", "not applied", "yellow", 6))
    note = parsed({**message, "props": _messages.NotificationProps(**message["props"])})
    assert isinstance(note, _messages.NotificationShowMessage)
    assert note.props.title == "View only" and note.props.auto_close_seconds == 6


def test_markdown_props_are_the_fields_of_viser_markdown():
    fields = {f for f in _messages.GuiMarkdownProps.__dataclass_fields__}
    assert set(markdown_props("x")) <= fields


def viser_frame(*messages: _messages.Message) -> bytes:
    """A frame encoded exactly as viser's producer encodes one (with binary buffers)."""
    buffers: list[memoryview] = []
    serialized = [m.as_serializable_dict(buffers) for m in messages]
    inner = msgspec.msgpack.encode({"messages": serialized, "timestampSec": 1.0,
                                    "binaryBufferLengths": [b.nbytes for b in buffers]})
    block = b""
    for buf in buffers:
        block += b"\0" * ((-len(block)) % 8) + bytes(buf)
    return write_window(inner, block)


def slider_message(uuid: str, disabled: bool = False) -> _messages.GuiSliderMessage:
    props = _messages.GuiSliderProps(order=1.0, label="r", hint=None, visible=True,
                                     disabled=disabled, min=0.0, max=5.0, step=0.1,
                                     precision=1, _marks=None)
    return _messages.GuiSliderMessage(uuid, 1.0, "root", props)


def test_a_rewrite_disables_controls_in_creation_and_update_messages():
    rewrite = GuiRewrite(disabled={"slider-1"})
    frame = viser_frame(slider_message("slider-1"), slider_message("other"),
                        _messages.GuiUpdateMessage("slider-1", {"disabled": False, "value": 2}))
    created, other, update = window_messages(rewrite(frame))
    assert created["props"]["disabled"] is True and other["props"]["disabled"] is False
    assert update["updates"] == {"disabled": True, "value": 2}
    assert parsed({**created, "props": _messages.GuiSliderProps(**created["props"])})


def test_a_rewrite_forces_a_notice_and_can_change_it():
    notice = _messages.GuiMarkdownMessage(
        "notice", "root", _messages.GuiMarkdownProps(order=0.0, _markdown="", visible=False))
    rewrite = GuiRewrite(overrides={"notice": markdown_props("View only")})
    (shown,) = window_messages(rewrite(viser_frame(notice)))
    assert shown["props"] == {"order": 0.0, "_markdown": "View only", "visible": True}
    rewrite.override("notice", markdown_props("Presenting: 3 following"))
    (shown,) = window_messages(rewrite(viser_frame(notice)))
    assert shown["props"]["_markdown"] == "Presenting: 3 following"


def test_frames_that_name_nothing_edited_pass_untouched_and_buffers_survive_a_rewrite():
    rewrite = GuiRewrite(disabled={"slider-1"})
    points = np.arange(30, dtype=np.float32).reshape(10, 3)
    cloud = _messages.PointCloudMessage("/cloud", _messages.PointCloudProps(
        points=points, colors=np.zeros((10, 3), np.uint8), point_size=0.1,
        point_shape="circle", precision="float32", scale=1.0, point_shading="flat"))
    plain = viser_frame(cloud)
    assert rewrite(plain) is plain
    edited = rewrite(viser_frame(slider_message("s"), cloud, slider_message("slider-1")))
    inner, block = read_window(edited)
    window = msgspec.msgpack.decode(inner)
    lengths = window["binaryBufferLengths"]
    assert block[:lengths[0]] == points.tobytes()
    assert window["messages"][2]["props"]["disabled"] is True
    assert rewrite(b"short") == b"short" and rewrite(b"\0" * 40) == b"\0" * 40


def test_messages_frame_round_trips():
    frame = messages_frame([{"type": "GuiUpdateMessage", "uuid": "u", "updates": {"a": 1}}])
    assert window_messages(frame) == [{"type": "GuiUpdateMessage", "uuid": "u",
                                       "updates": {"a": 1}}]


# ---------------------------------------------------------------- the websocket proxy


@dataclass
class SliderServer:
    """A bare guarded viser server with a hidden notice, one slider (value 1.0) and a
    download button (a control that acts for the pressing browser only)."""

    internal: InternalServer
    notice: viser.GuiMarkdownHandle
    slider: viser.GuiSliderHandle
    download: viser.GuiButtonHandle
    presses: list = field(default_factory=list)

    def __iter__(self):
        return iter((self.internal, self.notice, self.slider))


@pytest.fixture(scope="module")
def slider_server():
    internal = bare_server()
    gui = internal.viser.gui
    site = SliderServer(internal, gui.add_markdown("", visible=False),
                        gui.add_slider("radius", min=0.0, max=5.0, step=0.1, initial_value=1.0),
                        gui.add_button("Download"))
    site.download.on_click(lambda e: site.presses.append(e.client_id))
    yield site
    internal.stop()


@contextlib.contextmanager
def proxy_over(slider_server, review: bool):
    internal, notice, slider = slider_server
    slider.value = 1.0
    refusals: list[Refusal] = []
    with bare_lab(internal, notice, [slider, slider_server.download],
                  editor_token=TOKEN if review else None, review_mode=review) as (
                      host, rooms, app):
        app.state.refusal_listeners.append(lambda room_id, r: refusals.append(r))
        yield host, rooms.default, refusals
    assert wait_for(lambda: not internal.viser.get_clients())


@pytest.fixture
def review_proxy(slider_server):
    """The app in review mode in front of `slider_server`; yields (host, room, refusals)."""
    with proxy_over(slider_server, review=True) as site:
        yield site


def open_socket(host: str, room: Room, headers: dict | None = None):
    return connect(f"ws://{host}/r/{room.id}", subprotocols=[SUBPROTOCOL], open_timeout=10,
                   additional_headers=headers or {})


def camera_at(server, z: float) -> bool:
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


def about(uuid: str, key: str = "props"):
    return lambda m: m.get("uuid") == uuid and key in m


def created_in(seen: list[dict], handle) -> dict:
    """The creation message of a GUI element among received messages."""
    return next(m for m in seen if m.get("uuid") == handle._impl.uuid and "props" in m)


def test_read_only_socket_gui_update_is_dropped_resynced_and_explained(review_proxy,
                                                                       slider_server):
    host, room, refusals = review_proxy
    internal, _, slider = slider_server
    uuid = slider._impl.uuid
    with open_socket(host, room) as ws:
        ws.send(camera_message((0.0, 0.0, 1.0)))
        assert wait_for(lambda: camera_at(internal.viser, 1.0)), "camera messages must pass"
        ws.send(gui_update_message(uuid, value=3.0))
        ws.send(camera_message((0.0, 0.0, 2.0)))     # sent after the update: arrives after it
        assert wait_for(lambda: camera_at(internal.viser, 2.0))
        time.sleep(0.2)
        assert slider.value == 1.0
        seen = frames_until(ws, lambda m: m.get("type") == "GuiUpdateMessage"
                            and m.get("uuid") == uuid and m["updates"].get("value") == 1.0)
        assert seen[-1]["updates"] == {"value": 1.0}
        note = frames_until(ws, lambda m: m.get("type") == "NotificationShowMessage")[-1]
        assert note["props"]["title"] == "View only" and "not applied" in note["props"]["body"]
    assert wait_for(lambda: refusals == [Refusal("GuiUpdateMessage", uuid, {"value": 3.0})])


def test_a_follower_sees_the_controls_disabled_and_says_view_only(review_proxy,
                                                                  slider_server):
    host, room, _ = review_proxy
    _, notice, slider = slider_server
    with open_socket(host, room) as ws:
        seen = frames_until(ws, about(slider._impl.uuid))
        created = created_in(seen, slider)
        shown = created_in(seen, notice)
        assert created["props"]["disabled"] is True
        assert shown["props"]["visible"] and "View only" in shown["props"]["_markdown"]
    assert not slider.disabled and not notice.visible        # the shared GUI is untouched


@pytest.mark.parametrize("credentials", ["cookie", "bearer"])
def test_editor_socket_gui_update_reaches_viser(review_proxy, slider_server, credentials):
    host, room, refusals = review_proxy
    internal, _, slider = slider_server
    headers = ({"Cookie": f"{editor_cookie(room.id)}={TOKEN}"} if credentials == "cookie"
               else bearer())
    with open_socket(host, room, headers) as ws:
        ws.send(camera_message())
        assert wait_for(lambda: len(internal.viser.get_clients()) == 1)
        ws.send(gui_update_message(slider._impl.uuid, value=3.0))
        assert wait_for(lambda: slider.value == 3.0)
    assert refusals == []


def test_the_presenter_sees_it_presents_and_how_many_follow(review_proxy, slider_server):
    host, room, _ = review_proxy
    _, notice, slider = slider_server
    with open_socket(host, room, bearer()) as editor:
        seen = frames_until(editor, about(slider._impl.uuid))
        created = created_in(seen, slider)
        shown = created_in(seen, notice)
        assert created["props"]["disabled"] is False
        assert "Presenting" in shown["props"]["_markdown"]
        with open_socket(host, room) as follower, open_socket(host, room) as follower2:
            follower.recv(timeout=10), follower2.recv(timeout=10)
            frames_until(editor, lambda m: m.get("uuid") == notice._impl.uuid
                         and "2 following" in m.get("updates", {}).get("_markdown", ""))
        frames_until(editor, lambda m: m.get("uuid") == notice._impl.uuid
                     and "nobody follows" in m.get("updates", {}).get("_markdown", ""))


def test_a_follower_may_press_its_own_download_but_change_nothing_else(review_proxy,
                                                                       slider_server):
    host, room, refusals = review_proxy
    download, presses = slider_server.download, slider_server.presses
    presses.clear()
    with open_socket(host, room) as ws:
        seen = frames_until(ws, about(download._impl.uuid))
        assert created_in(seen, download)["props"]["disabled"] is False
        ws.send(camera_message())
        ws.send(gui_update_message(download._impl.uuid, value=True))
        assert wait_for(lambda: len(presses) == 1)
        ws.send(gui_update_message(download._impl.uuid, value=True, label="hacked"))
        ws.send(gui_update_message(download._impl.uuid, visible=False))
        # those two are malformed (the screen drops them); a well-formed change after them is
        # refused, so by then both have been handled
        ws.send(gui_update_message(slider_server.slider._impl.uuid, value=3.0))
        assert wait_for(lambda: len(refusals) == 1)
    assert download.label == "Download" and download.visible and len(presses) == 1


def test_wrong_cookie_is_read_only(review_proxy, slider_server):
    host, room, refusals = review_proxy
    internal, _, slider = slider_server
    with open_socket(host, room, {"Cookie": f"{editor_cookie(room.id)}=guess"}) as ws:
        ws.send(camera_message((0.0, 0.0, 3.0)))
        ws.send(gui_update_message(slider._impl.uuid, value=4.0))
        ws.send(camera_message((0.0, 0.0, 4.0)))
        assert wait_for(lambda: camera_at(internal.viser, 4.0))
        assert slider.value == 1.0
    assert wait_for(lambda: len(refusals) == 1)


def test_outside_review_rooms_every_socket_edits_and_nothing_is_rewritten(slider_server):
    _, notice, slider = slider_server
    with proxy_over(slider_server, review=False) as (host, room, refusals), \
            open_socket(host, room) as ws:
        seen = frames_until(ws, about(slider._impl.uuid))
        assert created_in(seen, slider)["props"]["disabled"] is False
        assert not created_in(seen, notice)["props"]["visible"]
        ws.send(camera_message())
        ws.send(gui_update_message(slider._impl.uuid, value=2.5))
        assert wait_for(lambda: slider.value == 2.5)
    assert refusals == []
    slider.value = 1.0
