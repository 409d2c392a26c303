"""Refusals and settling: a value the viewer refuses is told and put back; after a burst of
browser changes, every widget a browser may show wrongly is sent to it again.

- A value no widget can hold is refused before viser applies it (`InboundGuard`); a value
  the design rejects snaps its widget back at once, in every browser including the sender's
  (viser echoes a change to the others only). Either way the status banner says what was
  tried and why, until the next change.
- After every burst of browser changes, once they have all been handled (the room has solved
  and drawn them) and a moment has passed, a widget is sent again to each browser that may
  show another value (see `app.viewer.inbound`), so every browser ends on the design.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import viser

from .. import compat
from ..export.names import design_label
from ..kinematics import DesignError
from .gui import preset_from_gui, resend_value, widget_error
from .text import rejection, tried_words
from .updates import assign

SETTLE_S = 0.5                # quiet time after browser changes before every widget is resent
SETTLE_POLL_S = 0.02
SETTLE_MAX_WAIT_S = 3.0
NOTIFY_SECONDS = 8.0


class Refusals:
    """The viewer's refusals and settling (a part of `app.viewer.Viewer`)."""

    def _check_input(self, handle: viser.GuiInputHandle, value: Any) -> DesignError | None:
        """The design's own check of a browser value for one of its widgets."""
        name = self._param_names.get(compat.handle_uuid(handle))
        if name is not None:
            return widget_error(name, value)
        if handle is self.gui.preset:
            try:
                preset_from_gui(value)
            except DesignError as err:
                return err
        return None

    def _refused(self, client: viser.ClientHandle | None, handle: viser.GuiInputHandle,
                 value: Any, err: DesignError) -> None:
        """A browser value the guard dropped: say why, and send that browser the value."""
        name = self._param_names.get(compat.handle_uuid(handle))
        if name is not None or handle is self.gui.preset:
            tried = tried_words(name, value) if name else f"preset {value!r}"
            self._refuse(tried, err, client, handle)
            return
        if client is not None:
            resend_value(handle, client)
            client.flush()
            client.add_notification(f"Refused: {handle.label}", err.message, color="red",
                                    auto_close_seconds=NOTIFY_SECONDS)

    def _refuse(self, tried: str, err: DesignError, client: viser.ClientHandle | None,
                handle: viser.GuiInputHandle | None = None) -> None:
        """A refused change: the banner says so until the next change, the widget (if any)
        snaps back in every browser, the sender gets a toast."""
        with self._apply_lock:
            self._refusal = rejection(err, tried, design_label(self.scene.cycle.design))
            assign(self.gui.status, content=self._refusal)
            if handle is not None:
                self._snap_back(handle)
        self.server.flush()
        if client is not None:
            client.add_notification(f"Refused: {tried}", err.message, color="red",
                                    auto_close_seconds=NOTIFY_SECONDS)

    def _snap_back(self, handle: viser.GuiInputHandle) -> None:
        """Put a design widget back on the room's design, in every browser, unless a newer
        browser value for it is still on its way (its own change will)."""
        with self._apply_lock:
            if self._waits(handle):
                return
            self._sync_inputs(self.scene.cycle.design)
            resend_value(handle)
            self.guard.changed(handle)

    def _settle_when_quiet(self, _: float, check: Callable[[], None]) -> None:
        """Once browser changes stop (and are all handled), send every widget again."""
        quiet_since, waited = time.monotonic(), 0.0
        while waited < SETTLE_MAX_WAIT_S:
            check()                               # a newer change restarts the wait
            if self._stop.is_set():
                return
            if (time.monotonic() - quiet_since >= self.settle_s
                    and not self.guard.any_pending() and not self.room.busy()):
                break
            time.sleep(SETTLE_POLL_S)
            waited += SETTLE_POLL_S
        self._resend_to_suspects()

    def _resend_to_suspects(self) -> None:
        """Send each widget a browser may show wrongly to that browser (its server value)."""
        clients = self.server.get_clients()
        handles = compat.input_handles_by_uuid(self.server.gui)
        with self._apply_lock:
            for client_id, uuid in self.guard.take_suspects():
                if client_id in clients and uuid in handles:
                    resend_value(handles[uuid], clients[client_id])
        for client in clients.values():
            client.flush()

    def _settled(self, received_at: float, _: None) -> None:
        self.settled_at = max(self.settled_at, received_at)
