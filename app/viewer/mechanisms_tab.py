"""The Mechanisms tab: why this mechanism? The paper's R-C-C-C beside four planar mechanisms,
all sized to one target peak-to-peak with the same wing, drive and materials.

`MechanismsPanel(server, tab, room)` is a `Panel` (app/viewer/panel.py). It fills its tab with
a target box, the crank angle shown, the flap-angle and tip-speed curves of the five overlaid
(uPlot), the table, the lesson and each mechanism's law; in the scene the five move side by
side under `/compare/<mechanism>/<body>` (shown only while the tab is visible), each with its
crank circle and the crank pin's two turning points (where the wing turns back), and the
four-bar with its two toggle lines. The comparison itself (`app.comparison.table.compare`,
about a second) runs in a newest-wins background job (`LatestJob`), never in a callback;
a hidden panel computes nothing and catches up when shown. The room's own design is not
compared (the comparison is of the paper's wing and drive): `on_snapshot` only notes it.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf

from ..comparison.table import Comparison, compare
from ..comparison.text import lesson_markdown, table_markdown, teaching_markdown
from ..kinematics import DesignError
from ..kinematics.mechanisms import TITLES, four_bar
from ..kinematics.mechanisms.sizing import PROTOTYPE_PP_DEG, TARGET_RANGE_DEG
from ..meshes import part_meshes
from ..meshes.mechanisms import mechanism_parts
from .jobs import LatestJob
from .plots import BLUE, GREEN, GREY, ORANGE, PURPLE, RED
from .updates import assign

ROOT = "/compare"
ROW_ORIGIN = (0.0, -90.0, 0.0)        # mm: the row sits beside the main mechanism
SPACING_MM = 60.0
COLORS = {"rccc": RED, "four-bar": BLUE, "scotch-yoke": GREEN, "slider-crank": ORANGE,
          "slotted-lever": PURPLE}
MARK_COLORS = ((214, 40, 57), (46, 112, 222))      # crank pin at the wing's top, bottom
TOGGLE_COLOR = (236, 138, 36)
PLOT_HEIGHT = 180
MARK_Z = 3.4                          # mm: marks drawn just above the links
INTRO = ("### Why this mechanism?\nThe paper argues for its R-C-C-C in words (lighter, less "
         "complex, minimal components). Here it stands beside the four-bar crank-rocker, the "
         "Scotch yoke, the slider-crank and the slotted lever, each sized to the target "
         "peak-to-peak by one dimension, with the same 36 x 20 mm wing at 38 Hz. The scene "
         "shows the five side by side, beside the room's own mechanism (**Look at the five** "
         "brings them into view); the red and blue balls mark the crank pin where the "
         "wing turns back. Where both reach the target, the Scotch yoke's flap curve lies "
         "exactly on the R-C-C-C's: the two obey the same law.")


class MechanismsPanel:
    """The Mechanisms tab and its scene row (see the module docstring)."""

    name = "Mechanisms"

    def __init__(self, server: viser.ViserServer, tab: viser.GuiTabHandle, room: Any):
        self._server, self._room = server, room
        self._lock = threading.Lock()
        self._visible = False
        self._target = PROTOTYPE_PP_DEG
        self._shown_target: float | None = None
        self.comparison: Comparison | None = None
        self._frames: dict[str, dict[str, Any]] = {}
        self._crank_rad = 0.0
        self._mu_label: Any = None
        self._mu_shown: int | None = None
        lo, hi = TARGET_RANGE_DEG
        gui = server.gui
        with tab:
            gui.add_markdown(INTRO)
            self.target = gui.add_number("Target peak-to-peak (deg)", PROTOTYPE_PP_DEG,
                                         min=lo, max=hi, step=0.01,
                                         hint="Every mechanism is resized to this amplitude.")
            self.crank = gui.add_slider("Crank angle (deg)", 0.0, 360.0, 1.0, 0.0,
                                        hint="Pose the five at this crank angle (the "
                                        "animation moves it too).")
            self.look = gui.add_button("Look at the five", icon=viser.Icon.EYE,
                                       hint="Bring this browser's camera to the row of five "
                                       "mechanisms, beside the room's own.")
            self.status = gui.add_markdown("Working out the comparison...")
            series = ({"label": "crank angle (deg)"},) + tuple(
                {"label": TITLES[n], "stroke": c, "width": 2} for n, c in COLORS.items())
            self.plots = {
                key: gui.add_uplot(tuple(np.zeros(2) for _ in series), series, title=title,
                                   axes=({"label": "crank angle (deg)", "stroke": GREY},
                                         {"label": unit, "stroke": GREY, "size": 56}),
                                   scales={"x": {"time": False}}, height=PLOT_HEIGHT,
                                   legend={"show": True})
                for key, title, unit in (("flap", "Flap angle from mid-stroke", "deg"),
                                         ("speed", "Wing tip speed", "m/s"))}
            self.table = gui.add_markdown("")
            self.lesson = gui.add_markdown("")
            self.laws = gui.add_markdown("")
        self.root = server.scene.add_frame(ROOT, show_axes=False, position=ROW_ORIGIN,
                                           visible=False)
        self.job = LatestJob(self._compute, self._deliver, name="flaplab-compare")
        self.target.on_update(lambda e: self.set_target(float(e.target.value)))
        self.crank.on_update(lambda e: self.on_frame(math.radians(float(e.target.value))))
        self.look.on_click(lambda e: e.client is not None and look_at_row(e.client))

    # ---- the Panel protocol
    def on_snapshot(self, snap: Any) -> None:
        """The room's design is not compared (the comparison is of the paper's wing)."""

    def on_visible(self, visible: bool) -> None:
        self._visible = visible
        self.root.visible = visible
        if visible and self._shown_target != self._target:
            self.job.submit(self._target)

    def on_frame(self, crank_rad: float) -> None:
        self._crank_rad = crank_rad
        if self._visible:
            self._pose(crank_rad)

    # ---- the target
    def set_target(self, target: float) -> None:
        lo, hi = TARGET_RANGE_DEG
        if not (math.isfinite(target) and lo <= target <= hi):
            assign(self.status, content=f"The target must be {lo:g} to {hi:g} deg.")
            return
        self._target = target
        assign(self.status, content=f"Resizing every mechanism to {target:.2f} deg...")
        if self._visible:
            self.job.submit(target)

    def wait_idle(self, timeout: float) -> bool:
        return self.job.wait_idle(timeout)

    def stop(self) -> None:
        self.job.stop()

    # ---- background work and what it shows
    @staticmethod
    def _compute(target: float, check) -> Comparison | DesignError:
        return compare(target)

    def _deliver(self, target: float, result: Comparison | DesignError) -> None:
        if isinstance(result, DesignError):
            assign(self.status, content=result.message)
            return
        with self._lock:
            self.comparison, self._shown_target = result, target
        reached = sum(r["reached"] for r in result.rows)
        assign(self.status, content=f"Sized to **{target:.2f} deg**: {reached} of "
               f"{len(result.rows)} mechanisms reach it.")
        cycles = result.cycles
        x = np.asarray(cycles["rccc"].crank_deg)
        flaps = [np.asarray(c.flap_deg) - 0.5 * (float(np.max(c.flap_deg)) +
                                                  float(np.min(c.flap_deg)))
                 for c in cycles.values()]
        speeds = [np.linalg.norm(c.wing_tip_velocity_m_s, axis=1) for c in cycles.values()]
        self.plots["flap"].data = (x, *flaps)
        self.plots["speed"].data = (x, *speeds)
        self.table.content = table_markdown(result.rows)
        self.lesson.content = lesson_markdown(result.lesson)
        self.laws.content = teaching_markdown(cycles)
        with self._server.atomic():
            self._build_scene(result)
            self._pose(self._crank_rad)
        self._server.flush()

    def _build_scene(self, result: Comparison) -> None:
        scene = self._server.scene
        for k, (name, cycle) in enumerate(result.cycles.items()):
            base = f"{ROOT}/{name}"
            # each turned so that its wing points along +y at mid-stroke, as the R-C-C-C's
            turn = 0.0 if name == "rccc" else 0.5 * math.pi - math.atan2(
                float(cycle.wing_dir0[1]), float(cycle.wing_dir0[0])) + math.radians(
                float(cycle.flap_deg[0]))
            scene.add_frame(base, show_axes=False, position=(k * SPACING_MM, 0.0, 0.0),
                            wxyz=vtf.SO3.from_z_radians(turn).wxyz)
            parts = part_meshes(cycle.design) if name == "rccc" else mechanism_parts(cycle)
            frames = {b: scene.add_frame(f"{base}/{b}", show_axes=False) for b in cycle.poses}
            frames["ground"] = scene.add_frame(f"{base}/ground", show_axes=False)
            for part_name, part in parts.items():
                scene.add_mesh_simple(f"{base}/{part.body}/{part_name}", part.vertices,
                                      part.faces, color=part.color, opacity=part.opacity,
                                      side="double" if part.opacity < 1 else "front")
            label = scene.add_label(f"{ROOT}/{name}_label", TITLES[name],
                                    position=(k * SPACING_MM, -12.0, 10.0 + 14.0 * (k % 2)))
            # (every other label higher: long titles side by side would overlap)
            if name == "four-bar":
                self._mu_label, self._mu_shown = label, None
            self._marks(base, name, cycle)
            self._frames[name] = frames

    def _marks(self, base: str, name: str, cycle: Any) -> None:
        """The crank circle, the pin where the wing turns back, the four-bar's toggles."""
        d = cycle.design
        radius = d.crank_mm if name == "four-bar" else d.crank_radius_mm
        t = np.linspace(0.0, 2 * math.pi, 49)
        ring = np.stack([radius * np.cos(t), radius * np.sin(t), np.full_like(t, MARK_Z)], -1)
        self._server.scene.add_line_segments(
            f"{base}/ground/crank_circle", np.stack([ring[:-1], ring[1:]], axis=1),
            (90, 90, 90), thickness=1.5, thickness_units="screen")
        psi = np.asarray(cycle.flap_deg)
        for label, k, color in (("top", int(np.argmax(psi)), MARK_COLORS[0]),
                                ("bottom", int(np.argmin(psi)), MARK_COLORS[1])):
            th = math.radians(float(cycle.crank_deg[k]))
            self._server.scene.add_icosphere(
                f"{base}/ground/turn_{label}", 0.6, color=color,
                position=(radius * math.cos(th), radius * math.sin(th), MARK_Z))
        if name == "four-bar":
            te, pe, tf, pf = (float(v) for v in four_bar.toggles(
                d.ground_mm, d.crank_mm, d.coupler_mm, d.rocker_mm, d.branch))
            hinge = np.array([d.ground_mm, 0.0, MARK_Z])
            lines = []
            for th, ph in ((te, pe), (tf, pf)):
                c = hinge + d.rocker_mm * np.array([math.cos(ph), math.sin(ph), 0.0])
                pin = np.array([d.crank_mm * math.cos(th), d.crank_mm * math.sin(th), MARK_Z])
                lines.append([pin, c])
            self._server.scene.add_line_segments(f"{base}/ground/toggles", np.array(lines),
                                                 TOGGLE_COLOR, thickness=2.5,
                                                 thickness_units="screen")

    def _pose(self, crank_rad: float) -> None:
        with self._lock:
            result = self.comparison
        if result is None:
            return
        for name, cycle in result.cycles.items():
            n = cycle.samples
            k = int(round((crank_rad % (2 * math.pi)) / (2 * math.pi) * n)) % n
            for body, frame in self._frames.get(name, {}).items():
                if body == "ground":
                    continue
                pose = cycle.poses[body][k]
                frame.position = pose[:3, 3]
                frame.wxyz = vtf.SO3.from_matrix(pose[:3, :3]).wxyz
            if name == "four-bar":
                self._show_mu(float(cycle.transmission_deg[k]))

    def _show_mu(self, mu: float) -> None:
        """The four-bar's transmission angle now, in its label (sent when it changes)."""
        shown = round(mu)
        if self._mu_label is not None and shown != self._mu_shown:   # None until first built
            self._mu_shown = shown
            self._mu_label.text = f"{TITLES['four-bar']}: transmission angle {shown} deg"


def look_at_row(client: viser.ClientHandle) -> None:
    """Point one browser's camera at the row of five, from the front and a little above."""
    middle = np.asarray(ROW_ORIGIN) + (2 * SPACING_MM, 0.0, 5.0)
    with client.atomic():
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = tuple(middle + (0.0, -4.6 * SPACING_MM, 2.2 * SPACING_MM))
        client.camera.look_at = tuple(middle)
    client.flush()
