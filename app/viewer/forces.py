"""The Forces panel: will it fly? Lift, motor torque and power over the cycle, what it would
take to hover, and force arrows in the scene.

`add_forces` builds the tab's widgets (a `ForcesHandles`); `ForcesPanel` fills them from the
`ForceCycle` of every accepted design (`forces_of(cycle)`, a few ms, in the background while
someone looks: `LatestJob`, the newest design wins), works out the hover frequency and
amplitude after it (never in a GUI callback, a quarter second after the last change), and
poses the arrows of the four joint reactions and of the lift at the shown crank angle. It is
a `Panel` (`app.viewer.panel`): the viewer calls `on_snapshot`, `on_visible`, `on_frame`
and `stop`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser

from ..forces import JOINTS, ForceCycle, forces_of
from ..forces.synthesis import synthesize_lift
from ..kinematics import Cycle, Design, DesignError, joint_axes
from ..rooms import Room
from .forcetext import FORCE_PLOTS, PENDING, arrow_note, figures, headline, validity
from .jobs import LatestJob
from .panel import WhileShown
from .scene import AXIS_COLORS
from .updates import assign, assign_array, assign_series

PLOT_HEIGHT = 230             # room for the rotated axis title and several ticks
HOVER_DELAY_S = 0.25           # the hover synthesis waits this long for a newer design
ARROW_MM = 10.0                # the length the arrow note speaks of
ARROW_MAX_MM = 20.0            # the longest arrow of a cycle is at most this long
LIFT_COLOR = (40, 120, 230)
ARROW_COLORS = np.array([AXIS_COLORS[j] for j in JOINTS] + [LIFT_COLOR], dtype=np.uint8)
ARROWS_HINT = ("Draw the force each joint's first body exerts on its second (ground on crank, "
               "crank on rod, rod on frame, ground on frame) at the joint, and the lift at "
               "the wing's centre of pressure, at the crank angle shown.")


@dataclass
class ForcesHandles:
    """The Forces tab's widgets."""

    headline: viser.GuiMarkdownHandle
    show_arrows: viser.GuiCheckboxHandle
    arrow_note: viser.GuiMarkdownHandle
    plots: dict[str, viser.GuiUplotHandle]
    figures: viser.GuiMarkdownHandle
    validity: viser.GuiMarkdownHandle


def add_forces(gui: viser.GuiApi) -> ForcesHandles:
    """The tab's widgets, in the current container: headline, arrows toggle, three charts,
    the figures and the validity note."""
    head = gui.add_markdown(PENDING)
    show = gui.add_checkbox("Show force arrows", False, hint=ARROWS_HINT)
    note = gui.add_markdown("")
    plots = {key: gui.add_uplot(
        tuple(np.zeros(2) for _ in spec.series), spec.series, title=spec.title,
        axes=spec.axes, scales={"x": {"time": False}}, height=PLOT_HEIGHT,
        legend={"show": True}) for key, spec in FORCE_PLOTS.items()}
    return ForcesHandles(head, show, note, plots, gui.add_markdown(""), gui.add_markdown(""))


def nice_ceil(x: float) -> float:
    """The smallest of 1, 2, 5 x 10^k at least x (> 0)."""
    k = math.floor(math.log10(x))
    for step in (1.0, 2.0, 5.0, 10.0):
        if step * 10.0**k >= x * (1 - 1e-12):
            return step * 10.0**k
    return 10.0 ** (k + 1)       # pragma: no cover (the loop always returns)


def arrow_scales(f: ForceCycle) -> tuple[float, float]:
    """(joint reactions, lift) arrow scales in mm per N: a round number of mN per ARROW_MM,
    so that the longest arrow of the cycle is at most ARROW_MAX_MM."""
    joint_max = max(float(np.linalg.norm(f.reactions[j].force_n, axis=1).max()) for j in JOINTS)
    lift_max = float(np.abs(f.lift_n).max())

    def scale(top: float) -> float:
        per_arrow = nice_ceil(max(top, 1e-12) * ARROW_MM / ARROW_MAX_MM)   # N per ARROW_MM
        return ARROW_MM / per_arrow

    return scale(joint_max), scale(lift_max)


def arrow_table(f: ForceCycle, scales: tuple[float, float]) -> np.ndarray:
    """Arrow start and end points (N, 5, 2, 3) mm: the four joints' reaction forces at their
    points, then the lift at the wing's centre of pressure."""
    joints, lift = scales
    u3 = joint_axes(f.design)["c3"].direction
    starts = [f.reactions[j].point_mm for j in JOINTS] + [f.lift_point_mm]
    vectors = [joints * f.reactions[j].force_n for j in JOINTS] \
        + [lift * f.lift_n[:, None] * u3]
    start, vec = np.stack(starts, axis=1), np.stack(vectors, axis=1)
    # An arrow must not have zero length (a still wing at the reversals): a hair along z.
    tiny = np.linalg.norm(vec, axis=-1, keepdims=True) < 1e-4
    vec = np.where(tiny, np.array([0.0, 0.0, 1e-4]), vec)
    return np.stack([start, start + vec], axis=2)


class ForcesPanel(WhileShown):
    """The Forces tab (a `Panel`): fills the tab and the arrows from each accepted cycle.

    The forces of a cycle are worked out in the background (`LatestJob`, newest wins), only
    while some browser shows the tab or the arrows are ticked; the hover synthesis follows.
    """

    name = "Forces"
    icon = viser.Icon.FEATHER

    def __init__(self, server: viser.ViserServer, tab: viser.GuiTabHandle, room: Room):
        self._server = server
        with tab:
            self.h = handles = add_forces(server.gui)
        self.forces: ForceCycle | None = None
        self.hover: tuple | DesignError | None = None       # of self.forces' design
        self._lock = threading.Lock()
        self._table: np.ndarray | None = None
        self._sample = 0
        self.latest = room.snapshot                    # the newest snapshot told
        self._asked: Cycle | None = None               # the newest cycle submitted
        self.arrows = server.scene.add_arrows(
            "/forces/arrows", np.zeros((len(ARROW_COLORS), 2, 3)) + [[0, 0, 0], [0, 0, 1e-4]],
            ARROW_COLORS, shaft_radius=0.16, head_radius=0.45, head_length=1.0, visible=False)
        self.cycle_job = LatestJob(lambda cycle, _: forces_of(cycle), self._show,
                                   name=f"flaplab-forces room {room.id}")
        self.job = LatestJob(self._hover, self._deliver,
                             name=f"flaplab-lift-synthesis room {room.id}")
        handles.show_arrows.on_update(lambda e: self.show_arrows(e.target.value))

    # the Panel protocol (with `WhileShown`)
    def on_frame(self, crank_rad: float) -> None:
        table = self._table
        n = len(table) if table is not None else self.latest.cycle.samples
        self.show_sample(int(round(crank_rad / (2.0 * math.pi) * n)) % n)

    def catch_up(self) -> None:
        """Work out the newest cycle's forces if someone looks (the tab or the arrows)."""
        wanted = self.latest.cycle
        if (self.shown or self.h.show_arrows.value) and wanted is not self._asked:
            self._asked = wanted
            self.cycle_job.submit(wanted)

    def on_cycle(self, cycle: Cycle) -> ForceCycle:
        """Show the forces of `cycle` now, in this thread (tests and benchmarks)."""
        f = forces_of(cycle)
        self._asked = cycle
        self._show(cycle, f)
        return f

    def _show(self, cycle: Cycle, f: ForceCycle | DesignError) -> None:
        """Fill the tab with a cycle's forces (and start its hover synthesis)."""
        if not isinstance(f, ForceCycle) or cycle is not self._asked:
            return
        scales = arrow_scales(f)
        with self._lock:
            self.forces, self.hover = f, None
            self._table = arrow_table(f, scales)
        with self._server.atomic():
            for key, spec in FORCE_PLOTS.items():
                assign_series(self.h.plots[key], "data", spec.data(f))
            assign(self.h.headline, content=headline(f, None))
            assign(self.h.figures, content=figures(f))
            assign(self.h.validity, content=validity(f))
            assign(self.h.arrow_note, content=arrow_note(scales, ARROW_MM))
            self.show_sample(self._sample)
        self._server.flush()
        self.job.submit(f.design)

    def show_sample(self, sample: int) -> None:
        """Pose the arrows at `sample` of the shown cycle (only while they are shown)."""
        self._sample = sample
        table = self._table
        if table is None or not self.h.show_arrows.value:
            return
        assign_array(self.arrows, "points", table[sample % len(table)])

    def show_arrows(self, visible: bool) -> None:
        self.arrows.visible = visible
        self.catch_up()
        self.show_sample(self._sample)
        self._server.flush()

    def wait_idle(self, timeout: float) -> bool:
        """Wait until the forces and the hover synthesis of the shown design are on screen."""
        return self.cycle_job.wait_idle(timeout) and self.job.wait_idle(timeout)

    def stop(self) -> None:
        self.cycle_job.stop()
        self.job.stop()

    # background: what it would take to hover
    @staticmethod
    def _hover(design: Design, check: Callable[[], None]) -> tuple:
        # A slider drag proposes many designs: wait (without the GIL) so that only the last
        # is worked out, and the update that asked for it finishes first.
        time.sleep(HOVER_DELAY_S)
        check()
        by_hz = synthesize_lift(design, 1.0, "crank_hz")
        check()
        try:
            by_amplitude = synthesize_lift(design, 1.0, "rod_length_mm")
        except DesignError as err:
            by_amplitude = err
        return by_hz, by_amplitude

    def _deliver(self, design: Design, result: tuple | DesignError) -> None:
        with self._lock:
            f = self.forces
            if f is None or f.design != design:
                return
            self.hover = result
        self.h.headline.content = headline(f, result)
        self._server.flush()
