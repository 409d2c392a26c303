"""The Map and Analysis tabs as `Panel`s (the Forces tab is one itself: `app.viewer.forces`).

Each builds its widgets in the tab it is given, wires them, and follows the room's newest
snapshot only while some browser shows its tab (`on_visible`); shown again, it catches up.
The Jacobian is evaluated when the crank angle rests: every frame asks for it, a newer one
supersedes the request, so while the animation plays nothing is computed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import viser

from ..kinematics import Design
from ..kinematics.analysis import jacobian_at
from ..rooms import Room, Snapshot
from .analysis import jacobian_markdown
from .explore import MapPanel, SynthesisPanel
from .gui import label
from .jobs import LatestJob
from .panel import WhileShown
from .panels import add_jacobian, add_map, add_synthesis

JACOBIAN_REST_S = 0.3       # the crank angle rests this long before the Jacobian is evaluated


class MapTab(WhileShown):
    """The sweep map (`MapPanel`); a click's pick is wired by the viewer (it refuses)."""

    name = "Map"
    icon = viser.Icon.GRID_DOTS

    def __init__(self, server: viser.ViserServer, tab: viser.GuiTabHandle, room: Room):
        with tab:
            self.h = m = add_map(server.gui, label)
        self.panel = panel = MapPanel(m, room, label, server.flush)
        self.latest = room.snapshot
        self._drawn: Design | None = None
        for axis in (m.x, m.y):
            axis.param.on_update(lambda e, a=axis: panel.reset_axis(a))
        m.quantity.on_update(lambda e: panel.redraw())
        m.compute.on_click(lambda e: panel.compute())
        m.live.on_update(lambda e: panel.set_live(e.target.value))

    def catch_up(self) -> None:
        design = self.latest.design
        if self.shown and design is not self._drawn:
            self._drawn = design
            self.panel.on_design(design)

    def stop(self) -> None:
        self.panel.stop()


class AnalysisTab:
    """Synthesis (a proposal for a target amplitude) and the Jacobian at the shown angle."""

    name = "Analysis"
    icon = viser.Icon.MATH_FUNCTION

    def __init__(self, server: viser.ViserServer, tab: viser.GuiTabHandle, room: Room):
        gui = server.gui
        with tab:
            with gui.add_folder("Synthesis: target amplitude"):
                self.synthesis_h = s = add_synthesis(gui, room.design, label)
            with gui.add_folder("Jacobian of the serial chain"):
                self.jacobian_h = add_jacobian(gui)
        self.synthesis = SynthesisPanel(s, room, label)
        self.jacobian = JacobianPanel(self.jacobian_h, server.flush, room.id)
        s.propose.on_click(lambda e: self.synthesis.propose())
        s.apply.on_click(lambda e: self.synthesis.apply())
        self._visible = False
        self._design: Design = room.design
        self._crank_deg = 0.0

    def on_snapshot(self, snap: Snapshot) -> None:
        self._design = snap.design
        self.synthesis.on_design(snap.design)
        self._ask(rest=False)

    def on_visible(self, visible: bool) -> None:
        self._visible = visible
        self._ask(rest=False)

    def on_frame(self, crank_rad: float) -> None:
        self._crank_deg = math.degrees(crank_rad) % 360.0
        self._ask(rest=True)

    def _ask(self, rest: bool) -> None:
        if self._visible:
            self.jacobian.request(self._design, self._crank_deg, rest)

    def stop(self) -> None:
        self.jacobian.stop()


class JacobianPanel:
    """The Jacobian at one crank angle, evaluated in the background when asked."""

    def __init__(self, handle, flush: Callable[[], None], room_id: str = ""):
        self.handle, self._flush = handle, flush
        self.job = LatestJob(self._compute, self._deliver,
                             name=f"flaplab-jacobian room {room_id}")
        self._asked: tuple[Design, float] | None = None
        self.evaluations = 0                  # how many were computed (not superseded)

    def request(self, design: Design, crank_deg: float, rest: bool = False) -> None:
        """Evaluate at (`design`, `crank_deg`) unless that is what is shown or queued; with
        `rest`, only once no newer request came for `JACOBIAN_REST_S`."""
        if self._asked == (design, crank_deg):
            return
        self._asked = (design, crank_deg)
        self.job.submit((design, crank_deg, rest))

    def _compute(self, request: tuple[Design, float, bool], check: Callable[[], None]):
        design, crank_deg, rest = request
        if rest:
            time.sleep(JACOBIAN_REST_S)
            check()
        self.evaluations += 1
        return jacobian_at(design, crank_deg)

    def _deliver(self, request: tuple[Design, float, bool], report) -> None:
        self.handle.content = jacobian_markdown(report, request[1])
        self._flush()     # now, not at the end of viser's send window

    def stop(self) -> None:
        self.job.stop()
