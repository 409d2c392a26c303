"""The Forces panel: will it fly? Lift, motor torque and power over the cycle, what it would
take to hover, and force arrows in the scene.

`add_forces` builds the tab's widgets (a `ForcesHandles`); `ForcesPanel` fills them from the
`ForceCycle` of every accepted design (`forces_of(cycle)`, a few ms, in the update), works out
the hover frequency and amplitude in the background (`LatestJob`: the newest design wins,
never in a GUI callback, a quarter second after the last change), and poses the arrows of
the four joint reactions and of the lift at the shown crank angle. The viewer calls
`on_cycle`, `show_sample` and `stop`; nothing else.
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
from .forcetext import FORCE_PLOTS, PENDING, arrow_note, figures, headline, validity
from .jobs import LatestJob
from .scene import AXIS_COLORS
from .updates import assign, assign_series

PLOT_HEIGHT = 170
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


class ForcesPanel:
    """Fills the Forces tab and the arrows from each accepted cycle."""

    def __init__(self, handles: ForcesHandles, server: viser.ViserServer,
                 flush: Callable[[], None] | None = None):
        self.h, self._server = handles, server
        self._flush = flush or server.flush
        self.forces: ForceCycle | None = None
        self.hover: tuple | DesignError | None = None       # of self.forces' design
        self._lock = threading.Lock()
        self._table: np.ndarray | None = None
        self._sample = 0
        self.arrows = server.scene.add_arrows(
            "/forces/arrows", np.zeros((len(ARROW_COLORS), 2, 3)) + [[0, 0, 0], [0, 0, 1e-4]],
            ARROW_COLORS, shaft_radius=0.16, head_radius=0.45, head_length=1.0, visible=False)
        self.job = LatestJob(self._hover, self._deliver, name="flaplab-lift-synthesis")
        handles.show_arrows.on_update(lambda e: self.show_arrows(e.target.value))

    def on_cycle(self, cycle: Cycle) -> ForceCycle:
        """Show the forces of a newly accepted cycle (and start its hover synthesis)."""
        f = forces_of(cycle)
        scales = arrow_scales(f)
        with self._lock:
            self.forces, self.hover = f, None
            self._table = arrow_table(f, scales)
        for key, spec in FORCE_PLOTS.items():
            assign_series(self.h.plots[key], "data", spec.data(f))
        assign(self.h.headline, content=headline(f, None))
        assign(self.h.figures, content=figures(f))
        assign(self.h.validity, content=validity(f))
        assign(self.h.arrow_note, content=arrow_note(scales, ARROW_MM))
        self.show_sample(self._sample)
        self.job.submit(f.design)
        return f

    def show_sample(self, sample: int) -> None:
        """Pose the arrows at `sample` of the shown cycle (only while they are shown)."""
        self._sample = sample
        table = self._table
        if table is None or not self.h.show_arrows.value:
            return
        self.arrows.points = table[sample % len(table)]

    def show_arrows(self, visible: bool) -> None:
        self.arrows.visible = visible
        self.show_sample(self._sample)
        self._flush()

    def wait_idle(self, timeout: float) -> bool:
        """Wait until the hover synthesis of the shown design is on screen."""
        return self.job.wait_idle(timeout)

    def stop(self) -> None:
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
        self._flush()
