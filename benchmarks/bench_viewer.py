"""The viewer's update: CPU per stage of one design change, p50 / p95, now and the baseline.

    python benchmarks/bench_viewer.py [--quick] [--json FILE] [--baseline-root /work/base]

One viewer on the paper prototype, one page attached (a raw websocket client in this process
that reads everything viser sends it, as a browser would, through the viewer's socket), the
animation paused so that only the updates go on the wire. Each slider change is assigned
from Python (`handle.value = v`), which solves and draws the update in this thread; its CPU
(`time.thread_time`) is split into stages by timers wrapped around the functions each stage
calls, the same names in both trees:

- solve: `app.rooms.room.room_cycle` (the kinematics; the core engineer's to speed up);
- scene: the scene's `set_cycle` and the failure overlay's `show` (trails, poses, parts);
- plots: the charts' data and the stroke-plane figure (`chart_data`, `stroke_plane_html`);
- text: the readouts, status, lesson, compare, legend, widgets and links;
- forces: the Forces panel's forces of the cycle and their drawing (`forces_of`, the panel's
  update): in the baseline in the update itself, now in the background and only while the
  Forces tab is open somewhere (the default page shows Plots), so given twice now: with the
  default tab, and with the Forces tab open (its background CPU, in whichever thread);
- camera: the camera a new page opens with (in the baseline on every geometry change; now
  when a page opens, timed per page open).

"update without the solve" is the update's whole CPU less the solve: the viewer's part,
whose target is 5 ms at p95 (issue 15). Also: the wall time from the assignment to the
update flushed, the bytes the page received, one animation frame's CPU.
"""

from __future__ import annotations

import argparse
import functools
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import Rows, arguments, ms, now_and_baseline, use_app_root  # noqa: E402

ROOT = use_app_root()

import viser  # noqa: E402

QUIET_S = 0.03          # no byte for this long: the update is complete
STAGES = ("solve", "scene", "plots", "text", "forces", "camera")
#: app.viewer.viewer's names each stage calls (both trees import them there).
TEXT_NAMES = ("readouts", "status", "lesson", "compare_markdown", "legend_html")
PLOT_NAMES = ("chart_data", "stroke_plane_html")


class Page:
    """A raw websocket client on the viewer's socket that records (time, bytes) received."""

    def __init__(self, address: str):
        from websockets.sync.client import unix_connect

        from app.guarded_viser import door_header

        self.log: list[tuple[float, int]] = []
        self._stop = threading.Event()
        self._ws = unix_connect(address, uri="ws://flaplab.internal/",
                                additional_headers=door_header(),
                                subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self._ws.send(camera_message())
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            except Exception:
                return
            self.log.append((time.perf_counter(), len(msg)))

    def bytes_since(self, t0: float) -> int:
        return sum(n for t, n in list(self.log) if t >= t0)

    def quiet(self, quiet: float = QUIET_S, limit: float = 10.0) -> None:
        deadline = time.perf_counter() + limit
        while time.perf_counter() < deadline:
            last = self.log[-1][0] if self.log else 0.0
            if time.perf_counter() - last > quiet:
                return
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._ws.close()
        self._thread.join(2.0)


def camera_message() -> bytes:
    """The first message a page sends (viser counts it as a browser from then on)."""
    import msgspec
    from viser import _messages

    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.1, -0.1, 0.1), fov=1.0, near=0.001, far=10.0,
        look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0), image_height=480,
        image_width=640)
    return msgspec.msgpack.encode(message.as_serializable_dict())


class Timers:
    """CPU seconds per stage, from wrappers (outermost call only, per thread)."""

    def __init__(self):
        self.spent: dict[str, float] = defaultdict(float)
        self._depth = threading.local()

    def wrap(self, stage: str, fn):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            depth = getattr(self._depth, "n", 0)
            self._depth.n = depth + 1
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self._depth.n = depth
                if depth == 0:
                    self.spent[stage] += time.thread_time() - t0
        return timed

    def take(self) -> dict[str, float]:
        out, self.spent = dict(self.spent), defaultdict(float)
        return out


def install(viewer, timers: Timers) -> None:
    """Wrap what each stage calls, in whichever tree this is."""
    import app.rooms.room as room_module
    import app.viewer.forces as forces_module
    import app.viewer.viewer as viewer_module

    room_module.room_cycle = timers.wrap("solve", room_module.room_cycle)
    viewer.scene.set_cycle = timers.wrap("scene", viewer.scene.set_cycle)
    viewer.failure.show = timers.wrap("scene", viewer.failure.show)
    for name in PLOT_NAMES:
        setattr(viewer_module, name, timers.wrap("plots", getattr(viewer_module, name)))
    for name in TEXT_NAMES:
        setattr(viewer_module, name, timers.wrap("text", getattr(viewer_module, name)))
    for name in ("_sync_inputs", "_show_link", "_show_speed_note"):
        setattr(viewer, name, timers.wrap("text", getattr(viewer, name)))
    forces_module.forces_of = timers.wrap("forces", forces_module.forces_of)
    for name in ("on_cycle", "_show"):
        if hasattr(viewer.forces, name):
            setattr(viewer.forces, name, timers.wrap("forces", getattr(viewer.forces, name)))
    for name in ("_frame_new_browsers", "_frame_new_page"):
        if hasattr(viewer, name):
            setattr(viewer, name, timers.wrap("camera", getattr(viewer, name)))


def new_viewer():
    from app.kinematics import PRESETS
    from app.rooms import Room
    from app.viewer import start_viewer

    viewer = start_viewer(Room(PRESETS["paper-prototype"]))
    viewer.gui.playing.value = False
    return viewer


def room_of(viewer):
    return getattr(viewer, "room", None) or viewer.shared


def wait_background(viewer) -> None:
    """The Forces panel's background work (and a room's worker, where there is one)."""
    forces = viewer.forces
    if hasattr(forces, "cycle_job"):
        forces.cycle_job.wait_idle(10.0)
    wait = getattr(room_of(viewer), "wait_idle", None)
    if wait is not None:
        wait(10.0)


def updates(viewer, page: Page, timers: Timers, name: str, values: list[float]) -> dict:
    """Assign `values` to slider `name` one by one: per update, CPU per stage (s), whole
    CPU, wall to flushed (s), bytes the page received."""
    handle = viewer.gui.params[name]
    out: dict[str, list[float]] = defaultdict(list)
    for value in values:
        page.quiet()
        wait_background(viewer)
        timers.take()
        t0, c0 = time.perf_counter(), time.thread_time()
        handle.value = value
        out["wall"].append(time.perf_counter() - t0)
        out["cpu"].append(time.thread_time() - c0)
        wait_background(viewer)
        spent = timers.take()
        for stage in STAGES:
            out[stage].append(spent.get(stage, 0.0))
        out["viewer"].append(out["cpu"][-1] - spent.get("solve", 0.0))
        time.sleep(QUIET_S)
        page.quiet()
        out["bytes"].append(page.bytes_since(t0))
    return dict(out)


def open_tab(viewer, page_count: int, tabs: str) -> bool:
    """Tell the viewer every page shows `tabs` (as the page's script would); False in a tree
    without tab reports."""
    watch = getattr(viewer, "tabs", None)
    if watch is None:
        return False
    for client_id in list(viewer.server.get_clients())[:page_count]:
        watch.report(client_id, tabs)
    return True


def page_opens(viewer, timers: Timers, count: int) -> list[float]:
    """CPU of the camera a new page opens with, per page opened (after a geometry change)."""
    out = []
    for i in range(count):
        viewer.gui.params["crank_radius_mm"].value = 1.6 + 0.1 * (i % 5)
        wait_background(viewer)
        timers.take()
        page = Page(viewer.address)
        deadline = time.perf_counter() + 10.0
        while len(viewer.server.get_clients()) < 2 and time.perf_counter() < deadline:
            time.sleep(0.01)
        page.quiet(0.1)
        out.append(timers.take().get("camera", 0.0))
        page.close()
        time.sleep(0.1)
    return out


def frames(viewer, count: int) -> list[float]:
    out = []
    for i in range(count):
        c0 = time.thread_time()
        viewer.scene.show_sample(i % viewer.scene.cycle.samples)
        out.append(time.thread_time() - c0)
    return out


def measure(quick: bool) -> dict:
    repeats = 12 if quick else 60
    viewer = new_viewer()
    page = Page(viewer.address)
    timers = Timers()
    try:
        deadline = time.perf_counter() + 10.0
        while not viewer.server.get_clients() and time.perf_counter() < deadline:
            time.sleep(0.01)
        page.quiet(0.5)
        install(viewer, timers)
        # Every geometry a new one (no cache helps), as in a drag across the range.
        radii = [round(1.55 + 3.0 * i / repeats, 4) for i in range(repeats)]
        raw = {"geometry": updates(viewer, page, timers, "crank_radius_mm", radii),
               "mass": updates(viewer, page, timers, "wing_areal_density_g_m2",
                               [30.0 + (i % 10 + 1) for i in range(repeats)]),
               "drive": updates(viewer, page, timers, "crank_hz",
                                [20.0 + (i % 10 + 1) for i in range(repeats)])}
        if open_tab(viewer, 1, "Forces,Plots"):
            raw["geometry, Forces tab open"] = updates(
                viewer, page, timers, "crank_radius_mm", list(reversed(radii)))
        raw["camera per page open"] = page_opens(viewer, timers, 3 if quick else 8)
        raw["frame"] = frames(viewer, 200 if quick else 1000)
        return raw
    finally:
        page.close()
        viewer.stop()


def add_rows(rows: Rows, now: dict, base: dict | None) -> None:
    def both(figure: str, get) -> None:
        rows.add(figure, get(now), get(base) if base else "")

    for change in ("geometry", "mass", "drive"):
        label = {"geometry": "geometry change (crank radius)", "mass":
                 "mass change (wing areal density)", "drive": "drive change (crank Hz)"}[change]
        for stage in STAGES:
            both(f"{label}: {stage} CPU", lambda r, s=stage, c=change: ms(r[c][s]))
        both(f"{label}: update without the solve, CPU",
             lambda r, c=change: ms(r[c]["viewer"]))
        both(f"{label}: whole update CPU", lambda r, c=change: ms(r[c]["cpu"]))
        both(f"{label}: set -> flushed, wall", lambda r, c=change: ms(r[c]["wall"]))
        both(f"{label}: bytes to one page",
             lambda r, c=change: f"{sorted(r[c]['bytes'])[len(r[c]['bytes']) // 2]} B")
    if "geometry, Forces tab open" in now:
        for stage in ("forces", "viewer"):
            what = "forces CPU (background)" if stage == "forces" else \
                "update without the solve, CPU"
            rows.add(f"geometry change, Forces tab open: {what}",
                     ms(now["geometry, Forces tab open"][stage]),
                     ms(base["geometry"][stage]) if base else "")
    both("camera of a new page, CPU per page opened (baseline: per geometry change)",
         lambda r: ms(r["camera per page open"]) if r is now else ms(r["geometry"]["camera"]))
    both("animation frame (3 body poses, flushed), CPU", lambda r: ms(r["frame"]))


def main() -> None:
    parser = arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    args = parser.parse_args()
    measured = now_and_baseline(__file__, args, lambda: measure(args.quick))
    if measured is None:
        return
    rows, now, base = measured
    add_rows(rows, now, base)
    rows.write(args.json)


if __name__ == "__main__":
    main()
