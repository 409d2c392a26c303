"""Malformed viewer websocket messages are dropped by the proxy with one log line each, before
viser's handlers raise on them and log a traceback."""

from __future__ import annotations

import contextlib
import gc
import logging
import time

import msgspec
import pytest
import viser
from viser import _messages
from web_helpers import SUBPROTOCOL, camera_message, gui_update_message, serving, wait_for
from websockets.sync.client import connect

from app.state import SharedDesign
from app.web import create_app, viser_wire
from app.web.review import ReviewGate
from app.web.viser_wire import CLIENT_MESSAGES, _message_class, screen_client_message


def encoded(mapping: dict) -> bytes:
    return msgspec.msgpack.encode(mapping)


def gui_update(uuid: str, updates: dict) -> bytes:
    return encoded({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})


CAMERA = msgspec.msgpack.decode(camera_message())


@pytest.fixture(autouse=True)
def fresh_drop_log(monkeypatch):
    """Each test starts a new window of the drop log's rate limit."""
    monkeypatch.setattr(viser_wire, "_DROPS", viser_wire._DropLog())


@pytest.fixture(scope="module")
def widgets():
    """A bare viser server with one widget of each kind; each callback checks its value's
    type (a wrong one would raise in viser's thread pool and print a traceback)."""
    with contextlib.redirect_stdout(None):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    gui = server.gui
    handles = {
        "slider": gui.add_slider("s", min=0.0, max=5.0, step=0.1, initial_value=1.0),
        "steps": gui.add_slider("i", min=0, max=10, step=1, initial_value=3),
        "check": gui.add_checkbox("c", initial_value=False),
        "text": gui.add_text("t", initial_value="hi"),
        "choice": gui.add_dropdown("d", options=("a", "b"), initial_value="a"),
        "vector": gui.add_vector3("v", initial_value=(1.0, 2.0, 3.0)),
        "colour": gui.add_rgb("r", initial_value=(1, 2, 3)),
    }
    kinds = {n: type(h.value) for n, h in handles.items()}
    seen: list[tuple[str, object]] = []
    for name, handle in handles.items():
        def check(event, name=name):
            value = event.target.value
            assert type(value) is kinds[name], (name, value)
            seen.append((name, value))
        handle.on_update(check)
    yield server, handles, seen
    server.stop()


def uuid_of(handles, name: str) -> str:
    return handles[name]._impl.uuid


def malformed(handles) -> list[bytes | str]:
    """Frames a broken or hostile page might send; viser raises on every one."""
    slider, vector = uuid_of(handles, "slider"), uuid_of(handles, "vector")
    return [
        "a text frame",                                          # viser asserts bytes
        b"\xc1 not msgpack",
        encoded([1, 2, 3]),                                      # not a map
        encoded({"type": "NoSuchMessage"}),
        encoded({"type": "GuiUpdateMessage", "uuid": slider}),  # a field missing
        encoded({**CAMERA, "fov": "wide"}),                      # a field of the wrong type
        encoded({**CAMERA, "zoom": 2}),                          # an unknown field
        gui_update(slider, {"value": "abc"}),                    # a string for a slider
        gui_update(slider, {"value": [1.0]}),
        gui_update(slider, {"value": True}),
        gui_update(slider, {"value": float("nan")}),
        gui_update(slider, {"label": "hacked"}),                 # an unknown property
        gui_update(slider, {}),
        gui_update(uuid_of(handles, "steps"), {"value": 4.5}),
        gui_update(uuid_of(handles, "check"), {"value": 1}),
        gui_update(uuid_of(handles, "text"), {"value": 12}),
        gui_update(uuid_of(handles, "choice"), {"value": None}),
        gui_update(vector, {"value": [1.0, 2.0]}),               # wrong length
        gui_update(vector, {"value": [1.0, "x", 3.0]}),
        gui_update(uuid_of(handles, "colour"), {"value": [1, 2, 3.5]}),
    ]


#: One good update per widget, as viser's page sends it, and the value viser then holds.
VALID = {"slider": (2, 2.0), "steps": (4, 4), "check": (True, True), "text": ("x", "x"),
         "choice": ("b", "b"), "vector": ([4.0, 5, 6.0], (4.0, 5.0, 6.0)),
         "colour": ([7, 8, 9], (7, 8, 9))}


def valid(handles) -> list[bytes]:
    return [gui_update_message(uuid_of(handles, n), value=sent)
            for n, (sent, _) in VALID.items()]


def gate_for(handles) -> ReviewGate:
    gate = ReviewGate()      # not review mode: every message that is well formed passes
    by_uuid = {h._impl.uuid: h for h in handles.values()}
    gate.gui_state = lambda uuid: {"value": by_uuid[uuid].value} if uuid in by_uuid else None
    return gate


def tracebacks(caplog, capfd) -> list[str]:
    gc.collect()   # asyncio logs an unretrieved task exception when the task is collected
    logged = [r.getMessage() for r in caplog.records
              if r.exc_info or "Traceback" in r.getMessage()]
    err = capfd.readouterr().err
    return logged + ([err] if "Traceback" in err else [])


# ---------------------------------------------------------------- the screen itself


def test_every_client_message_type_is_a_viser_message_msgspec_can_read():
    for kind in CLIENT_MESSAGES:
        msgspec.inspect.type_info(_message_class(kind))


def test_messages_encoded_by_viser_pass(widgets):
    _, handles, _ = widgets
    state = gate_for(handles).state_of
    assert screen_client_message(camera_message(), state)
    assert all(screen_client_message(frame, state) for frame in valid(handles))
    hold = _messages.GuiButtonHoldMessage("b", 10.0)
    assert screen_client_message(msgspec.msgpack.encode(hold.as_serializable_dict()), state)


def test_malformed_frames_are_dropped_with_one_line_each(widgets, caplog):
    _, handles, _ = widgets
    state = gate_for(handles).state_of
    frames = malformed(handles)
    with caplog.at_level(logging.WARNING, logger="app.web.viser_wire"):
        assert not any(screen_client_message(frame, state) for frame in frames)
    lines = [r for r in caplog.records if r.name == "app.web.viser_wire"]
    assert len(lines) == len(frames)
    assert all(r.getMessage().startswith("viewer: dropped ") and "\n" not in r.getMessage()
               for r in lines)


def test_a_flood_of_drops_is_logged_at_a_bounded_rate(caplog, monkeypatch):
    monkeypatch.setattr(viser_wire, "DROP_LOG_WINDOW_S", 0.2)
    with caplog.at_level(logging.WARNING, logger="app.web.viser_wire"):
        for _ in range(viser_wire.DROP_LOG_LINES + 30):
            screen_client_message("text")
        time.sleep(0.3)                          # the window ends; the next drop says so
        screen_client_message("text")
    assert [r.getMessage() for r in caplog.records].count(
        "viewer: 30 more malformed browser messages dropped") == 1
    assert sum(r.getMessage().startswith("viewer: dropped") for r in caplog.records) \
        == viser_wire.DROP_LOG_LINES + 1


def test_without_a_widget_lookup_values_pass_as_they_are():
    assert screen_client_message(gui_update("any", {"value": "x"}))
    assert not screen_client_message(gui_update("any", {"label": "x"}))


# ---------------------------------------------------------------- through the proxy


def test_malformed_messages_through_the_proxy_log_no_traceback(widgets, caplog, capfd):
    server, handles, seen = widgets
    caplog.set_level(logging.WARNING)
    with serving(create_app(SharedDesign(), server.get_port(), review=gate_for(handles))) \
            as host, connect(f"ws://{host}/viewer", subprotocols=[SUBPROTOCOL],
                             open_timeout=10) as ws:
        ws.send(camera_message())
        assert wait_for(lambda: len(server.get_clients()) == 1)
        for frame in malformed(handles):
            ws.send(frame)
        for frame in valid(handles):            # sent after them: arrive after them
            ws.send(frame)
        assert wait_for(lambda: len(seen) >= len(VALID), "the valid updates")
    assert seen == [(n, held) for n, (_, held) in VALID.items()]
    assert tracebacks(caplog, capfd) == []
    dropped = [r for r in caplog.records if r.getMessage().startswith("viewer: dropped")]
    assert len(dropped) == len(malformed(handles))
    assert wait_for(lambda: not server.get_clients())


def test_the_same_messages_straight_to_viser_do_log_tracebacks(widgets, caplog, capfd):
    """The check above can fail: without the proxy's screen, viser logs tracebacks."""
    server, handles, _ = widgets
    caplog.set_level(logging.WARNING)
    capfd.readouterr()
    slider = uuid_of(handles, "slider")
    with connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[SUBPROTOCOL],
                 open_timeout=10) as ws:
        ws.send(camera_message())
        ws.send(gui_update(slider, {"value": "abc"}))
        ws.send(gui_update(slider, {"label": "hacked"}))
        assert wait_for(lambda: tracebacks(caplog, capfd), timeout=10)
