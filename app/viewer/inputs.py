"""Input sync: the design's widgets and the room, both ways, newest value first.

- A browser's value for a design widget (a parameter, the preset box) is taken in viser's
  event loop, in the order the browser sent it, right after viser applied it
  (`InboundGuard`'s `take`), and offered to the room (`Room.offer`, keyed by the widget):
  it replaces any value of that widget still waiting, and the room's worker solves and
  draws the newest. Nothing in the event loop waits for a solve.
- A value set from Python (`handle.value = x`: tests, the server itself) is proposed at
  once, in the calling thread, as before.
- Widgets are set to the room's design on every snapshot drawn; such an assignment runs the
  widget's callback at once in the same thread, which a thread-local flag turns into a
  no-op (no feedback loop). A widget whose newer value is still waiting in the room, or was
  taken into a newer snapshot than the one drawn, is left alone (`_waits`): the newer
  snapshot brings it in line, so an older design never rewrites a newer value.
- Designs that turn but fail a requirement are proposed with `require=False`: the room holds
  them, and the screen shows how they really move, with the failure drawn and told.
"""

from __future__ import annotations

from typing import Any

import viser

from .. import compat
from ..kinematics import PRESETS, Design, DesignError
from .gui import from_gui, preset_box, preset_from_gui, reset_target, to_gui, widget_error
from .text import tried_words
from .updates import assign

PRESET_KEY = ("widget", "preset")


def widget_key(name: str) -> tuple[str, str]:
    """The room's offer key of a parameter's widget."""
    return ("widget", name)


class InputSync:
    """The viewer's input sync (a part of `app.viewer.Viewer`)."""

    # browser values, in viser's event loop
    def _take(self, client: viser.ClientHandle | None, handle: viser.GuiInputHandle) -> bool:
        """Offer a browser's (checked, applied) value of a design widget to the room; False
        for any other widget (viser's callbacks handle it)."""
        name = self._param_names.get(compat.handle_uuid(handle))
        if name is not None:
            value = from_gui(name, compat.handle_value(handle))
            self.room.offer(widget_key(name), {name: value}, source="viewer", require=False,
                            done=lambda snap, err: self._offered(
                                tried_words(name, value), handle, client, err))
            return True
        if handle is not self.gui.preset:
            return False
        preset = preset_from_gui(compat.handle_value(handle))      # checked by the guard already
        design = PRESETS[preset] if preset is not None else None
        self.room.offer(PRESET_KEY, design=design, source=f"preset {preset}", require=False,
                        done=lambda snap, err: self._offered(
                            f"preset {preset}", handle, client, err, preset is not None))
        return True

    def _offered(self, tried: str, handle: viser.GuiInputHandle,
                 client: viser.ClientHandle | None, err: DesignError | None,
                 frame: bool = False) -> None:
        """An offered value was solved (in the room's worker): refused, or accepted."""
        if err is not None:
            self._refuse(tried, err, client, handle)
        elif frame and client is not None:
            self.frame_view(client)
        elif self.room.snapshot.generation <= self._applied:
            self._snap_back(handle)          # it changed nothing: the widget shows the design

    def _waits(self, handle: viser.GuiInputHandle, generation: int | None = None) -> bool:
        """Whether a newer browser value of `handle` than snapshot `generation` (default:
        the one on screen) is on its way: then the widget is left for it."""
        if self.guard.pending(handle):
            return True
        name = self._param_names.get(compat.handle_uuid(handle))
        key = widget_key(name) if name is not None else (
            PRESET_KEY if handle is self.gui.preset else None)
        return key is not None and self.room.waiting(
            key, self._applied if generation is None else generation)

    # values from Python, in the calling thread
    def propose(self, name: str, gui_value: Any, client: viser.ClientHandle | None = None
                ) -> DesignError | None:
        """Propose one parameter change from a widget now; returns the refusal, if any."""
        if getattr(self._syncing, "active", False):     # our own widget sync: no proposal
            return None
        handle = self.gui.params[name]
        err = widget_error(name, gui_value)
        if err is not None:
            self._refuse(tried_words(name, gui_value), err, client, handle)
            return err
        value = from_gui(name, gui_value)
        if getattr(self.room.design, name) == value:   # nothing changes
            self._snap_back(handle)
            return None
        _, err = self.room.try_propose(source="viewer", require=False, **{name: value})
        if err is not None:
            self._refuse(tried_words(name, value), err, client, handle)
        return err

    def pick_cell(self, text: str, client: viser.ClientHandle | None = None
                  ) -> DesignError | None:
        """Make the map cell that a click named (the map's pick input) the room's design;
        returns the refusal, if any."""
        changes = self.map_panel.pick(text)
        if changes is None:
            return None
        _, err = self.room.try_propose(source="map", require=False, **changes)
        if err is not None:
            tried = " and ".join(tried_words(n, v) for n, v in changes.items())
            self._refuse(f"the map cell {tried}", err, client)
        return err

    def load_preset(self, value: Any, client: viser.ClientHandle | None = None
                    ) -> DesignError | None:
        """Make the preset the box names the room's design; returns the refusal, if any."""
        if getattr(self._syncing, "active", False):
            return None
        try:
            name = preset_from_gui(value)
        except DesignError as err:
            self._refuse(f"preset {value!r}", err, client, self.gui.preset)
            return err
        if name is None or PRESETS[name] == self.room.design:   # nothing to load
            self._snap_back(self.gui.preset)
            return None
        _, err = self.room.try_propose(PRESETS[name], source=f"preset {name}", require=False)
        if err is not None:
            self._refuse(f"preset {name}", err, client, self.gui.preset)
        elif client is not None:
            self.frame_view(client)
        return err

    # the design -> the widgets
    def _sync_inputs(self, design: Design, generation: int | None = None) -> None:
        """Widgets follow the design of snapshot `generation` (the preset box and Reset too);
        parameters this reading ignores are disabled. A widget with a newer value on its
        way is left for it (`_waits`)."""
        g = self.gui
        active = set(design.active_parameters())
        self._syncing.active = True
        try:
            for name, handle in g.params.items():
                if not self._waits(handle, generation):
                    self._set_widget(handle, to_gui(name, getattr(design, name)))
                assign(handle, disabled=name not in active)
            value, options = preset_box(design)
            if not self._waits(g.preset, generation):
                if g.preset.options != options:
                    g.preset.options = options
                self._set_widget(g.preset, value)
            target = reset_target(design)
            assign(g.reset, label=f"Reset to {target}", disabled=PRESETS[target] == design)
        finally:
            self._syncing.active = False

    def _set_widget(self, handle: viser.GuiInputHandle, value: Any) -> None:
        """Set a widget for every browser (counted by the guard when it changes)."""
        if handle.value != value:
            handle.value = value
            self.guard.changed(handle)

