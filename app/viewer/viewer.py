"""`start_viewer`: the live mechanism for every browser in one room (`app.rooms.Room`).

Every change, from any browser or from outside (the REST API), goes through
`Room.propose`; the viewer listens and redraws everything from the accepted snapshot,
newest generation only. The screen never disagrees with the design:

- Widgets are set to the room's design on every snapshot; such an assignment runs the
  widget's callback at once in the same thread, which a thread-local flag turns into a no-op
  (no feedback loop, and a stale widget value is never proposed back). A widget with a
  browser value still waiting for its callback is left alone (`InboundGuard.pending`): its own
  callback brings it in line, so an older design never rewrites a newer value.
- A value no widget can hold is refused before viser applies it (`InboundGuard`); a value the
  design rejects snaps its widget back at once, in every browser including the sender's
  (viser echoes a change to the others only). Either way the status banner says what was
  tried and why, until the next change.
- After every burst of browser changes, once they have all been handled and a moment has
  passed, a widget is sent again to each browser that may show another value (one whose
  own value arrived after changes it did not make, see `app.viewer.inbound`), so every
  browser ends on the design.
- Designs that turn but fail a requirement are proposed with `require=False`: the room holds
  them, and the screen shows how they really move, with the failure drawn and told.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from ..export.names import design_label
from ..export.share import share_path
from ..guarded_viser import InternalServer, start_server
from ..kinematics import PRESETS, Cycle, Design, DesignError
from ..rooms import Room, Snapshot
from ..turn_recorder import TurnRecorder
from .compare import chart_data, chart_series, compare_markdown
from .downloads import DOWNLOADS
from .explore import JacobianPanel, MapPanel, SynthesisPanel
from .failures import FailureOverlay
from .forces import ForcesPanel
from .gui import (
    GuiHandles,
    ViewHandles,
    add_view_controls,
    from_gui,
    input_handles,
    label,
    make_gui,
    preset_box,
    preset_from_gui,
    resend_value,
    reset_target,
    slowdown_factor,
    to_gui,
    widget_error,
)
from .inbound import InboundGuard
from .jobs import LatestJob
from .lessons import lesson
from .plots import PLOTS
from .scene import MechanismScene, camera_view, tips_view
from .strokeplane import stroke_plane_html
from .text import legend_html, readouts, rejection, speed_note, status, tried_words
from .updates import assign, assign_series

FPS = 30.0                    # animation frames per second sent to the browsers
DEFAULT_SLOWDOWN = 100.0      # 38 Hz shown at 0.38 turns per second
FOLLOW_S = 0.25               # the crank-angle box follows the animation this often
SETTLE_S = 0.5                # quiet time after browser changes before every widget is resent
SETTLE_POLL_S = 0.02
SETTLE_MAX_WAIT_S = 3.0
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
        gui: every shared GUI handle (`GuiHandles`); `views`: each browser's own view
            controls (`ViewHandles`) by client id.
        scene: the 3D scene (`MechanismScene`); `failure`: the marks of a failing design.
        shared: the `Room` it shows and edits.
        public_url: where browsers reach the service (share links are absolute if given).
        invite_link: the address of this room (the "invite to this room" link), or "".
        reference: the pinned reference cycle, or None.
        map_panel, synthesis, jacobian: the exploration panels (`app.viewer.explore`).
        guard: the check of every browser's widget value (`InboundGuard`).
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
        self.failure = FailureOverlay(server, self.scene.meshes)
        self.gui: GuiHandles = make_gui(server, snap.design, slowdown,
                                        self.share_link(snap.design), invite_link)
        self.views: dict[int, ViewHandles] = {}
        self.map_panel = MapPanel(self.gui.map, shared, label, server.flush)
        self.synthesis = SynthesisPanel(self.gui.synthesis, shared, label)
        self.jacobian = JacobianPanel(self.gui.jacobian, server.flush)
        self.forces = ForcesPanel(self.gui.forces, server)     # the Forces tab and arrows
        self._phase = 0.0              # crank turns shown, 0..1
        self._applied = -1             # newest generation on screen
        self._refusal: str | None = None    # banner of the last refused change, if newer
        self._apply_lock = threading.RLock()
        self._syncing = threading.local()   # set while this thread sets widgets itself
        self._stop = threading.Event()
        self.settle_s = SETTLE_S            # quiet time before every widget is sent again
        self.settled_at = 0.0               # receive time of the last browser change settled
        self._settle = LatestJob(self._settle_when_quiet, self._settled, name="flaplab-settle")
        self.guard = InboundGuard(server, self._check_input, self._refused,
                                  received=lambda: self._settle.submit(time.monotonic()))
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
        self._settle.stop()
        if self._owns_recorder:
            self._recorder.close()
        self._internal.stop()

    # ------------------------------------------------------------------ callbacks

    def _wire(self) -> None:
        g = self.gui
        for name, handle in g.params.items():
            handle.on_update(self._from_browser(lambda e, n=name: self.propose(
                n, e.target.value, e.client)))
        g.preset.on_update(self._from_browser(lambda e: self.load_preset(e.target.value,
                                                                         e.client)))
        g.reset.on_click(lambda e: self.load_preset(reset_target(self.shared.design), e.client))
        g.playing.on_update(lambda e: self.set_playing(e.target.value))
        g.crank_angle.on_update(lambda e: self.scrub(e.target.value))
        g.slowdown.on_update(lambda e: self._show_speed_note())
        g.share.link.on_update(lambda e: self._show_link())
        g.share.invite.on_update(lambda e: self._show_link())
        for kind, button in g.share.downloads.items():
            button.on_click(lambda e, k=kind: self.send_download(k, e.client))
        g.compare.pin.on_click(lambda e: self.pin_reference())
        g.compare.clear.on_click(lambda e: self.clear_reference())
        self.server.on_client_connect(self._add_view)
        self.server.on_client_disconnect(lambda client: self.views.pop(client.client_id, None))
        self._wire_explore()

    def _from_browser(self, callback: Callable[[Any], Any]) -> Callable[[Any], None]:
        """A design widget's callback: it tells the guard a browser value is taken up."""
        def run(event: Any) -> None:
            if event.client is None:
                callback(event)
                return
            self.guard.started(event.target)
            try:
                callback(event)
            finally:
                self.guard.finished()
        return run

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

    def _add_view(self, client: viser.ClientHandle) -> None:
        """A new browser: its own view controls and a camera on the whole mechanism."""
        view = add_view_controls(client, self.gui.view)
        view.show_axes.on_update(lambda e: self.scene.show_axes(e.target.value, client))
        view.show_trails.on_update(lambda e: self.scene.show_trails(e.target.value, client))
        view.frame_view.on_click(lambda e: self.frame_view(client))
        view.zoom_tips.on_click(lambda e: self.zoom_to_tips(client))
        self.views[client.client_id] = view

    def propose(self, name: str, gui_value: Any, client: viser.ClientHandle | None = None
                ) -> DesignError | None:
        """Propose one parameter change from a widget; returns the refusal, if any."""
        if getattr(self._syncing, "active", False):     # our own widget sync: no proposal
            return None
        handle = self.gui.params[name]
        err = widget_error(name, gui_value)
        if err is not None:
            self._refuse(tried_words(name, gui_value), err, client, handle)
            return err
        value = from_gui(name, gui_value)
        if getattr(self.shared.design, name) == value:   # nothing changes
            self._snap_back(handle)
            return None
        _, err = self.shared.try_propose(source="viewer", require=False, **{name: value})
        if err is not None:
            self._refuse(tried_words(name, value), err, client, handle)
        return err

    def pick_cell(self, text: str, client: viser.ClientHandle | None = None
                  ) -> DesignError | None:
        """Make the map cell that a click named (the map's pick input) the shared design;
        returns the refusal, if any."""
        changes = self.map_panel.pick(text)
        if changes is None:
            return None
        _, err = self.shared.try_propose(source="map", require=False, **changes)
        if err is not None:
            tried = " and ".join(tried_words(n, v) for n, v in changes.items())
            self._refuse(f"the map cell {tried}", err, client)
        return err

    def load_preset(self, value: Any, client: viser.ClientHandle | None = None
                    ) -> DesignError | None:
        """Make the preset the box names the shared design; returns the refusal, if any."""
        if getattr(self._syncing, "active", False):
            return None
        try:
            name = preset_from_gui(value)
        except DesignError as err:
            self._refuse(f"preset {value!r}", err, client, self.gui.preset)
            return err
        if name is None or PRESETS[name] == self.shared.design:   # nothing to load
            self._snap_back(self.gui.preset)
            return None
        _, err = self.shared.try_propose(PRESETS[name], source=f"preset {name}",
                                         require=False)
        if err is not None:
            self._refuse(f"preset {name}", err, client, self.gui.preset)
        elif client is not None:
            self.frame_view(client)
        return err

    def set_playing(self, playing: bool) -> None:
        """Play or pause; the crank-angle slider scrubs only while paused."""
        g = self.gui
        g.crank_angle.disabled = playing
        if not playing:
            self._show_crank_angle()
            self._request_jacobian()

    def scrub(self, angle_deg: float) -> None:
        """Show crank angle `angle_deg` (ignored while playing or while we set the box)."""
        if self.gui.playing.value or getattr(self._syncing, "active", False):
            return
        self._phase = (angle_deg / 360.0) % 1.0
        self._show_sample()
        self._request_jacobian()

    def crank_deg(self) -> float:
        """The crank angle on screen (deg), at a sample of the shown cycle."""
        return float(self.scene.cycle.crank_deg[self._sample()])

    def slowdown(self) -> float:
        """The slow-motion factor of the playback (the slider holds its log10)."""
        return slowdown_factor(self.gui.slowdown.value)

    # ------------------------------------------------------------------ camera (per browser)

    def frame_view(self, client: viser.ClientHandle) -> None:
        """Point one browser's camera at the whole mechanism, trails included."""
        self._aim(client, *camera_view(self.scene.cycle))

    def zoom_to_tips(self, client: viser.ClientHandle) -> None:
        """Bring one browser's camera close to the tip trails, face on."""
        self._aim(client, *tips_view(self.scene.cycle))

    @staticmethod
    def _aim(client: viser.ClientHandle, position, look_at) -> None:
        with client.atomic():
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = tuple(position)
            client.camera.look_at = tuple(look_at)
        client.flush()

    def _frame_new_browsers(self, cycle: Cycle) -> None:
        """The camera a newly opened page starts with: on the whole mechanism."""
        position, look_at = camera_view(cycle)
        cam = self.server.initial_camera
        cam.up, cam.position, cam.look_at, cam.far = (0.0, 0.0, 1.0), position, look_at, 5e3

    # ------------------------------------------------------------------ share, export

    def share_link(self, design: Design | None = None) -> str:
        """The link that opens `design` (default: the shared one); absolute with public_url."""
        path = share_path(design or self.shared.design)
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
            g.stroke_plane.content = stroke_plane_html(cycle, reference)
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

    # ------------------------------------------------------------------ refusals

    def _check_input(self, handle: viser.GuiInputHandle, value: Any) -> DesignError | None:
        """The design's own check of a browser value for one of its widgets."""
        name = next((n for n, h in self.gui.params.items() if h is handle), None)
        if name is not None:
            return widget_error(name, value)
        if handle is self.gui.preset:
            try:
                preset_from_gui(value)
            except DesignError as err:
                return err
        return None

    def _refused(self, client: viser.ClientHandle | None, handle: viser.GuiInputHandle,
                 value: Any, err: DesignError) -> None:
        """A browser value the guard dropped: say why, and send that browser the value."""
        name = next((n for n, h in self.gui.params.items() if h is handle), None)
        if name is not None or handle is self.gui.preset:
            tried = tried_words(name, value) if name else f"preset {value!r}"
            self._refuse(tried, err, client, handle)
            return
        if client is not None:
            resend_value(handle, client)
            client.flush()
            client.add_notification(f"Refused: {handle.label}", err.message, color="red",
                                    auto_close_seconds=NOTIFY_SECONDS)

    def _refuse(self, tried: str, err: DesignError, client: viser.ClientHandle | None,
                handle: viser.GuiInputHandle | None = None) -> None:
        """A refused change: the banner says so until the next change, the widget (if any)
        snaps back in every browser, the sender gets a toast."""
        with self._apply_lock:
            self._refusal = rejection(err, tried, design_label(self.scene.cycle.design))
            assign(self.gui.status, content=self._refusal)
            if handle is not None:
                self._snap_back(handle)
        self.server.flush()
        if client is not None:
            client.add_notification(f"Refused: {tried}", err.message, color="red",
                                    auto_close_seconds=NOTIFY_SECONDS)

    def _snap_back(self, handle: viser.GuiInputHandle) -> None:
        """Put a design widget back on the shared design, in every browser, unless a newer
        browser value for it is still on its way (its own callback will)."""
        with self._apply_lock:
            if self.guard.pending(handle):
                return
            self._sync_inputs(self.scene.cycle.design)
            resend_value(handle)
            self.guard.changed(handle)

    def _settle_when_quiet(self, _: float, check: Callable[[], None]) -> None:
        """Once browser changes stop (and are all handled), send every widget again."""
        quiet_since, waited = time.monotonic(), 0.0
        while waited < SETTLE_MAX_WAIT_S:
            check()                               # a newer change restarts the wait
            if self._stop.is_set():
                return
            if time.monotonic() - quiet_since >= self.settle_s and not self.guard.any_pending():
                break
            time.sleep(SETTLE_POLL_S)
            waited += SETTLE_POLL_S
        self._resend_to_suspects()

    def _resend_to_suspects(self) -> None:
        """Send each widget a browser may show wrongly to that browser (its server value)."""
        clients = self.server.get_clients()
        handles = self.server.gui._gui_input_handle_from_uuid
        with self._apply_lock:
            for client_id, uuid in self.guard.take_suspects():
                if client_id in clients and uuid in handles:
                    resend_value(handles[uuid], clients[client_id])
        for client in clients.values():
            client.flush()

    def _settled(self, received_at: float, _: None) -> None:
        self.settled_at = max(self.settled_at, received_at)

    # ------------------------------------------------------------------ design updates

    def _on_snapshot(self, snap: Snapshot) -> None:
        if not self._stop.is_set():
            self._apply(snap)

    def _apply(self, snap: Snapshot) -> None:
        """Show an accepted snapshot everywhere (meshes only if the geometry changed)."""
        with self._apply_lock:
            if snap.generation <= self._applied:
                return
            first, self._applied = self._applied < 0, snap.generation
            cycle, g = snap.cycle, self.gui
            rebuild = _geometry(cycle.design) != _geometry(self.scene.cycle.design)
            with self.server.atomic():
                self.scene.set_cycle(cycle, rebuild)
                self.failure.show(cycle)
                for key, spec in PLOTS.items():
                    assign_series(g.plots[key], "data", chart_data(spec, cycle, self.reference))
                assign(g.stroke_plane, content=stroke_plane_html(cycle, self.reference))
                assign(g.readouts, content=readouts(cycle))
                assign(g.compare.diffs, content=compare_markdown(cycle, self.reference))
                assign(g.legend, content=legend_html(self.scene.speed_top_m_s))
                self._refusal = None                       # the next change clears it
                assign(g.status, content=status(cycle, snap.generation,
                                                design_label(cycle.design)))
                assign(g.lesson, content=lesson(cycle))
                self._show_speed_note()
                self._sync_inputs(cycle.design)
                self._show_link()
                self.synthesis.on_design(cycle.design)
                self.map_panel.on_design(cycle.design)
                self.forces.on_cycle(cycle)
                if not g.playing.value:
                    self._show_sample(flush=False)
            if rebuild or first:
                self._frame_new_browsers(cycle)
            self.server.flush()
            self._request_jacobian()

    def _sync_inputs(self, design: Design) -> None:
        """Widgets follow the shared design (the preset box and Reset too); parameters this
        reading ignores are disabled. A widget with a browser value still pending is left
        for its own callback."""
        g = self.gui
        active = set(design.active_parameters())
        self._syncing.active = True
        try:
            for name, handle in g.params.items():
                if not self.guard.pending(handle):
                    self._set_widget(handle, to_gui(name, getattr(design, name)))
                assign(handle, disabled=name not in active)
            value, options = preset_box(design)
            if not self.guard.pending(g.preset):
                if g.preset.options != options:
                    g.preset.options = options
                self._set_widget(g.preset, value)
            target = reset_target(design)
            assign(g.reset, label=f"Reset to {target}", disabled=PRESETS[target] == design)
        finally:
            self._syncing.active = False

    def _set_widget(self, handle: viser.GuiInputHandle, value: Any) -> None:
        """Set a widget for every browser (counted by the guard when it changes)."""
        if handle.value != value:
            handle.value = value
            self.guard.changed(handle)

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
        """Background loop: advance the crank at crank_hz / slowdown, pose the bodies, and
        now and then show the crank angle in its box."""
        period = 1.0 / FPS
        last = shown = time.perf_counter()
        while not self._stop.wait(max(0.0, period - (time.perf_counter() - last))):
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            if self.gui.playing.value and self.server.get_clients():   # nobody: no work
                turns_per_s = self.scene.cycle.design.crank_hz / self.slowdown()
                self._phase = (self._phase + dt * turns_per_s) % 1.0
                self._show_sample()
                if now - shown >= FOLLOW_S:
                    shown = now
                    self._show_crank_angle()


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
