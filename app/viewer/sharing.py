"""Share and export: the two links, the downloads, and the pinned reference to compare with."""

from __future__ import annotations

import viser

from ..export.share import share_path
from ..kinematics import Cycle, Design, DesignError
from .compare import chart_data, chart_series, compare_markdown
from .downloads import DOWNLOADS
from .plots import PLOTS
from .strokeplane import stroke_plane_html
from .updates import assign_series

NOTIFY_SECONDS = 8.0


class Sharing:
    """The viewer's links, downloads and reference (a part of `app.viewer.Viewer`)."""

    def share_link(self, design: Design | None = None) -> str:
        """The link that opens `design` (default: the room's); absolute with public_url."""
        path = share_path(design or self.room.design)
        return self.public_url.rstrip("/") + path if self.public_url else path

    def download(self, kind: str) -> tuple[str, bytes]:
        """(file name, content) of download `kind` (see `DOWNLOADS`) of the design shown."""
        spec, crank_deg, cycle = DOWNLOADS[kind], self.crank_deg(), self.scene.cycle
        return spec.name(cycle.design, crank_deg), spec.content(cycle, crank_deg,
                                                                self._recorder)

    def send_download(self, kind: str, client: viser.ClientHandle | None) -> None:
        """Send download `kind` to the browser that asked (nothing without one)."""
        if client is None:
            return
        try:
            name, data = self.download(kind)
        except DesignError as err:       # e.g. a failing design has no posed export
            client.add_notification(f"No {DOWNLOADS[kind].label} ({err.reason})",
                                    err.message, color="red",
                                    auto_close_seconds=NOTIFY_SECONDS)
            return
        client.send_file_download(name, data, save_immediately=True)

    def _show_link(self) -> None:
        """The link fields show the room's address and the shown design's link (edits to
        them are put back)."""
        self.gui.share.link.value = self.share_link(self.scene.cycle.design)
        self.gui.share.invite.value = self.invite_link

    # compare
    def pin_reference(self) -> None:
        """Keep the design shown now as the reference the plots, trail and readouts compare to."""
        with self._apply_lock:
            self._set_reference(self.scene.cycle)

    def clear_reference(self) -> None:
        with self._apply_lock:
            self._set_reference(None)

    def _set_reference(self, reference: Cycle | None) -> None:
        g, cycle = self.gui, self.scene.cycle
        self.reference = reference
        with self.server.atomic():
            for key, spec in PLOTS.items():
                g.plots[key].series = chart_series(spec, reference is not None)
                assign_series(g.plots[key], "data", chart_data(spec, cycle, reference))
            self.scene.set_reference(reference)
            g.compare.diffs.content = compare_markdown(cycle, reference)
            g.compare.clear.disabled = reference is None
            g.stroke_plane.content = stroke_plane_html(cycle, reference)
        self.server.flush()
