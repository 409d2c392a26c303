"""Playback: the crank turning on screen, scrubbing, and the animation thread.

The animation thread advances the crank at crank_hz / slowdown and poses the three moving
bodies (and tells each panel the angle, `Panel.on_frame`). It never dies quietly: an error
is logged with the room's id and the loop starts again. viser's asyncio events are set on
viser's own loop thread (`app.viewer.loopsafe`). A frame waits while a design update is
being drawn (slider updates overtake frames) and no frame is made while nobody watches.
Frames go out no faster than the slowest page takes them: a frame is skipped while any
page's socket still holds an unsent one (viser keeps only the newest pose per node, so
the newest pose wins).
"""

from __future__ import annotations

import logging
import math
import time

from .. import compat
from .gui import slowdown_factor
from .text import speed_note
from .updates import assign

FPS = 30.0                    # animation frames per second sent to the browsers (at most)
FOLLOW_S = 0.25               # the crank-angle box follows the animation this often
RESTART_S = 0.5               # after an error, the animation starts again this much later
log = logging.getLogger(__name__)


class Playback:
    """The viewer's playback (a part of `app.viewer.Viewer`)."""

    def set_playing(self, playing: bool) -> None:
        """Play or pause; the crank-angle slider scrubs only while paused."""
        self.gui.crank_angle.disabled = playing
        if not playing:
            self._show_crank_angle()
            self._tell_frame()

    def scrub(self, angle_deg: float) -> None:
        """Show crank angle `angle_deg` (ignored while playing or while we set the box)."""
        if self.gui.playing.value or getattr(self._syncing, "active", False):
            return
        self._phase = (angle_deg / 360.0) % 1.0
        self._show_sample()

    def crank_deg(self) -> float:
        """The crank angle on screen (deg), at a sample of the shown cycle."""
        return float(self.scene.cycle.crank_deg[self._sample()])

    def slowdown(self) -> float:
        """The slow-motion factor of the playback (the slider holds its log10)."""
        return slowdown_factor(self.gui.slowdown.value)

    def _show_speed_note(self) -> None:
        assign(self.gui.speed_note, content=speed_note(self.scene.cycle.design,
                                                       self.slowdown()))

    def _show_crank_angle(self) -> None:
        """The crank-angle box shows the angle on screen (set by us: no scrub)."""
        self._syncing.active = True
        try:
            assign(self.gui.crank_angle, value=float(round(self._phase * 360.0) % 360))
        finally:
            self._syncing.active = False

    def _sample(self) -> int:
        return int(round(self._phase * self.scene.cycle.samples)) % self.scene.cycle.samples

    def _show_sample(self, flush: bool = True) -> None:
        """Pose the bodies at the crank angle shown and tell the panels (the scene's flush
        sends both; without `flush`, the caller's does)."""
        self._tell_frame()
        self.scene.show_sample(self._sample(), flush)

    def _tell_frame(self) -> None:
        crank_rad = math.radians(self.crank_deg())
        for panel in self.panels:
            panel.on_frame(crank_rad)

    def _animate(self) -> None:
        """The animation thread: the loop below, started again (logged) after any error."""
        while not self._stop.is_set():
            try:
                self._animation_loop()
            except Exception:
                log.exception("room %s: the animation failed; it starts again in %.1f s",
                              self.room.id, RESTART_S)
                self._stop.wait(RESTART_S)

    def _animation_loop(self) -> None:
        """Advance the crank, pose the bodies, and now and then show the angle in its box."""
        period = 1.0 / FPS
        last = shown = time.perf_counter()
        while not self._stop.wait(max(0.0, period - (time.perf_counter() - last))):
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            if not (self.gui.playing.value and self.server.get_clients()):   # nobody: no work
                continue
            turns_per_s = self.scene.cycle.design.crank_hz / self.slowdown()
            self._phase = (self._phase + dt * turns_per_s) % 1.0
            if self.room.busy() or self._pages_behind():      # updates overtake frames
                continue
            self._show_sample()
            self._frame_mark = compat.buffer_position(compat.broadcast_buffer(self.server)) - 1
            if now - shown >= FOLLOW_S:
                shown = now
                self._show_crank_angle()

    def _pages_behind(self) -> bool:
        """Whether some page has not yet taken the previous frame from the server (viser
        1.1.1: each page's cursor in the broadcast buffer; a page whose socket is full, its
        browser busy drawing, stops taking messages)."""
        buffer = compat.broadcast_buffer(self.server)
        return any(c < self._frame_mark for c in compat.page_cursors(buffer))
