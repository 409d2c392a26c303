"""Which tabs of the left panel some browser of the room shows, so hidden panels do no work.

viser 1.1.1 does not tell the server which tab of a panel a page shows (its tab group keeps
the selection in the page). So the page tells it through a widget, as the map's click does:
each tab starts with an empty marker `<div data-flaplab-tab="<name>">`, each browser gets a
text input of its own (client-scoped, in the page but hidden by a style rule, since an
invisible viser widget is not in the page at all), and the page's script
(`app/static/viewer-tabs.js`) writes into that input the names of the tabs whose marker is
laid out (`offsetParent !== null`: a tab not shown is `display: none` or unmounted), or
nothing while the page itself is hidden (a background browser tab). viser then sends the
value as any widget change. A page that never writes (no script: a raw viser client) counts
as showing the first tab, as viser opens it.
"""

from __future__ import annotations

import html
import threading
from collections.abc import Iterable

import viser

from .. import compat
from .mapscript import hide_pick_css
from .panel import Panel

DEFAULT_SHOWN = frozenset({"Plots"})      # the tab viser opens first
MAX_REPORT = 400                          # characters of a page's report read


def tab_marker(name: str) -> str:
    """The marker a tab starts with (the page's script looks for it)."""
    return f'<div data-flaplab-tab="{html.escape(name)}"></div>'


class TabWatch:
    """Per browser, the tabs it shows; tells each panel whether any browser shows it.

    Args:
        panels: the panels (each named as its tab).
        everything: count every panel as shown (a viewer that renders for nobody: tests).
    """

    def __init__(self, panels: Iterable[Panel], everything: bool = False):
        self._panels = list(panels)
        self._lock = threading.Lock()
        self._shown: dict[int, frozenset[str]] = {}
        self._told: dict[int, bool] = {}            # id(panel) -> visibility last told
        self.everything = everything
        self._update()

    def add(self, client: viser.ClientHandle, folder: viser.GuiFolderHandle) -> None:
        """A new browser: its report input (hidden), counted as showing `DEFAULT_SHOWN`."""
        with folder:
            box = client.gui.add_text("shown tabs", "", hint="Written by the page (hidden).")
            uuid = compat.handle_uuid(box)
            client.gui.add_html(f'<span data-flaplab-tabs-input="{uuid}"></span>'
                                f"<style>{hide_pick_css(uuid)}</style>")
        box.on_update(lambda e: self.report(client.client_id, e.target.value))
        with self._lock:
            self._shown[client.client_id] = DEFAULT_SHOWN
        self._update()

    def remove(self, client_id: int) -> None:
        with self._lock:
            self._shown.pop(client_id, None)
        self._update()

    def report(self, client_id: int, text: str) -> None:
        """A page's report: the tab names it shows, comma-separated (unknown names ignored)."""
        names = frozenset(n.strip() for n in str(text)[:MAX_REPORT].split(",") if n.strip())
        with self._lock:
            if client_id not in self._shown:
                return
            self._shown[client_id] = names
        self._update()

    def shown(self) -> frozenset[str]:
        """Every tab name some browser shows."""
        with self._lock:
            return frozenset().union(*self._shown.values())

    def visible(self, panel: Panel) -> bool:
        return self.everything or panel.name in self.shown()

    def set_everything(self, everything: bool) -> None:
        self.everything = everything
        self._update()

    def _update(self) -> None:
        shown = self.shown()
        for panel in self._panels:
            visible = self.everything or panel.name in shown
            with self._lock:
                if self._told.get(id(panel)) == visible:
                    continue
                self._told[id(panel)] = visible
            panel.on_visible(visible)
