"""What FlapLab takes from viser, uvicorn and websockets beyond their public APIs (inventory).

Checked on: viser 1.1.1 (pinned `>=1.1.1,<1.2`), uvicorn 0.58.0 (asked for `>=0.27`, no upper
bound), websockets 16.1.1 (asked for `>=12`, but `websockets.asyncio` exists from 13.0), h11
0.16.0, msgspec 0.23.0. This module holds only the list so far (issue 19, item 4): nothing is
migrated here yet, and every use below still lives where it is named. The aim is one module
that wraps each of them, so a viser, uvicorn or websockets upgrade is checked in one place.

viser, private names (about 35 uses in 8 modules):

- `viser._messages` (the wire's message classes):
  app/viewer/scene.py:24 (`SetSceneNodeVisibilityMessage`, built by hand at 209),
  app/viewer/gui.py:22 and app/viewer/inbound.py:38 (`GuiUpdateMessage`),
  app/web/viser_wire.py:175-177 (`_messages.Message._subclass_from_type_string()`, the
  type-name -> class table the review proxy screens browser frames against).
- A client's queue, `client._websock_connection.queue_message(...)` (send to one browser):
  app/viewer/scene.py:211, app/viewer/gui.py:207.
- The GUI's queue and handlers, `server.gui._websock_interface` (`queue_message`,
  `register_handler` / `unregister_handler`) and `server.gui._handle_gui_updates` (viser's own
  handler, wrapped by the inbound guard): app/viewer/gui.py:205 (via `handle._impl.gui_api`),
  app/viewer/inbound.py:78-79.
- `server.gui._gui_input_handle_from_uuid` (uuid -> handle): app/viewer/inbound.py:136, 140;
  app/viewer/viewer.py:490.
- `server._thread_executor` (run a refusal off the event loop): app/viewer/inbound.py:150.
- A handle's state, `handle._impl` (`.uuid`, `.value`, `.props`, `.gui_api`):
  app/viewer/gui.py:202; app/viewer/inbound.py:87, 96, 108, 155, 156, 208;
  app/viewer/viewer.py:398, 404, 405, 411, 416; app/viewer/panels.py:119;
  app/viewer/explore.py:212, 221; app/viewer/updates.py:46, 65.
- `handle._prop_hints` and `handle._queue_update(name, value)` (store and send one property
  without viser's equality check): app/viewer/updates.py:45, 47, 66.
- Not names but internals all the same: the client page's path inside the package,
  `viser/client/build/index.html` (app/web/pages.py:63), its `<title>Viser</title>` and icon
  link (replaced there); the `viser-v<version>` websocket subprotocol (app/web/proxy.py:419);
  the wire format itself, msgpack maps with a "type" field, zstd-framed server -> browser
  (app/web/viser_wire.py, read with msgspec); and that `ViserServer.__init__` builds its
  listener with `websockets.asyncio.server.serve(handler, host, port, process_request=...)`
  in its own thread while the constructor waits (app/guarded_viser.py:105-117 swaps that
  function for one construction, under a lock).

uvicorn, private classes:

- `uvicorn.protocols.http.h11_impl.H11Protocol`, subclassed as `TimedH11Protocol`
  (app/web/limits.py:26, 63), which relies on its attributes `conn` (the h11 connection),
  `transport`, `loop` and on `connection_made` / `data_received` / `connection_lost`; and an
  extra attribute set on `uvicorn.Config` (`config.header_timeout_s`, app/web/limits.py:59),
  read back by that subclass.

websockets:

- `websockets.asyncio.server.serve` replaced on the module (above) and
  `websockets.asyncio.client.ClientConnection`, `unix_connect` (app/guarded_viser.py:39-40,
  app/web/proxy.py:40): public, but only from websockets 13.0 (the `asyncio` package), so the
  pin `websockets>=12` is too low.

Tests and benchmarks use the same internals (viser `_messages`, `_websock_*`, `_impl`,
`H11Protocol`) in about 23 files, tests/web_helpers.py the most; they are not listed here.
"""
