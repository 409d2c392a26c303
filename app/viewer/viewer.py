"""`start_viewer`: the live mechanism for every browser, driven by one `SharedDesign`.

Every change, from any browser or from outside (the REST API), goes through
`SharedDesign.propose`; the viewer listens and redraws everything from the accepted snapshot,
newest generation only. Widgets are set back to the shared design on every snapshot; such an
assignment runs the widget's callback at once in the same thread, which a thread-local flag
turns into a no-op, so there is no feedback loop (and a stale widget value can never be
proposed back). A rejected proposal changes nothing on screen but the banners.
"""

from __future__ import annotations

import contextlib
import io
import socket
import threading
import time
from typing import Any

import viser

from ..kinematics import PRESETS, Design, DesignError
from ..kinematics.design import parameter_group, parameter_names
from ..state import SharedDesign, Snapshot
from .gui import GuiHandles, from_gui, make_gui, to_gui
from .plots import PLOTS
from .scene import MechanismScene, camera_view
from .text import group_note, legend_html, lesson, readouts, rejection, speed_note, status

FPS = 30.0                    # animation frames per second sent to the browsers
DEFAULT_SLOWDOWN = 100.0      # 38 Hz shown at 0.38 turns per second
NOTIFY_SECONDS = 8.0
JOIN_TIMEOUT_S = 2.0


class Viewer:
    """One viser server showing the shared design. Build it with `start_viewer`.

    Attributes:
        server: the `viser.ViserServer`.
        port: the port it really listens on.
        gui: every GUI handle (`GuiHandles`).
        scene: the 3D scene (`MechanismScene`).
        shared: the `SharedDesign` it shows and edits.
    """

    def __init__(self, shared: SharedDesign, server: viser.ViserServer,
                 slowdown: float = DEFAULT_SLOWDOWN):
        snap = shared.snapshot
        self.shared = shared
        self.server = server
        self.port = server.get_port()
        self.scene = MechanismScene(server, snap.cycle)
        self.gui: GuiHandles = make_gui(server, snap.design, slowdown, _preset_of(snap.design))
        self._phase = 0.0              # crank turns shown, 0..1
        self._applied = -1             # newest generation on screen
        self._apply_lock = threading.Lock()
        self._syncing = threading.local()   # set while this thread sets widgets itself
        self._stop = threading.Event()
        self._frame_view(snap.design)
        self._wire()
        shared.subscribe(self._on_snapshot)
        self._apply(shared.snapshot)        # the newest, even if it changed meanwhile
        self._thread = threading.Thread(target=self._animate, name="flaplab-animation",
                                        daemon=True)
        self._thread.start()

    @property
    def generation(self) -> int:
        """Generation of the snapshot on screen."""
        return self._applied

    def stop(self) -> None:
        """Stop the animation thread and the server (the listener becomes a no-op)."""
        self._stop.set()
        self._thread.join(JOIN_TIMEOUT_S)
        self.server.stop()

    # ------------------------------------------------------------------ callbacks

    def _wire(self) -> None:
        g = self.gui
        for name, handle in g.params.items():
            handle.on_update(lambda e, n=name: self.propose(n, e.target.value, e.client))
        g.preset.on_update(lambda e: self.load_preset(e.target.value, e.client))
        g.reset.on_click(lambda e: self.load_preset(g.preset.value, e.client))
        g.playing.on_update(lambda e: self.set_playing(e.target.value))
        g.crank_angle.on_update(lambda e: self.scrub(e.target.value))
        g.slowdown.on_update(lambda e: self._show_speed_note())
        g.show_axes.on_update(lambda e: self.scene.show_axes(e.target.value))
        g.show_trails.on_update(lambda e: self.scene.show_trails(e.target.value))
        g.frame_view.on_click(lambda e: self._frame_view(self.shared.design))

    def propose(self, name: str, gui_value: Any, client: viser.ClientHandle | None = None
                ) -> DesignError | None:
        """Propose one parameter change from a widget; returns the rejection, if any."""
        if getattr(self._syncing, "active", False):     # our own widget sync: no proposal
            return None
        try:
            value = from_gui(name, gui_value)
        except StopIteration:
            return None
        if getattr(self.shared.design, name) == value:   # nothing changes
            self._show_rejection(None)
            return None
        _, err = self.shared.try_propose(source="viewer", **{name: value})
        reading = value if name == "reading" else self.shared.design.reading
        self._show_rejection(err, parameter_group(name), reading, client)
        return err

    def load_preset(self, name: str, client: viser.ClientHandle | None = None
                    ) -> DesignError | None:
        """Make preset `name` the shared design; returns the rejection, if any."""
        design = PRESETS[name]
        _, err = self.shared.try_propose(design, source=f"preset {name}")
        self._show_rejection(err, None, design.reading, client)
        return err

    def set_playing(self, playing: bool) -> None:
        """Play or pause; the crank-angle slider scrubs only while paused."""
        g = self.gui
        g.crank_angle.disabled = playing
        if not playing:
            g.crank_angle.value = float(round(self._phase * 360.0) % 360)

    def scrub(self, angle_deg: float) -> None:
        """Show crank angle `angle_deg` (ignored while playing)."""
        if self.gui.playing.value:
            return
        self._phase = (angle_deg / 360.0) % 1.0
        self.scene.show_sample(self._sample())

    # ------------------------------------------------------------------ design updates

    def _on_snapshot(self, snap: Snapshot) -> None:
        if not self._stop.is_set():
            self._apply(snap)

    def _apply(self, snap: Snapshot) -> None:
        """Show an accepted snapshot everywhere (meshes only if the geometry changed)."""
        with self._apply_lock:
            if snap.generation <= self._applied:
                return
            self._applied = snap.generation
            cycle, g = snap.cycle, self.gui
            with self.server.atomic():
                self.scene.set_cycle(cycle, _geometry(cycle.design)
                                     != _geometry(self.scene.cycle.design))
                for key, spec in PLOTS.items():
                    g.plots[key].data = spec.data(cycle)
                g.readouts.content = readouts(cycle)
                g.legend.content = legend_html(self.scene.speed_top_m_s)
                self._show_rejection(None)
                self._show_speed_note()
                self._sync_inputs(cycle.design)
                if not g.playing.value:
                    self.scene.show_sample(self._sample())
            self.server.flush()

    def _sync_inputs(self, design: Design) -> None:
        """Widgets follow the shared design; parameters this reading ignores are disabled."""
        active = set(design.active_parameters())
        self._syncing.active = True
        try:
            for name, handle in self.gui.params.items():
                value = to_gui(name, getattr(design, name))
                if handle.value != value:
                    handle.value = value       # runs its callback here, which skips it
                handle.disabled = name not in active
        finally:
            self._syncing.active = False

    def _show_rejection(self, err: DesignError | None, group: str | None = None,
                        reading: str | None = None,
                        client: viser.ClientHandle | None = None) -> None:
        """Banner, group note and toast for a rejection; with None, the accepted state."""
        g, snap = self.gui, self.shared.snapshot
        shown = self.scene.cycle
        if err is None:
            g.status.content = status(shown, self._applied)
            g.lesson.content = lesson(shown.design)
            for note in g.group_errors.values():
                note.visible = False
            return
        g.status.content = rejection(err, snap.design)
        g.lesson.content = lesson(snap.design, reading)
        groups = {group, parameter_group(err.parameter)
                  if err.parameter in parameter_names() else None}
        for name, note in g.group_errors.items():   # where the user is, and the knob to blame
            note.content = group_note(err)
            note.visible = name in groups
        if client is not None:
            client.add_notification(f"Design rejected: {err.reason}", err.message,
                                    color="red", auto_close_seconds=NOTIFY_SECONDS)

    def _show_speed_note(self) -> None:
        self.gui.speed_note.content = speed_note(self.scene.cycle.design,
                                                 self.gui.slowdown.value)

    def _frame_view(self, design: Design) -> None:
        """Aim the start camera, and every connected camera, at the whole mechanism."""
        position, look_at = camera_view(design)
        cam = self.server.initial_camera
        cam.up, cam.position, cam.look_at, cam.far = (0.0, 0.0, 1.0), position, look_at, 5e3
        for client in self.server.get_clients().values():
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = position
            client.camera.look_at = look_at

    # ------------------------------------------------------------------ animation

    def _sample(self) -> int:
        return int(round(self._phase * self.scene.cycle.samples)) % self.scene.cycle.samples

    def _animate(self) -> None:
        """Background loop: advance the crank at crank_hz / slowdown, pose the bodies."""
        period = 1.0 / FPS
        last = time.perf_counter()
        while not self._stop.wait(max(0.0, period - (time.perf_counter() - last))):
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            if self.gui.playing.value:
                turns_per_s = self.scene.cycle.design.crank_hz / self.gui.slowdown.value
                self._phase = (self._phase + dt * turns_per_s) % 1.0
                self.scene.show_sample(self._sample())


def start_viewer(shared: SharedDesign, host: str = "127.0.0.1", port: int = 0,
                 slowdown: float = DEFAULT_SLOWDOWN, quiet: bool = True) -> Viewer:
    """Serve the viewer of `shared` on `host:port` (port 0: a free port) and return it.

    viser moves to the next free port if `port` is taken; `Viewer.port` is the real one.
    `quiet` hides viser's banner, whose internal URL is not the one to open when the viewer
    sits behind the public server's proxy.
    """
    if port == 0:
        port = free_port(host)
    banner = contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext()
    with banner:
        server = viser.ViserServer(host=host, port=port, label="FlapLab", verbose=False)
    try:
        return Viewer(shared, server, slowdown)
    except BaseException:
        server.stop()
        raise


def free_port(host: str = "127.0.0.1") -> int:
    """A port that was free on `host` a moment ago."""
    with contextlib.closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def _geometry(design: Design) -> dict:
    """Everything the meshes depend on: the design without its drive frequency."""
    out = design.as_dict()
    out.pop("crank_hz")
    return out


def _preset_of(design: Design) -> str:
    return next((name for name, d in PRESETS.items() if d == design), next(iter(PRESETS)))
