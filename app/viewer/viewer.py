"""`start_viewer`: the live mechanism for every browser in one room (`app.rooms.Room`).

Every change, from any browser or from outside (the REST API), goes through the room
(`Room.offer` for a browser's widget value, newest first; `Room.propose` otherwise); the
viewer listens and draws the room's newest snapshot: the scene, the plots and the words
itself, then each `Panel` (`app.viewer.panel`: the left panel's tabs after Plots) in turn.
This module only wires; each job has its module:

- `inputs`: widgets <-> the room (newest value wins, never an older design over a newer
  value); `refusals`: what is refused is told and put back, browsers settle on the design;
- `playback`: the animation; `camera`: each browser's camera and a new page's;
- `sharing`: links, downloads, the reference; `face`: what the web proxy asks;
- `tabs`: which tabs some browser shows (a hidden panel does no work).

Only what changed is drawn: the parts move only when a mesh field changed, the motion's
figures only when a kinematic field did (a mass or aero change keeps the motion: the room
hands over the same cycle arrays), the failure marks only when the failures change. A
room without browsers draws nothing; the first page to open catches it up.
"""

from __future__ import annotations

import logging
import threading
import time

import viser

from .. import compat
from ..export.names import design_label
from ..guarded_viser import InternalServer, start_server
from ..kinematics import Cycle, Design
from ..rooms import Room, Snapshot
from ..turn_recorder import TurnRecorder
from .camera import Cameras
from .compare import chart_data, compare_markdown
from .face import ProxyFace
from .failures import FailureOverlay, failures_of
from .forces import ForcesPanel
from .gui import (
    GuiHandles,
    ViewHandles,
    add_view_controls,
    input_handles,
    make_gui,
    reset_target,
)
from .inbound import InboundGuard
from .inputs import InputSync
from .jobs import LatestJob
from .lessons import lesson
from .loopsafe import loop_of, make_loop_safe
from .mechanisms_tab import MechanismsPanel
from .panel import Panel, PanelFactory
from .playback import Playback
from .plots import PLOTS
from .refusals import SETTLE_S, Refusals
from .scene import MechanismScene
from .sharing import Sharing
from .strokeplane import stroke_plane_html
from .tabpanels import AnalysisTab, MapTab
from .tabs import TabWatch, tab_marker
from .text import legend_html, readouts, status
from .typed import wire_typed
from .updates import assign, assign_series

DEFAULT_SLOWDOWN = 100.0      # 38 Hz shown at 0.38 turns per second
JOIN_TIMEOUT_S = 2.0
#: The left panel's tabs after Plots, in order: wiring one more panel is one more entry.
PANELS: tuple[PanelFactory, ...] = (ForcesPanel, MapTab, AnalysisTab, MechanismsPanel)
#: Stages of one update, timed in CPU seconds of the drawing thread (`Viewer.stage_cpu_s`).
STAGES = ("scene", "plots", "text", "panels")
log = logging.getLogger(__name__)


class Viewer(InputSync, Refusals, Playback, Cameras, Sharing, ProxyFace):
    """One viser server showing one room's design. Build it with `start_viewer`.

    Attributes:
        room: the `Room` it shows and edits.
        server: the `viser.ViserServer`; address: the Unix socket it listens on (only the
            proxy may connect: see `app.guarded_viser`).
        gui: every shared GUI handle (`GuiHandles`); `views`: each browser's own view
            controls (`ViewHandles`) by client id.
        scene: the 3D scene (`MechanismScene`); `failure`: the marks of a failing design.
        panels: the left panel's `Panel`s (`forces`, `map_tab`, `analysis` among them).
        tabs: which tabs some browser shows (`TabWatch`).
        draw_unwatched: draw even without a browser (tests that look at the server's side).
        stage_cpu_s: CPU seconds of each stage of the last update drawn (`STAGES`).
        public_url: where browsers reach the service (share links are absolute if given).
        invite_link: the address of this room (the "invite to this room" link), or "".
        reference: the pinned reference cycle, or None.
        guard: the check of every browser's widget value (`InboundGuard`).
    """

    def __init__(self, room: Room, internal: InternalServer,
                 slowdown: float = DEFAULT_SLOWDOWN, public_url: str | None = None,
                 recorder: TurnRecorder | None = None, invite_link: str = "",
                 draw_unwatched: bool = False):
        snap = room.snapshot
        self.room = room
        self._internal = internal
        self.server = server = internal.viser
        self.address = internal.address
        self.public_url, self.invite_link = public_url, invite_link
        self.reference: Cycle | None = None
        self.draw_unwatched = draw_unwatched
        self._recorder = recorder or TurnRecorder()    # records HTML turns off the live server
        self._owns_recorder = recorder is None
        self._loop_safe()
        self.scene = MechanismScene(server, snap.cycle)
        self.failure = FailureOverlay(server, self.scene.meshes)
        self.gui: GuiHandles = make_gui(server, snap.design, slowdown,
                                        self.share_link(snap.design), invite_link)
        self.panels: list[Panel] = [self._add_panel(factory) for factory in PANELS]
        self.views: dict[int, ViewHandles] = {}
        self.stage_cpu_s: dict[str, float] = {}
        self._phase = 0.0              # crank turns shown, 0..1
        self._applied = -1             # newest generation on screen
        self._refusal: str | None = None    # banner of the last refused change, if newer
        self._framed_for: int | None = None     # the parts a new page's camera was fit to
        self._frame_mark = -1          # the broadcast message id of the last frame sent
        self._apply_lock = threading.RLock()
        self._view_lock = threading.Lock()     # pages opening at once share the View folder
        self._syncing = threading.local()   # set while this thread sets widgets itself
        self._stop = threading.Event()
        self._param_names = {compat.handle_uuid(h): n for n, h in self.gui.params.items()}
        self.settle_s = SETTLE_S            # quiet time before every widget is sent again
        self.settled_at = 0.0               # receive time of the last browser change settled
        self._settle = LatestJob(self._settle_when_quiet, self._settled,
                                 name=f"flaplab-settle room {room.id}")
        self.guard = InboundGuard(server, self._check_input, self._refused,
                                  received=lambda: self._settle.submit(time.monotonic()),
                                  take=self._take)
        self.tabs = TabWatch(self.panels, everything=draw_unwatched)
        self._wire()
        room.subscribe(self._on_snapshot)
        self._draw(room.snapshot)           # the newest, even if it changed meanwhile
        self._thread = threading.Thread(target=self._animate, daemon=True,
                                        name=f"flaplab-animation-{room.id[:6]}")
        self._thread.start()

    def _add_panel(self, factory: PanelFactory) -> Panel:
        """A tab of the left panel (after Plots) and the panel that fills it."""
        tab = self.gui.left.add_tab(factory.name, getattr(factory, "icon", None))
        with tab:
            self.server.gui.add_html(tab_marker(factory.name))
        return factory(self.server, tab, self.room)

    @property
    def forces(self) -> ForcesPanel:
        return self._panel(ForcesPanel)

    @property
    def map_tab(self) -> MapTab:
        return self._panel(MapTab)

    @property
    def map_panel(self):
        return self.map_tab.panel

    @property
    def analysis(self) -> AnalysisTab:
        return self._panel(AnalysisTab)

    @property
    def synthesis(self):
        return self.analysis.synthesis

    @property
    def jacobian(self):
        return self.analysis.jacobian

    def _panel(self, kind: type):
        return next(p for p in self.panels if isinstance(p, kind))

    def wait_idle(self, timeout: float) -> bool:
        """Wait until the room has drawn its newest design and every panel's background work
        is done (tests, benchmarks); False on timeout."""
        deadline = time.monotonic() + timeout
        if not self.room.wait_idle(timeout):
            return False
        return all(panel.wait_idle(max(0.0, deadline - time.monotonic()))
                   for panel in self.panels if hasattr(panel, "wait_idle"))

    @property
    def generation(self) -> int:
        """Generation of the snapshot on screen."""
        return self._applied

    def stop(self) -> None:
        """Stop listening to the room, the animation thread, the panels and the server."""
        self._stop.set()
        self.room.unsubscribe(self._on_snapshot)
        self._thread.join(JOIN_TIMEOUT_S)
        for panel in self.panels:
            stop = getattr(panel, "stop", None)
            if stop is not None:
                stop()
        self._settle.stop()
        if self._owns_recorder:
            self._recorder.close()
        self._internal.stop()

    # ------------------------------------------------------------------ wiring

    def _wire(self) -> None:
        g = self.gui
        for name, handle in g.params.items():        # browsers' values come through _take
            handle.on_update(lambda e, n=name: e.client is None and self.propose(
                n, e.target.value))
        g.preset.on_update(lambda e: e.client is None and self.load_preset(e.target.value))
        g.reset.on_click(lambda e: self.load_preset(reset_target(self.room.design), e.client))
        g.playing.on_update(lambda e: self.set_playing(e.target.value))
        g.crank_angle.on_update(lambda e: self.scrub(e.target.value))
        g.slowdown.on_update(lambda e: self._show_speed_note())
        g.share.link.on_update(lambda e: self._show_link())
        g.share.invite.on_update(lambda e: self._show_link())
        for kind, button in g.share.downloads.items():
            button.on_click(lambda e, k=kind: self.send_download(k, e.client))
        g.compare.pin.on_click(lambda e: self.pin_reference())
        g.compare.clear.on_click(lambda e: self.clear_reference())
        g.forces, g.map = self.forces.h, self.map_tab.h
        g.synthesis, g.jacobian = self.analysis.synthesis_h, self.analysis.jacobian_h
        g.map.pick.on_update(lambda e: self.pick_cell(e.target.value, e.client))
        wire_typed(g, input_handles(g), self.propose, self._refused)   # what boxes cannot read
        compat.websock_server(self.server).on_client_connect(self._page_opens)
        self.server.on_client_connect(self._add_view)
        self.server.on_client_disconnect(self._remove_view)

    def _loop_safe(self) -> None:
        """viser's asyncio events are set on its own loop (`app.viewer.loopsafe`)."""
        self._loop, self._loop_thread = loop_of(self.server)
        make_loop_safe(compat.broadcast_buffer(self.server), self._loop,
                       self._loop_thread)

    def _page_opens(self, connection) -> None:
        """A page's socket opened (in viser's loop, before it is sent anything): its
        buffer's events are made loop-safe and the camera it opens with is fitted."""
        make_loop_safe(connection.get_message_buffer(), self._loop, self._loop_thread)
        try:
            self._frame_new_page()
        except Exception:
            log.exception("room %s: fitting the opening camera failed", self.room.id)

    def _add_view(self, client: viser.ClientHandle) -> None:
        """A new browser: its own view controls and tab report; the screen catches up with
        the room if nobody was watching."""
        with self._view_lock:          # viser's folder context is not for two threads at once
            view = add_view_controls(client, self.gui.view)
            self.tabs.add(client, self.gui.view)
        view.show_axes.on_update(lambda e: self.scene.show_axes(e.target.value, client))
        view.show_trails.on_update(lambda e: self.scene.show_trails(e.target.value, client))
        view.frame_view.on_click(lambda e: self.frame_view(client))
        view.zoom_tips.on_click(lambda e: self.zoom_to_tips(client))
        self.views[client.client_id] = view
        self._draw(self.room.snapshot)

    def _remove_view(self, client: viser.ClientHandle) -> None:
        self.views.pop(client.client_id, None)
        self.tabs.remove(client.client_id)

    # ------------------------------------------------------------------ the update fan-out

    def _on_snapshot(self, snap: Snapshot) -> None:
        if not self._stop.is_set():
            self._draw(snap)

    def _watched(self) -> bool:
        return self.draw_unwatched or bool(self.server.get_clients())

    def _draw(self, snap: Snapshot) -> None:
        """Show an accepted snapshot everywhere: only what changed, and nothing for nobody."""
        with self._apply_lock:
            if snap.generation <= self._applied or not self._watched():
                return
            old, self._applied = self.scene.cycle, snap.generation
            first = not self.stage_cpu_s
            moved = first or old.flap_deg is not snap.cycle.flap_deg   # a new motion
            rebuild = _geometry(snap.design) != _geometry(old.design)
            stages, t = {}, time.thread_time()
            if moved:   # readouts alone first: viser's page applies a GUI-only batch at
                # once, one with scene updates at its next frame (bench_browser --breakdown)
                with self.server.atomic():
                    assign(self.gui.readouts, content=readouts(snap.cycle))
                self.server.flush()
            with self.server.atomic():
                self._draw_scene(snap.cycle, old, moved, rebuild, first)
                t = _lap(stages, "scene", t)
                if moved or first:
                    self._draw_plots(snap.cycle)
                t = _lap(stages, "plots", t)
                self._draw_text(snap, moved or first)
                t = _lap(stages, "text", t)
                for panel in self.panels:
                    panel.on_snapshot(snap)
                if not self.gui.playing.value:
                    self._show_sample(flush=False)
                t = _lap(stages, "panels", t)
            self.server.flush()
            self.stage_cpu_s = stages

    def _draw_scene(self, cycle: Cycle, old: Cycle, moved: bool, rebuild: bool,
                    first: bool) -> None:
        if moved or rebuild or first:
            self.scene.set_cycle(cycle, rebuild)
        else:
            self.scene.cycle = cycle             # the same motion: nothing on screen moves
        if first or failures_of(cycle) != failures_of(old) or (rebuild and failures_of(cycle)):
            self.failure.show(cycle)

    def _draw_plots(self, cycle: Cycle) -> None:
        g = self.gui
        for key, spec in PLOTS.items():
            assign_series(g.plots[key], "data", chart_data(spec, cycle, self.reference))
        assign(g.stroke_plane, content=stroke_plane_html(cycle, self.reference))
        assign(g.legend, content=legend_html(self.scene.speed_top_m_s))

    def _draw_text(self, snap: Snapshot, moved: bool) -> None:
        g, cycle = self.gui, snap.cycle
        if moved:
            assign(g.readouts, content=readouts(cycle))
            assign(g.compare.diffs, content=compare_markdown(cycle, self.reference))
        self._refusal = None                       # the next change clears it
        assign(g.status, content=status(cycle, snap.generation, design_label(cycle.design)))
        assign(g.lesson, content=lesson(cycle))
        self._show_speed_note()
        self._sync_inputs(cycle.design, snap.generation)
        self._show_link()


def start_viewer(room: Room, slowdown: float = DEFAULT_SLOWDOWN,
                 public_url: str | None = None, recorder: TurnRecorder | None = None,
                 invite_link: str = "", draw_unwatched: bool = False) -> Viewer:
    """Serve the viewer of `room` on a private internal server and return it.

    The server has no TCP port: only the public service's proxy can reach it (see
    `app.guarded_viser`), at `Viewer.address`. `public_url` (e.g. "http://127.0.0.1:8000/")
    makes the share link absolute; `invite_link` is the room's own address, shown as the
    "invite to this room" link. `recorder` records the HTML downloads (default: the
    viewer's own, started on first use); it never records on the live server.
    `draw_unwatched` draws every change even with no browser open, every panel as shown
    (tests that look at the server's side without a page).
    """
    internal = start_server(label="FlapLab")
    try:
        return Viewer(room, internal, slowdown, public_url, recorder, invite_link,
                      draw_unwatched)
    except BaseException:
        internal.stop()
        raise


def _geometry(design: Design) -> dict:
    """Everything the meshes depend on: the design without its drive, mass and aero."""
    out = design.as_dict()
    for name in ("crank_hz", "part_density_g_cm3", "wing_areal_density_g_m2",
                 "vehicle_mass_g", "wing_pitch_deg"):
        out.pop(name, None)
    return out


def _lap(stages: dict[str, float], name: str, since: float) -> float:
    now = time.thread_time()
    stages[name] = now - since
    return now
