"""`Panel`: one tab of the viewer's left panel, told of every new design (the update fan-out).

The viewer keeps a list of panels and, for each published snapshot, calls `on_snapshot` on
every one (outside the room's lock, newest snapshot only), `on_frame` for each animation
frame and `on_visible` whenever the number of browsers showing the panel's tab goes between
zero and some (`app.viewer.tabs`). Wiring one more panel into the viewer is one entry in
`app.viewer.viewer.PANELS`: the viewer adds a tab titled `name` (with the class attribute
`icon`, a `viser.Icon`, if it has one) to the left panel, builds the panel with
`SomePanel(server, tab, room)`, and calls its `stop()` (if it has one) when it stops.

    class NotesPanel:
        name = "Notes"
        def __init__(self, server, tab, room):
            with tab:
                self.text = server.gui.add_markdown("")
        def on_snapshot(self, snap): self.text.content = str(snap.design.crank_radius_mm)
        def on_visible(self, visible): pass
        def on_frame(self, crank_rad): pass
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:                      # only for the annotations: no import cycle at run time
    import viser

    from ..rooms import Room, Snapshot


@runtime_checkable
class Panel(Protocol):
    """What the viewer needs of a tab it fans updates out to."""

    name: str                       # the tab's title

    def on_snapshot(self, snap: Snapshot) -> None:
        """A new design was published: called outside the room's lock, newest only; must be
        cheap, or hand heavy work to a newest-wins background job (`app.viewer.jobs.LatestJob`)."""

    def on_visible(self, visible: bool) -> None:
        """Whether at least one browser of the room shows this panel's tab; a hidden panel
        does no work until it is shown again (then it catches up with the newest snapshot)."""

    def on_frame(self, crank_rad: float) -> None:
        """The animation's crank angle (rad); may do nothing."""


class WhileShown:
    """The Panel protocol's bookkeeping for a panel that works only while shown: it keeps the
    newest snapshot (`latest`) and whether its tab is shown (`shown`), and calls
    `catch_up()` after either changes; `catch_up` does the work if it is wanted now."""

    latest: Snapshot
    shown = False

    def on_snapshot(self, snap: Snapshot) -> None:
        self.latest = snap
        self.catch_up()

    def on_visible(self, visible: bool) -> None:
        self.shown = visible
        self.catch_up()

    def on_frame(self, crank_rad: float) -> None:
        pass

    def catch_up(self) -> None:
        """Bring the panel up to `latest` if it is wanted (subclasses)."""


class PanelFactory(Protocol):
    """How a panel is built: with the viser server, the tab it fills and the room."""

    def __call__(self, server: viser.ViserServer, tab: viser.GuiTabHandle,
                 room: Room) -> Panel: ...


__all__ = ["Panel", "PanelFactory", "WhileShown"]
