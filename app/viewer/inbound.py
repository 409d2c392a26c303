"""Browsers' widget changes, checked before viser applies them and counted until handled.

viser handles a browser's `GuiUpdateMessage` by setting the handle's value, re-broadcasting it
to every *other* browser, and running the callbacks in a thread pool. For a design tool that
goes wrong twice:

1. A value the widget cannot hold (text for a slider, an unknown preset, 1e9 on a slider
   whose range ends at 5) is applied and shown to every browser (at the slider's end) before
   any callback can refuse it, and a text value for a slider ends in a traceback in viser's
   own cast. `InboundGuard` checks every value first: a refused one never reaches viser; the
   sender is told why and its widget is sent the server's value again.
2. Callbacks run out of order, so a design update for an older value can rewrite a widget
   while a newer value from a browser waits for its callback. The guard counts, per widget,
   the browser values received whose callback has not started (`pending`), so the viewer
   leaves such a widget alone; its own callback brings it in line.
3. viser echoes a browser's change to every browser but that one. A browser whose widget was
   set by someone else (another browser, the server) while its own newer value was on the
   way ends up showing the other value while the server holds its own. The guard notes such
   a browser and widget (`take_suspects`): it keeps the recent changes of every widget and
   their source, and a browser whose value arrives within `CROSSING_S` of a change it did
   not make is sent the widget again once things are quiet. A browser that alone moves a
   widget is never sent its value back (that could undo a newer step still on its way).

The guard replaces viser's handler for `GuiUpdateMessage` on the shared GUI and calls it
for every value it lets through (viser keeps its semantics: cast, broadcast, callbacks).
"""

from __future__ import annotations

import math
import threading
import time
from collections import defaultdict, deque
from collections.abc import Callable
from typing import Any

import viser

from .. import compat
from ..kinematics import DesignError

#: A pending count older than this is taken as lost (its callback never ran).
STALE_S = 2.0
#: A browser's value arriving this soon after another source changed the widget may have
#: crossed that change on the way (the browser then shows the other value).
CROSSING_S = 2.0
SERVER = -1              # the source of a change the server made
MAX_TEXT = 2000          # characters a text box accepts from a browser

#: check(handle, value) -> why the value is refused, or None.
Check = Callable[[viser.GuiInputHandle, Any], "DesignError | None"]
#: take(client, handle) -> whether it took the value viser just applied (in the event loop,
#: in order of arrival; must not wait). With a taker, values are not counted as pending
#: here: the taker knows which are still on their way.
Take = Callable[["viser.ClientHandle", viser.GuiInputHandle], bool]
#: refused(client, handle, value, err): in a pool thread, after the value was dropped.
Refused = Callable[["viser.ClientHandle | None", viser.GuiInputHandle, Any, DesignError], None]


class InboundGuard:
    """Checks browsers' GUI values for one server and counts those not yet handled.

    Args:
        server: the viser server whose shared GUI it guards.
        check: the viewer's own check of a value (e.g. a design parameter's range, with its
            sentence); the generic checks of `input_error` run after it.
        refused: told of every refused value (the viewer shows why and snaps back).
        received: called (in the event loop, must be quick) after every value, refused or
            let through.
    """

    def __init__(self, server: viser.ViserServer, check: Check, refused: Refused,
                 received: Callable[[], None] = lambda: None, take: Take | None = None):
        self._server = server
        self._gui = server.gui
        self._check, self._refused, self._received = check, refused, received
        self._take = take
        self._lock = threading.Lock()
        self._arrivals: dict[str, deque[float]] = defaultdict(deque)
        self._busy = 0          # callbacks running, refusals being told
        self._recent: dict[str, deque[tuple[float, int]]] = defaultdict(deque)  # (t, source)
        self._suspects: set[tuple[int, str]] = set()          # (client id, uuid) to resend
        interface = compat.gui_interface(self._gui)       # viser has no public hook here
        self._viser_handler = compat.gui_update_handler(self._gui)
        interface.unregister_handler(compat.GuiUpdateMessage, self._viser_handler)
        interface.register_handler(compat.GuiUpdateMessage, self._handle)

    def pending(self, handle: viser.GuiInputHandle) -> int:
        """Browser values for `handle` received and not yet taken up by its callback."""
        now = time.monotonic()
        with self._lock:
            arrivals = self._arrivals.get(compat.handle_uuid(handle))
            while arrivals and now - arrivals[0] > STALE_S:
                arrivals.popleft()
            return len(arrivals) if arrivals else 0

    def started(self, handle: viser.GuiInputHandle) -> None:
        """The callback for one browser value of `handle` starts (call it first thing, and
        `finished` when it ends)."""
        with self._lock:
            arrivals = self._arrivals.get(compat.handle_uuid(handle))
            if arrivals:
                arrivals.popleft()
            self._busy += 1

    def finished(self) -> None:
        """A callback begun with `started` has ended."""
        with self._lock:
            self._busy -= 1

    def changed(self, handle: viser.GuiInputHandle) -> None:
        """The server set `handle` to a new value (every browser is told it)."""
        self._note_change(compat.handle_uuid(handle), SERVER)

    def take_suspects(self) -> set[tuple[int, str]]:
        """(client id, widget uuid) of the browsers that may show another value than the
        server's for that widget (see 3. above); the set is emptied."""
        with self._lock:
            out, self._suspects = self._suspects, set()
        return out

    def _note_change(self, uuid: str, source: int) -> None:
        """A change of widget `uuid` by `source` (a client id, or `SERVER`); a browser's
        change that may have crossed another source's makes that browser a suspect."""
        now = time.monotonic()
        with self._lock:
            recent = self._recent[uuid]
            while recent and now - recent[0][0] > CROSSING_S:
                recent.popleft()
            if source != SERVER and any(s != source for _, s in recent):
                self._suspects.add((source, uuid))
            recent.append((now, source))

    def any_pending(self) -> bool:
        """Whether any browser value is still being handled (waiting for its callback, in
        it, or being told refused)."""
        with self._lock:
            if self._busy:
                return True
            uuids = [u for u, a in self._arrivals.items() if a]
        handles = compat.input_handles_by_uuid(self._gui)
        return any(self.pending(handles[u]) for u in uuids if u in handles)

    async def _handle(self, client_id: int, message: compat.GuiUpdateMessage) -> None:
        handle = compat.input_handles_by_uuid(self._gui).get(message.uuid)
        if handle is None or "value" not in message.updates:
            await self._viser_handler(client_id, message)
            return
        value = message.updates["value"]
        err = self._check(handle, value) or input_error(handle, value)
        client = self._server.get_clients().get(client_id)
        if err is not None:
            with self._lock:
                self._busy += 1
            compat.thread_executor(self._server).submit(self._refuse, client, handle, value, err)
            self._received()
            return
        if client is not None and _changes(handle, value):
            if self._take is None:              # counted until its callback starts
                with self._lock:
                    self._arrivals[compat.handle_uuid(handle)].append(time.monotonic())
            self._note_change(compat.handle_uuid(handle), client_id)
        await self._viser_handler(client_id, message)
        if self._take is not None and client is not None:
            self._take(client, handle)
        self._received()


    def _refuse(self, client: viser.ClientHandle | None, handle: viser.GuiInputHandle,
                value: Any, err: DesignError) -> None:
        try:
            self._refused(client, handle, value, err)
        finally:
            self.finished()


def input_error(handle: viser.GuiInputHandle, value: Any) -> DesignError | None:
    """Why a widget cannot hold `value` at all, whatever it controls (None if it can)."""
    name = getattr(handle, "label", "value")
    if isinstance(handle, viser.GuiButtonHandle):
        return None
    if isinstance(handle, (viser.GuiSliderHandle, viser.GuiNumberHandle)):
        return _number_error(name, value, handle.min, handle.max)
    if isinstance(handle, viser.GuiDropdownHandle):
        if not isinstance(value, str) or value not in handle.options:
            return DesignError("invalid-parameter", f"The {name} box has no option "
                               f"{_shown(value)}.")
        return None
    if isinstance(handle, viser.GuiCheckboxHandle) and not isinstance(value, bool):
        return DesignError("invalid-parameter", f"{name} must be ticked or not, not "
                           f"{_shown(value)}.")
    if isinstance(handle, viser.GuiTextHandle) and (not isinstance(value, str)
                                                   or len(value) > MAX_TEXT):
        return DesignError("invalid-parameter", f"The {name} takes text of at most "
                               f"{MAX_TEXT} characters.")
    return None


def _number_error(name: str, value: Any, low: float | None, high: float | None
                  ) -> DesignError | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        return DesignError("invalid-parameter", f"The {name} must be a finite number, not "
                           f"{_shown(value)}.")
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = " to ".join(f"{b:g}" for b in (low, high) if b is not None)
        side = "from " if low is not None and high is not None else (
            "at least " if low is not None else "at most ")
        return DesignError("invalid-parameter", f"The {name} must be {side}{bounds}, not "
                           f"{value:g}.")
    return None


def _changes(handle: viser.GuiInputHandle, value: Any) -> bool:
    """Whether viser will count `value` as a change of `handle` (and so run its callbacks)."""
    current = compat.handle_value(handle)
    try:
        return type(current)(value) != current
    except (TypeError, ValueError):
        return False


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
