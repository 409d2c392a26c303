"""`start_viewer`: the live mechanism for every browser in one room (`app.rooms.Room`).

Every change, from any browser or from outside (the REST API), goes through
`Room.propose`; the viewer listens and redraws everything from the accepted snapshot,
newest generation only. Widgets are set back to the shared design on every snapshot; such an
assignment runs the widget's callback at once in the same thread, which a thread-local flag
turns into a no-op, so there is no feedback loop (and a stale widget value can never be
proposed back). A rejected proposal changes nothing on screen but the banners.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import viser

from ..export.files import TurnRecorder
from ..export.share import share_path
from ..guarded_viser import InternalServer, start_server
from ..kinematics import PRESETS, Cycle, Design, DesignError
from ..kinematics.design import parameter_group, parameter_names
from ..rooms import Room, Snapshot
from .compare import chart_data, chart_series, compare_markdown
from .downloads import DOWNLOADS
from .explore import JacobianPanel, MapPanel, SynthesisPanel
from .forces import ForcesPanel
from .gui import GuiHandles, from_gui, input_handles, label, make_gui, resend_value, to_gui
from .plots import PLOTS
from .scene import MechanismScene, camera_view
from .text import group_note, legend_html, lesson, readouts, rejection, speed_note, status
from .updates import assign, assign_series

FPS = 30.0                    # animation frames per second sent to the browsers
DEFAULT_SLOWDOWN = 100.0      # 38 Hz shown at 0.38 turns per second
NOTIFY_SECONDS = 8.0
JOIN_TIMEOUT_S = 2.0
READ_ONLY_NOTICE = ("**Review mode**: only the editor's link can change the design; every "
                    "other browser follows it (its changes are refused).")


class Viewer:
    """One viser server showing one room's design. Build it with `start_viewer`.

    Attributes:
        server: the `viser.ViserServer`.
        address: the Unix socket it listens on (only the proxy may connect: see
            `app.guarded_viser`).
        gui: every GUI handle (`GuiHandles`).
        scene: the 3D scene (`MechanismScene`).
        shared: the `Room` it shows and edits.
        public_url: where browsers reach the service (share links are absolute if given).
        invite_link: the address of this room (the "invite to this room" link), or "".
        reference: the pinned reference cycle, or None.
        map_panel, synthesis, jacobian: the exploration panels (`app.viewer.explore`).
    """

    def __init__(self, shared: Room, internal: InternalServer,
                 slowdown: float = DEFAULT_SLOWDOWN, public_url: str | None = None,
                 recorder: TurnRecorder | None = None, invite_link: str = ""):
        snap = shared.snapshot
        self.shared = shared
        self._internal = internal
        self.server = server = internal.viser
        self.address = internal.address
        self.public_url = public_url
        self.invite_link = invite_link
        self.reference: Cycle | None = None
        self._recorder = recorder or TurnRecorder()    # records HTML turns off the live server
        self._owns_recorder = recorder is None
        self.scene = MechanismScene(server, snap.cycle)
        self.gui: GuiHandles = make_gui(server, snap.design, slowdown, _preset_of(snap.design),
                                        self.share_link(snap.design), invite_link)
        self.map_panel = MapPanel(self.gui.map, shared, label, server.flush)
        self.synthesis = SynthesisPanel(self.gui.synthesis, shared, label)
        self.jacobian = JacobianPanel(self.gui.jacobian, server.flush)
        self.forces = ForcesPanel(self.gui.forces, server)     # the Forces tab and arrows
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
        """Stop listening to the room, the animation thread, the background panels and the
        server."""
        self._stop.set()
        self.shared.unsubscribe(self._on_snapshot)
        self._thread.join(JOIN_TIMEOUT_S)
        self.map_panel.stop()
        self.jacobian.stop()
        self.forces.stop()
        if self._owns_recorder:
            self._recorder.close()
        self._internal.stop()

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
        g.share.link.on_update(lambda e: self._show_link())
        g.share.invite.on_update(lambda e: self._show_link())
        for kind, button in g.share.downloads.items():
            button.on_click(lambda e, k=kind: self.send_download(k, e.client))
        g.compare.pin.on_click(lambda e: self.pin_reference())
        g.compare.clear.on_click(lambda e: self.clear_reference())
        self._wire_explore()

    def _wire_explore(self) -> None:
        m, s = self.gui.map, self.gui.synthesis
        for axis in (m.x, m.y):
            axis.param.on_update(lambda e, a=axis: self.map_panel.reset_axis(a))
        m.quantity.on_update(lambda e: self.map_panel.redraw())
        m.compute.on_click(lambda e: self.map_panel.compute())
        m.live.on_update(lambda e: self.map_panel.set_live(e.target.value))
        m.pick.on_update(lambda e: self.pick_cell(e.target.value, e.client))
        s.propose.on_click(lambda e: self.synthesis.propose())
        s.apply.on_click(lambda e: self.synthesis.apply())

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

    def pick_cell(self, text: str, client: viser.ClientHandle | None = None
                  ) -> DesignError | None:
        """Make the map cell that a click named (the map's pick input) the shared design;
        returns the rejection, if any."""
        changes = self.map_panel.pick(text)
        if changes is None:
            return None
        _, err = self.shared.try_propose(source="map", **changes)
        self._show_rejection(err, None, self.shared.design.reading, client)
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
            self._request_jacobian()

    def scrub(self, angle_deg: float) -> None:
        """Show crank angle `angle_deg` (ignored while playing)."""
        if self.gui.playing.value:
            return
        self._phase = (angle_deg / 360.0) % 1.0
        self._show_sample()
        self._request_jacobian()

    def crank_deg(self) -> float:
        """The crank angle on screen (deg), at a sample of the shown cycle."""
        return float(self.scene.cycle.crank_deg[self._sample()])

    # ------------------------------------------------------------------ share, export

    def share_link(self, design: Design | None = None) -> str:
        """The link that opens `design` (default: the shared one); absolute with public_url."""
        path = share_path(design or self.shared.design)
        return self.public_url.rstrip("/") + path if self.public_url else path

    def download(self, kind: str) -> tuple[str, bytes]:
        """(file name, content) of download `kind` (see `DOWNLOADS`) of the design shown."""
        spec, crank_deg = DOWNLOADS[kind], self.crank_deg()
        return spec.name(crank_deg), spec.content(self.scene.cycle, crank_deg, self._recorder)

    def send_download(self, kind: str, client: viser.ClientHandle | None) -> None:
        """Send download `kind` to the browser that asked (nothing without one)."""
        if client is not None:
            client.send_file_download(*self.download(kind), save_immediately=True)

    def _show_link(self) -> None:
        """The link fields show the room's address and the shown design's link (edits to
        them are put back)."""
        self.gui.share.link.value = self.share_link(self.scene.cycle.design)
        self.gui.share.invite.value = self.invite_link

    # ------------------------------------------------------------------ compare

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
        self.server.flush()

    # ------------------------------------------------------------------ review mode

    def resync(self) -> None:
        """Send every control's current value (shared design, viewer state) to every browser
        again, so a browser whose change was refused snaps back to what everyone sees."""
        with self._apply_lock:
            self._sync_inputs(self.scene.cycle.design)
            with self.server.atomic():
                for handle in input_handles(self.gui):
                    resend_value(handle)
        self.server.flush()

    def show_read_only_notice(self, visible: bool = True, text: str = READ_ONLY_NOTICE) -> None:
        """Show (or hide) the review-mode line at the top of the panel, for every browser."""
        self.gui.notice.content = text
        self.gui.notice.visible = visible

    def read_only_notice_update(self, text: str = READ_ONLY_NOTICE) -> tuple[str, dict]:
        """(element uuid, properties) that show the review-mode line in one browser only:
        a proxy that knows a browser is read-only can send it as a GUI update to that
        browser (the shared GUI keeps the line hidden for the editor). The notice is a
        markdown element, whose text viser sends as `_markdown`."""
        return self.notice_id, {"_markdown": text, "visible": True}

    @property
    def notice_id(self) -> str:
        """Element id of the (hidden) notice line at the top of the panel."""
        return self.gui.notice._impl.uuid

    def control_ids(self) -> frozenset[str]:
        """Element ids of every control that changes the room: inputs and buttons, but not
        the two link fields (a read-only browser may still select and copy them) nor the
        `personal_ids`."""
        links = {self.gui.share.link._impl.uuid, self.gui.share.invite._impl.uuid}
        every = frozenset(h._impl.uuid for h in input_handles(self.gui, buttons=True))
        return every - links - self.personal_ids()

    def personal_ids(self) -> frozenset[str]:
        """Element ids of the buttons that act for the pressing browser only (downloads):
        a read-only browser may press them."""
        return frozenset(b._impl.uuid for b in self.gui.share.downloads.values())

    def gui_state(self, uuid: str) -> dict[str, Any] | None:
        """{"value": v} of the input widget with this element uuid (None for a button or an
        unknown element): what a refused browser's widget must snap back to."""
        handle = next((h for h in input_handles(self.gui) if h._impl.uuid == uuid), None)
        return None if handle is None else {"value": handle.value}

    def _request_jacobian(self) -> None:
        self.jacobian.request(self.scene.cycle.design, self.crank_deg())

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
                    assign_series(g.plots[key], "data", chart_data(spec, cycle, self.reference))
                assign(g.readouts, content=readouts(cycle))
                assign(g.compare.diffs, content=compare_markdown(cycle, self.reference))
                assign(g.legend, content=legend_html(self.scene.speed_top_m_s))
                self._show_rejection(None)
                self._show_speed_note()
                self._sync_inputs(cycle.design)
                self._show_link()
                self.synthesis.on_design(cycle.design)
                self.map_panel.on_design(cycle.design)
                self.forces.on_cycle(cycle)
                if not g.playing.value:
                    self._show_sample(flush=False)
            self.server.flush()
            self._request_jacobian()

    def _sync_inputs(self, design: Design) -> None:
        """Widgets follow the shared design; parameters this reading ignores are disabled."""
        active = set(design.active_parameters())
        self._syncing.active = True
        try:
            for name, handle in self.gui.params.items():
                value = to_gui(name, getattr(design, name))
                if handle.value != value:
                    handle.value = value       # runs its callback here, which skips it
                assign(handle, disabled=name not in active)
        finally:
            self._syncing.active = False

    def _show_rejection(self, err: DesignError | None, group: str | None = None,
                        reading: str | None = None,
                        client: viser.ClientHandle | None = None) -> None:
        """Banner, group note and toast for a rejection; with None, the accepted state."""
        g, snap = self.gui, self.shared.snapshot
        shown = self.scene.cycle
        if err is None:
            assign(g.status, content=status(shown, self._applied))
            assign(g.lesson, content=lesson(shown.design))
            for note in g.group_errors.values():
                assign(note, visible=False)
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
        assign(self.gui.speed_note, content=speed_note(self.scene.cycle.design,
                                                       self.gui.slowdown.value))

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

    def _show_sample(self, flush: bool = True) -> None:
        """Pose the force arrows and the bodies at the crank angle shown (the scene's flush
        sends both; without `flush`, the caller's does)."""
        sample = self._sample()
        self.forces.show_sample(sample)
        self.scene.show_sample(sample, flush)

    def _animate(self) -> None:
        """Background loop: advance the crank at crank_hz / slowdown, pose the bodies."""
        period = 1.0 / FPS
        last = time.perf_counter()
        while not self._stop.wait(max(0.0, period - (time.perf_counter() - last))):
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            if self.gui.playing.value and self.server.get_clients():   # nobody: no work
                turns_per_s = self.scene.cycle.design.crank_hz / self.gui.slowdown.value
                self._phase = (self._phase + dt * turns_per_s) % 1.0
                self._show_sample()


def start_viewer(shared: Room, slowdown: float = DEFAULT_SLOWDOWN,
                 public_url: str | None = None, recorder: TurnRecorder | None = None,
                 invite_link: str = "") -> Viewer:
    """Serve the viewer of room `shared` on a private internal server and return it.

    The server has no TCP port: only the public service's proxy can reach it (see
    `app.guarded_viser`), at `Viewer.address`. `public_url` (e.g. "http://127.0.0.1:8000/")
    makes the share link absolute; `invite_link` is the room's own address, shown as the
    "invite to this room" link. `recorder` records the HTML downloads (default: the
    viewer's own, started on first use); it never records on the live server.
    """
    internal = start_server(label="FlapLab")
    try:
        return Viewer(shared, internal, slowdown, public_url, recorder, invite_link)
    except BaseException:
        internal.stop()
        raise


def _geometry(design: Design) -> dict:
    """Everything the meshes depend on: the design without its drive frequency."""
    out = design.as_dict()
    out.pop("crank_hz")
    return out


def _preset_of(design: Design) -> str:
    return next((name for name, d in PRESETS.items() if d == design), next(iter(PRESETS)))
