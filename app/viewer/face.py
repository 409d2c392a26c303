"""The viewer's face towards the web proxy (`app.rooms.Face`): which elements are controls,
which act for one browser only, and what a refused widget snaps back to."""

from __future__ import annotations

from typing import Any

from .. import compat
from .gui import input_handles


class ProxyFace:
    """What the proxy asks of a viewer (a part of `app.viewer.Viewer`)."""

    @property
    def notice_id(self) -> str:
        """Element id of the (hidden) notice line at the top of the panel."""
        return compat.handle_uuid(self.gui.notice)

    def control_ids(self) -> frozenset[str]:
        """Element ids of every control that changes the room: inputs and buttons, but not
        the two link fields (a read-only browser may still select and copy them) nor the
        `personal_ids`."""
        links = {compat.handle_uuid(self.gui.share.link), compat.handle_uuid(self.gui.share.invite)}
        every = frozenset(compat.handle_uuid(h) for h in input_handles(self.gui, buttons=True))
        return every - links - self.personal_ids()

    def personal_ids(self) -> frozenset[str]:
        """Element ids of the buttons that act for the pressing browser only (downloads):
        a read-only browser may press them."""
        return frozenset(compat.handle_uuid(b) for b in self.gui.share.downloads.values())

    def gui_state(self, uuid: str) -> dict[str, Any] | None:
        """{"value": v} of the input widget with this element uuid (None for a button or an
        unknown element): what a refused browser's widget must snap back to."""
        handle = next((h for h in input_handles(self.gui) if compat.handle_uuid(h) == uuid), None)
        return None if handle is None else {"value": handle.value}
