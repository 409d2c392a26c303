"""What FlapLab takes from viser, uvicorn and websockets beyond their public APIs: one module.

Each name below wraps one internal, with the version it was checked on; tests/test_compat.py
checks every one against the installed packages (on a real viser server), so an upgrade that
moves one fails there, by name, before anything else breaks. The pins in pyproject.toml
(`viser>=1.1.1,<1.2`, `uvicorn>=0.27,<0.59`, `websockets>=13`) keep an install inside what was
checked.

    from app import compat
    compat.handle_uuid(slider)                     # viser: a GUI handle's id on the wire
    compat.send_to_client(client, message)         # viser: one message to one browser
    class TimedH11Protocol(compat.H11Protocol): ...  # uvicorn's HTTP/1.1 protocol

Checked on viser 1.1.1, uvicorn 0.58.0 (h11 0.16.0), websockets 16.1.1.

Every use in app/ goes through this module: no other module of app/ imports `viser._messages`,
`viser._viser`, `viser.infra` or `uvicorn.protocols.*`, or reaches a `_private` attribute of a
viser, uvicorn or websockets object (app/viewer, app/web, app/guarded_viser.py and
app/turn_recorder.py import it as `compat`). Names other modules use: the GUI handles
(`handle_uuid`, `handle_value`, `handle_props`, `handle_state`, `is_gui_handle`,
`stores_prop`, `queue_prop_update`), messages (`GuiUpdateMessage`,
`SetSceneNodeVisibilityMessage`, `message_class`, `send_to_client`, `send_to_all`), the GUI's
tables and hooks (`input_handles_by_uuid`, `gui_interface`, `gui_update_handler`,
`thread_executor`, `incoming_handlers`, `replace_share_tunnel`), the websocket layer
(`websock_server`, `event_loop_of`, `broadcast_buffer`, `buffer_position`, `page_cursors`,
`BUFFER_EVENTS`, `swapped_listener`), the page (`client_page_path`, `CLIENT_PAGE_TITLE`,
`CLIENT_PAGE_ICON_PATTERN`, `SUBPROTOCOL_PREFIX`, `subprotocol`) and uvicorn (`H11Protocol`,
`set_config_extra`). The loader format inside viser's client page (app/web/viser_client.py)
and the client code it patches are viser's too; they are checked where they are used
(tests/test_security_headers.py, and `client_files`, which refuses a client it does not know).

Tests and benchmarks use the same internals (`viser._messages` above all, tests/web_helpers.py
the most); they may import them from here too.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import uvicorn
import viser
import websockets.asyncio.server as _ws_server
from uvicorn.protocols.http.h11_impl import H11Protocol
from viser import _messages

VISER_CHECKED = "1.1.1"
UVICORN_CHECKED = "0.58.0"
WEBSOCKETS_CHECKED = "16.1.1"

# --- viser (1.1.1) ---------------------------------------------------------------------------

#: The wire's message classes FlapLab builds by hand (viser._messages).
GuiUpdateMessage = _messages.GuiUpdateMessage
SetSceneNodeVisibilityMessage = _messages.SetSceneNodeVisibilityMessage

#: viser's websocket subprotocol is "viser-v<version>"; the proxy offers the browser's own.
SUBPROTOCOL_PREFIX = "viser-v"


def subprotocol() -> str:
    """The subprotocol the installed viser's page and server speak."""
    return f"{SUBPROTOCOL_PREFIX}{viser.__version__}"


def client_page_path() -> Path:
    """viser's built client page inside the installed package (served by app/web/pages.py)."""
    return Path(viser.__file__).parent / "client" / "build" / "index.html"


#: What app/web/pages.py replaces in that page (it must find both, once).
CLIENT_PAGE_TITLE = "<title>Viser</title>"
CLIENT_PAGE_ICON_PATTERN = r'<link\s+rel="icon"\s+href="[^"]*"\s*/>'


def message_class(kind: str) -> type:
    """The message class of a wire "type" name (KeyError if viser has none by that name)."""
    return _messages.Message._subclass_from_type_string()[kind]


def handle_uuid(handle: Any) -> str:
    """A GUI handle's id: the uuid its messages and the page's DOM carry."""
    return handle._impl.uuid


def handle_value(handle: Any) -> Any:
    """A GUI input's stored value, read without viser's property machinery."""
    return handle._impl.value


def handle_props(handle: Any) -> Any:
    """A GUI handle's stored properties (a dataclass: label, disabled, ...)."""
    return handle._impl.props


def handle_gui_api(handle: Any) -> Any:
    """The GuiApi a handle belongs to (the server's, or a client's)."""
    return handle._impl.gui_api


def stores_prop(handle: Any, name: str) -> bool:
    """Whether `name` is one of the handle's plain stored properties."""
    return name in handle._prop_hints


def queue_prop_update(handle: Any, name: str, value: Any) -> None:
    """Send one property of a handle to its browsers, without viser's equality check."""
    handle._queue_update(name, value)


def send_to_client(client: viser.ClientHandle, message: Any) -> None:
    """Queue one wire message to one browser."""
    client._websock_connection.queue_message(message)


def gui_interface(gui: Any) -> Any:
    """A GuiApi's websocket interface (`queue_message`, `register_handler`,
    `unregister_handler`): every browser of the server."""
    return gui._websock_interface


def send_to_all(gui: Any, message: Any) -> None:
    """Queue one wire message to every browser of the GuiApi's server."""
    gui_interface(gui).queue_message(message)


def gui_update_handler(gui: Any) -> Callable[..., Any]:
    """viser's own handler of GuiUpdateMessage (the inbound guard wraps it)."""
    return gui._handle_gui_updates


def input_handles_by_uuid(gui: Any) -> dict[str, Any]:
    """The GuiApi's live table uuid -> input handle."""
    return gui._gui_input_handle_from_uuid


def thread_executor(server: viser.ViserServer) -> Any:
    """The server's thread pool (where viser runs callbacks off its event loop)."""
    return server._thread_executor


def is_gui_handle(obj: Any) -> bool:
    """Whether `obj` is one of viser's GUI handles (they keep their state in `_impl`), not one
    of FlapLab's own dataclasses of handles."""
    return hasattr(obj, "_impl")


def handle_state(handle: Any) -> Any:
    """A GUI handle's whole stored state (`.uuid`, `.value`, `.props`, `.removed`,
    `.is_button`, `.gui_api`, `.update_cb`)."""
    return handle._impl


def incoming_handlers(server: viser.ViserServer) -> dict[type, list[Callable[..., Any]]]:
    """The server's live table message class -> handlers of browser messages (removing a
    class's entry makes viser ignore that message)."""
    return server._websock_server._incoming_handlers


def websock_server(server: viser.ViserServer) -> Any:
    """The server's websocket layer (`viser.infra.WebsockServer`): its loop, thread, buffers
    and its own connect callbacks (`on_client_connect(cb)`, cb(connection) in the loop,
    before the page is sent anything; `connection.get_message_buffer()`)."""
    return server._websock_server


def event_loop_of(server: viser.ViserServer) -> tuple[Any, int | None]:
    """(asyncio loop, its thread's id) of the server's websocket layer."""
    infra = websock_server(server)
    thread = getattr(infra, "_server_thread", None)
    return infra._background_event_loop, getattr(thread, "ident", None)


def broadcast_buffer(server: viser.ViserServer) -> Any:
    """The buffer of messages to every page (an `AsyncMessageBuffer`)."""
    return websock_server(server)._broadcast_buffer


#: The `asyncio.Event`s of a message buffer that viser sets from the queuing thread.
BUFFER_EVENTS = ("message_event", "flush_event")


def buffer_position(buffer: Any) -> int:
    """The id the buffer gives its next message."""
    return buffer.message_counter


def page_cursors(buffer: Any) -> list[int]:
    """The id of the last message each page has taken from the buffer."""
    return list(buffer.generator_cursors.values())


def replace_share_tunnel(cls: type) -> None:
    """Make every ViserServer of the process build `cls` instead of viser's share tunnel
    (`viser._viser.ViserTunnel`, looked up when a share URL is requested)."""
    import viser._viser as viser_module

    viser_module.ViserTunnel = cls      # type: ignore[attr-defined,misc]


# --- websockets (16.1.1; the asyncio package exists from 13.0) -------------------------------

#: viser 1.1.1 builds its listener with this module's `serve(handler, host, port,
#: process_request=...)`, looked up on the module at call time, in its own thread.
WEBSOCKETS_SERVER_MODULE = _ws_server


@contextlib.contextmanager
def swapped_listener(make: Callable[[Callable[..., Any]], Callable[..., Any]]) -> Iterator[None]:
    """While active, `websockets.asyncio.server.serve` is `make(original_serve)` (callers hold
    a lock across one viser construction; app/guarded_viser.py)."""
    original = _ws_server.serve
    _ws_server.serve = make(original)
    try:
        yield
    finally:
        _ws_server.serve = original


# --- uvicorn (0.58.0) ------------------------------------------------------------------------

#: uvicorn's h11 HTTP/1.1 protocol, subclassed by app/web/limits.py's TimedH11Protocol, which
#: relies on these attributes of an instance and these methods of the class.
H11_PROTOCOL_ATTRIBUTES = ("conn", "transport", "loop")
H11_PROTOCOL_METHODS = ("connection_made", "data_received", "connection_lost")


def set_config_extra(config: uvicorn.Config, name: str, value: Any) -> None:
    """Carry one FlapLab setting on a `uvicorn.Config` (the protocol is built from it)."""
    setattr(config, name, value)


__all__ = [
    "BUFFER_EVENTS", "CLIENT_PAGE_ICON_PATTERN", "CLIENT_PAGE_TITLE", "GuiUpdateMessage",
    "H11Protocol", "H11_PROTOCOL_ATTRIBUTES", "H11_PROTOCOL_METHODS", "SUBPROTOCOL_PREFIX",
    "SetSceneNodeVisibilityMessage", "UVICORN_CHECKED", "VISER_CHECKED", "WEBSOCKETS_CHECKED",
    "WEBSOCKETS_SERVER_MODULE", "broadcast_buffer", "buffer_position", "client_page_path",
    "event_loop_of", "gui_interface", "gui_update_handler", "handle_gui_api", "handle_props",
    "handle_state", "handle_uuid", "handle_value", "incoming_handlers",
    "input_handles_by_uuid", "is_gui_handle", "message_class", "page_cursors",
    "queue_prop_update", "replace_share_tunnel", "send_to_all", "send_to_client",
    "set_config_extra", "stores_prop", "subprotocol", "swapped_listener", "thread_executor",
    "websock_server",
]
