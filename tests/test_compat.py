"""Everything app/compat.py takes from viser, uvicorn and websockets beyond their public APIs
still exists, and does what compat says, in the installed versions: an upgrade that moves one
fails here, by name. Each test reaches the internal through compat, on a real server."""

from __future__ import annotations

import asyncio
import dataclasses
import inspect
import re
import threading
from importlib.metadata import packages_distributions, version
from typing import Any

import pytest
import uvicorn
import viser
import websockets.asyncio.server as ws_server
from test_layers import APP, ROOT, imports_of
from viser import _messages
from web_helpers import camera_message, frame_messages, wait_for
from websockets.sync.client import unix_connect

from app import compat, guarded_viser
from app.guarded_viser import door_header, start_server


@pytest.fixture(scope="module")
def served():
    """A guarded viser server with one slider and one browser connected to it."""
    internal = start_server()
    slider = internal.viser.gui.add_slider("r", min=0.0, max=5.0, step=0.1, initial_value=1.5)
    with unix_connect(internal.address, uri="ws://flaplab.internal/",
                      additional_headers=door_header(), subprotocols=[compat.subprotocol()],
                      max_size=None, open_timeout=10) as ws:
        ws.send(camera_message())
        wait_for(internal.viser.get_clients, "viser to count the browser")
        yield internal.viser, slider, ws
    internal.stop()


def test_the_checked_versions_are_the_installed_ones_or_the_pins_allow_them():
    """The module says which versions it was checked on; the installed ones are within the
    pins (same viser minor, uvicorn below 0.59, websockets 13+)."""
    assert compat.VISER_CHECKED.rsplit(".", 1)[0] == version("viser").rsplit(".", 1)[0]
    assert tuple(map(int, version("uvicorn").split(".")[:2])) < (0, 59)
    assert int(version("websockets").split(".")[0]) >= 13


def test_message_classes_exist_with_the_fields_built_by_hand():
    assert compat.message_class("GuiUpdateMessage") is compat.GuiUpdateMessage
    assert compat.message_class("SetSceneNodeVisibilityMessage") is \
        compat.SetSceneNodeVisibilityMessage
    update = compat.GuiUpdateMessage("u", {"value": 1})
    assert update.as_serializable_dict() == {"type": "GuiUpdateMessage", "uuid": "u",
                                            "updates": {"value": 1}}
    hide = compat.SetSceneNodeVisibilityMessage("/a", False)
    assert (hide.name, hide.visible) == ("/a", False)
    with pytest.raises(KeyError):
        compat.message_class("NoSuchMessage")
    for name in guarded_viser.UNHANDLED_MESSAGES:     # the handlers it unregisters, by name
        assert compat.message_class(name) is getattr(_messages, name)


def test_a_handle_gives_its_uuid_value_props_and_gui_api(served):
    server, slider, _ = served
    assert compat.input_handles_by_uuid(server.gui)[compat.handle_uuid(slider)] is not None
    assert compat.handle_value(slider) == slider.value == 1.5
    assert compat.handle_props(slider).label == "r"
    assert compat.handle_gui_api(slider) is server.gui
    assert compat.stores_prop(slider, "label") and not compat.stores_prop(slider, "value_x")


def test_a_viser_handle_is_told_from_a_dataclass_of_handles(served):
    """app/viewer/gui.py walks FlapLab's dataclasses of handles but not viser's own handles,
    which are dataclasses too."""
    server, slider, _ = served
    folder = server.gui.add_folder("f")

    @dataclasses.dataclass
    class Ours:
        slider: Any

    assert dataclasses.is_dataclass(slider) and compat.is_gui_handle(slider)
    assert compat.is_gui_handle(folder)
    assert not compat.is_gui_handle(Ours(slider))


def test_messages_reach_the_browser_one_and_all(served):
    """send_to_client, send_to_all and queue_prop_update each put a message on the wire."""
    server, slider, ws = served
    client = next(iter(server.get_clients().values()))
    uuid = compat.handle_uuid(slider)

    def arrives(label: str) -> bool:
        return any(m.get("uuid") == uuid and m.get("updates", {}).get("label") == label
                   for m in frame_messages(ws.recv(timeout=10)))

    compat.send_to_client(client, compat.GuiUpdateMessage(uuid, {"label": "one"}))
    wait_for(lambda: arrives("one"), "the message to one browser")
    compat.send_to_all(server.gui, compat.GuiUpdateMessage(uuid, {"label": "all"}))
    wait_for(lambda: arrives("all"), "the message to every browser")
    compat.queue_prop_update(slider, "label", "queued")
    wait_for(lambda: arrives("queued"), "the queued property")


def test_the_handle_state_the_incoming_handlers_and_the_tunnel(served):
    server, slider, _ = served
    state = compat.handle_state(slider)
    assert state.removed is False and state.is_button is False and state.value == slider.value
    handlers = compat.incoming_handlers(server)
    assert compat.GuiUpdateMessage in handlers and all(map(callable,
                                                           handlers[compat.GuiUpdateMessage]))
    import viser._viser as viser_module

    original = viser_module.ViserTunnel
    try:
        compat.replace_share_tunnel(int)
        assert viser_module.ViserTunnel is int
    finally:
        compat.replace_share_tunnel(original)
    assert "ViserTunnel(" in inspect.getsource(viser_module.ViserServer.request_share_url)


def test_the_websocket_layer_its_loop_buffers_and_page_callbacks(served):
    """What keeps viser's events on its loop and paces frames per page (app/viewer)."""
    server, _, _ = served
    loop, thread_id = compat.event_loop_of(server)
    assert isinstance(loop, asyncio.AbstractEventLoop) and loop.is_running()
    assert thread_id is not None and thread_id != threading.get_ident()
    buffer = compat.broadcast_buffer(server)
    assert buffer is compat.websock_server(server).get_message_buffer()
    for name in compat.BUFFER_EVENTS:
        assert isinstance(getattr(buffer, name), asyncio.Event), name
    before = compat.buffer_position(buffer)
    server.gui.add_markdown("one more message")
    assert compat.buffer_position(buffer) > before
    assert all(isinstance(c, int) for c in compat.page_cursors(buffer))
    assert len(compat.page_cursors(buffer)) == 1        # the one page connected


def test_a_page_socket_opening_calls_back_with_its_own_buffer():
    internal, opened = start_server(), []
    try:
        compat.websock_server(internal.viser).on_client_connect(
            lambda connection: opened.append(connection.get_message_buffer()))
        with unix_connect(internal.address, uri="ws://flaplab.internal/",
                          additional_headers=door_header(), subprotocols=[compat.subprotocol()],
                          max_size=None, open_timeout=10) as ws:
            ws.send(camera_message())
            wait_for(lambda: opened, "the connect callback")
    finally:
        internal.stop()
    assert opened[0] is not compat.broadcast_buffer(internal.viser)
    assert all(isinstance(getattr(opened[0], n), asyncio.Event) for n in compat.BUFFER_EVENTS)


def test_the_gui_interface_handler_and_executor(served):
    server, _, _ = served
    interface = compat.gui_interface(server.gui)
    for name in ("queue_message", "register_handler", "unregister_handler"):
        assert callable(getattr(interface, name)), name
    handler = compat.gui_update_handler(server.gui)
    assert asyncio.iscoroutinefunction(handler)
    assert compat.thread_executor(server).submit(lambda: 42).result(timeout=10) == 42


def test_the_client_page_and_the_subprotocol():
    page = compat.client_page_path().read_text()
    assert page.count(compat.CLIENT_PAGE_TITLE) == 1
    assert len(re.findall(compat.CLIENT_PAGE_ICON_PATTERN, page)) == 1
    assert compat.subprotocol() == f"viser-v{viser.__version__}"
    assert compat.subprotocol().startswith(compat.SUBPROTOCOL_PREFIX)


def test_viser_builds_its_listener_with_the_module_serve_that_compat_swaps():
    """guarded_viser works only while viser looks `serve` up on the module when it listens."""
    from viser.infra import _infra

    assert "websockets.asyncio.server.serve(" in inspect.getsource(_infra)
    assert compat.WEBSOCKETS_SERVER_MODULE is ws_server
    params = inspect.signature(ws_server.serve).parameters
    assert "process_request" in params
    original, calls = ws_server.serve, []
    with compat.swapped_listener(lambda serve: lambda *a, **k: calls.append(serve)):
        ws_server.serve()
    assert calls == [original] and ws_server.serve is original


def test_uvicorn_h11_protocol_has_what_the_timed_protocol_uses():
    from app.web.limits import TimedH11Protocol, uvicorn_config

    assert issubclass(TimedH11Protocol, compat.H11Protocol)
    for name in compat.H11_PROTOCOL_METHODS:
        assert name in vars(compat.H11Protocol), name
    init = inspect.getsource(compat.H11Protocol.__init__)
    for name in compat.H11_PROTOCOL_ATTRIBUTES:
        assert f"self.{name} " in init or f"self.{name}:" in init, name
    config = uvicorn_config(lambda *a: None, header_timeout_s=3.0)
    assert isinstance(config, uvicorn.Config) and config.header_timeout_s == 3.0
    assert config.http is TimedH11Protocol


def requirements() -> list[str]:
    """pyproject.toml's `dependencies` (read without tomllib, which Python 3.10 lacks)."""
    text = (ROOT / "pyproject.toml").read_text()
    block = re.search(r"^dependencies = \[(.*?)^\]", text, re.S | re.M).group(1)
    return re.findall(r'^\s*"([^"]+)"', block, re.M)


def declared() -> dict[str, str]:
    """pyproject.toml's dependencies: distribution name (normalised) -> requirement."""
    return {re.split(r"[<>=!~ ;\[]", r, maxsplit=1)[0].lower().replace("_", "-"): r
            for r in requirements()}


def test_every_package_the_app_imports_is_a_declared_dependency():
    """What app/ imports (lazily too) is asked for by name, not left to arrive through another
    package's requirements; and nothing declared goes unused."""
    distributions = packages_distributions()
    imported = {name.split(".")[0] for path in APP.rglob("*.py")
                for _, name in imports_of(path)}
    third_party = {m for m in imported if m in distributions and m != "app"}
    needed = {distributions[m][0].lower().replace("_", "-") for m in third_party}
    needed.add("fastapi-offline")       # served as package data (app/web/docs.py), not imported
    assert needed == set(declared())


def test_the_pins_cover_the_internals_and_apis_relied_on():
    pins = declared()
    assert pins["websockets"] == "websockets>=13"
    assert "<0.59" in pins["uvicorn"] and "<1.2" in pins["viser"]
