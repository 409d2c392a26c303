"""Benchmark of the viewer: update latency and bytes, mesh step, frames, live map, map image.

Run: .venv/bin/python benchmarks/bench_viewer.py [--repeats 60]

Pages are raw websocket clients (subprotocol viser-v<version>) in this process that count
every byte viser sends them; no browser renders anything, so these are server-side numbers.
Each figure is printed next to a baseline measured in the same run (the ratio carries across
machines, the absolute time does not):
- update, server: from assigning a slider's `.value` to the return of the call, which has
  solved the cycle, placed what changed, queued everything and flushed it. Baseline: `solve`
  alone for the same designs (the floor), and the landed figures (below).
- update, received: from the assignment until the last byte of the update reached a page,
  including the Jacobian panel, which is evaluated in the background after the update.
- mesh step: moving and scaling the pieces (this code) against rebuilding every part's
  vertices and resending them through viser's setters (the landed path, rebuilt here on the
  same server in a hidden subtree).
- frame: one `show_sample` (poses of the three moving bodies, atomic, flushed).
- sustained fps: frames produced back to back (server bound), and the highest paced rate at
  which the slowest page still got at least 95 % of the frames as separate messages.
- live map: from a design change to the repainted map flushed (default grid), the map's bytes,
  and slider latency while the map follows a drag (one value every 50 ms).
- map image: palette PNG by Pillow and viridis from `cmap` against the landed hand-written
  RGB PNG writer and 5-anchor ramp (copied here as the baseline), and viser's own encoder.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import struct
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import viser
import zstandard
from PIL import Image
from viser._image_encoding import cv2_imencode_with_fallback
from websockets.sync.client import connect, unix_connect

# Only what the baseline commit has too (it is imported by `--sliders-only` runs of it); the
# rest of the app is imported where it is used.
from app.kinematics import PRESETS, solve
from app.kinematics.sweep import sweep
from app.rooms import Room
from app.viewer import start_viewer

#: The viewer before issue 11's work (rebuilt meshes, float64 charts, a still map): its slider
#: figures are measured again in every run, in a subprocess on `git archive` of it.
BASELINE_REF = "7f0b13a"
QUIET_S = 0.03          # no byte for this long: the update is complete


def viewer_address(viewer) -> str | int:
    """Where a viewer listens: its Unix socket now, its TCP port in the baseline commit."""
    return getattr(viewer, "address", None) or viewer.port


class Page:
    """A raw websocket client that records (time, bytes) of every message it receives."""

    def __init__(self, address: str | int):
        """`address`: a viewer's Unix socket (behind the door), or the TCP port of a baseline
        commit's viewer, which had one."""
        self.log: list[tuple[float, int]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        protocols = [f"viser-v{viser.__version__}"]
        if isinstance(address, int):
            self._ws = connect(f"ws://127.0.0.1:{address}", subprotocols=protocols,
                               max_size=None)
        else:
            from app.guarded_viser import door_header

            self._ws = unix_connect(address, uri="ws://flaplab.internal/",
                                    additional_headers=door_header(), subprotocols=protocols,
                                    max_size=None)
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
            with self._lock:
                self.log.append((time.perf_counter(), len(msg)))

    def since(self, t0: float) -> list[tuple[float, int]]:
        with self._lock:
            return [e for e in self.log if e[0] >= t0]

    def close(self) -> None:
        self._stop.set()
        self._ws.close()
        self._thread.join(2.0)


def settle(pages: list[Page], quiet: float = 0.3, limit: float = 10.0) -> None:
    """Wait until no page has received anything for `quiet` seconds."""
    deadline = time.perf_counter() + limit
    while time.perf_counter() < deadline:
        last = max((p.log[-1][0] for p in pages if p.log), default=0.0)
        if time.perf_counter() - last > quiet:
            return
        time.sleep(0.02)


def measure_updates(viewer, pages: list[Page], name: str, values: list[float]) -> dict:
    """Assign `values` to slider `name` one by one; per update: times and bytes per page.

    "cpu" is the calling thread's CPU time for the update (`time.thread_time`): the update's
    own work, less stretched than wall time when other processes share the cores.
    """
    handle = viewer.gui.params[name]
    server_ms, cpu_ms, received_ms, sizes = [], [], [], []
    for value in values:
        settle(pages, quiet=QUIET_S)
        t0, c0 = time.perf_counter(), time.thread_time()
        handle.value = value
        server_ms.append(1e3 * (time.perf_counter() - t0))
        cpu_ms.append(1e3 * (time.thread_time() - c0))
        time.sleep(QUIET_S)
        settle(pages, quiet=QUIET_S)
        log = pages[0].since(t0)
        received_ms.append(1e3 * (log[-1][0] - t0) if log else float("nan"))
        sizes.append(sum(n for _, n in log))
    return {"server": server_ms, "cpu": cpu_ms, "received": received_ms, "bytes": sizes}


def measure_frames(viewer, n: int) -> list[float]:
    cost = []
    for i in range(n):
        t0 = time.perf_counter()
        viewer.scene.show_sample(i % viewer.scene.cycle.samples)
        cost.append(1e3 * (time.perf_counter() - t0))
    return cost


def burst_rate(viewer, pages: list[Page], seconds: float = 1.0) -> float:
    """Frames back to back for `seconds`: frames/s the server can produce (pages attached)."""
    settle(pages, quiet=0.1)
    t0 = time.perf_counter()
    frames = 0
    while time.perf_counter() - t0 < seconds:
        viewer.scene.show_sample(frames % viewer.scene.cycle.samples)
        frames += 1
    rate = frames / (time.perf_counter() - t0)
    settle(pages, quiet=0.3)
    return rate


def paced_delivery(viewer, pages: list[Page], fps: float, seconds: float = 1.0) -> float:
    """Frames at `fps` for `seconds`; share of them that reached the slowest page as their own
    message (viser merges frames a page falls behind on, so 1.0 means every frame arrived)."""
    settle(pages, quiet=0.1)
    t0 = time.perf_counter()
    n = int(fps * seconds)
    for i in range(n):
        viewer.scene.show_sample(i % viewer.scene.cycle.samples)
        time.sleep(max(0.0, t0 + (i + 1) / fps - time.perf_counter()))
    settle(pages, quiet=0.3)
    return min(len(p.since(t0)) for p in pages) / n


def stats(values: list[float]) -> str:
    a = np.asarray(values, dtype=float)
    missed = int(np.isnan(a).sum())
    a = a[~np.isnan(a)]
    text = f"p50 {np.median(a):7.2f}  p95 {np.percentile(a, 95):7.2f}  max {a.max():7.2f}"
    return text + (f"  ({missed} not seen)" if missed else "")


def p50_p95(values: list[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return float(np.nanmedian(a)), float(np.nanpercentile(a, 95))


def measure_solve(designs) -> tuple[list[float], list[float]]:
    """The floor: `solve` at the viewer's samples for each design: (wall, CPU) ms."""
    wall, cpu = [], []
    for design in designs:
        t0, c0 = time.perf_counter(), time.thread_time()
        solve(design, 360)
        wall.append(1e3 * (time.perf_counter() - t0))
        cpu.append(1e3 * (time.thread_time() - c0))
    return wall, cpu


def measure_mesh_steps(viewer, pages: list[Page], designs) -> dict:
    """Per design: the scene's placement step, and the landed step (every part's vertices
    rebuilt and set through viser's setters on plain meshes), each atomic and flushed."""
    from app import meshes
    from app.meshes import part_meshes

    caches = [f for f in (getattr(meshes, n, None) for n in ("_layouts", "moving_shapes"))
              if hasattr(f, "cache_clear")]
    server, scene = viewer.server, viewer.scene
    legacy = {name: server.scene.add_mesh_simple(f"/bench_legacy/{name}", part.vertices,
                                                 part.faces, visible=False)
              for name, part in part_meshes(designs[-1]).items()}
    out = {"new": [], "legacy": [], "new_bytes": [], "legacy_bytes": []}
    try:
        for design in designs:
            for kind in ("legacy", "new"):
                settle(pages, quiet=QUIET_S)
                for cache in caches:          # both pay for the design's reference geometry
                    cache.cache_clear()
                t0 = time.perf_counter()
                with server.atomic():
                    if kind == "new":
                        scene._place(design)
                    else:
                        for name, part in part_meshes(design).items():
                            legacy[name].vertices = part.vertices
                server.flush()
                out[kind].append(1e3 * (time.perf_counter() - t0))
                time.sleep(QUIET_S)
                settle(pages, quiet=QUIET_S)
                out[f"{kind}_bytes"].append(sum(n for _, n in pages[0].since(t0)))
    finally:
        for handle in legacy.values():
            handle.remove()
        scene._place(viewer.shared.design)
    return out


def measure_live_map(viewer, pages: list[Page], radii: list[float]) -> dict:
    """A live map of the default grid (hinge angle x rod length, around the design): from a
    design change to the repainted map flushed, and the bytes of that map update."""
    from app.viewer.gui import label
    from app.viewer.panels import MAP_DEFAULT

    m, panel = viewer.gui.map, viewer.map_panel
    m.live.value = True
    m.x.param.value, m.y.param.value = label("hinge_angle_deg"), label("rod_length_mm")
    m.x.cells.value = m.y.cells.value = MAP_DEFAULT[2]
    panel.compute()
    assert panel.job.wait_idle(30.0)
    out = {"repaint": [], "map": [], "sweep": [], "bytes": [], "figure": []}
    zstd = zstandard.ZstdCompressor(level=1)             # as viser compresses text
    for radius in radii:
        settle(pages, quiet=QUIET_S)
        t0 = time.perf_counter()
        viewer.shared.propose(viewer.shared.design.replace(crank_radius_mm=radius))
        asked = time.perf_counter()          # the update is on screen, the map requested
        assert panel.job.wait_idle(30.0)
        out["repaint"].append(1e3 * (time.perf_counter() - t0))
        out["map"].append(1e3 * (time.perf_counter() - asked))
        time.sleep(QUIET_S)
        settle(pages, quiet=QUIET_S)
        out["bytes"].append(sum(n for _, n in pages[0].since(t0)))
        out["figure"].append(len(zstd.compress(m.figure.content.encode())))
        req = panel.request
        t0 = time.perf_counter()
        sweep(req.base, req.x_param, req.x_values, req.y_param, req.y_values)
        out["sweep"].append(1e3 * (time.perf_counter() - t0))
    return out


def measure_drag(viewer, name: str, values: list[float], interval_s: float = 0.05) -> list:
    """Slider values every `interval_s` (a drag) without waiting for anything between them;
    server time of each update, ms (the live map recomputes in the background meanwhile)."""
    handle, out = viewer.gui.params[name], []
    for value in values:
        t0 = time.perf_counter()
        handle.value = value
        out.append(1e3 * (time.perf_counter() - t0))
        time.sleep(max(0.0, interval_s - (time.perf_counter() - t0)))
    viewer.map_panel.job.wait_idle(30.0)
    return out


def legacy_png(rgb: np.ndarray) -> bytes:
    """The landed hand-written encoder (8-bit RGB, no filter, zlib level 6): the baseline."""
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, 3 * w)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))


LEGACY_ANCHORS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98],
                           [253, 231, 37]], float)


def legacy_ramp(t: np.ndarray) -> np.ndarray:
    """The landed hand-written 5-anchor viridis ramp: the baseline."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0) * (len(LEGACY_ANCHORS) - 1)
    lo = np.minimum(t.astype(int), len(LEGACY_ANCHORS) - 2)
    frac = (t - lo)[..., None]
    rgb = LEGACY_ANCHORS[lo] * (1.0 - frac) + LEGACY_ANCHORS[lo + 1] * frac
    return np.round(rgb).astype(np.uint8)


def best_ms(fn, repeats: int = 20) -> tuple[float, object]:
    fn()
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(1e3 * (time.perf_counter() - t0))
    return float(np.median(times)), out


def map_image_rows(n: int) -> dict[str, tuple[float, object]]:
    """name -> (median ms, output) of colouring and encoding an n x n map of the prototype."""
    from app.viewer.gui import label
    from app.viewer.mapview import VALUE_COLORS, map_html, map_indices, png_bytes

    m = sweep(PRESETS["paper-prototype"], "crank_radius_mm", np.linspace(0.2, 5.0, n),
              "rod_length_mm", np.linspace(2.0, 30.0, n))
    values = m.flap_pp_deg
    lo, hi = np.nanmin(values), np.nanmax(values)
    t = np.nan_to_num((values - lo) / (hi - lo))

    def lut():
        return VALUE_COLORS[np.round(t * (len(VALUE_COLORS) - 1)).astype(int)]

    rgb = lut()
    indices = map_indices(m, "flap_pp_deg")
    rows = {
        "ramp (landed, hand-written)": best_ms(lambda: legacy_ramp(t)),
        "viridis LUT (cmap)": best_ms(lut),
        "RGB PNG (landed, hand-written)": best_ms(lambda: legacy_png(rgb)),
        "RGB PNG (viser's encoder: imageio)": best_ms(
            lambda: cv2_imencode_with_fallback("png", rgb, None, "rgb")),
        "palette PNG (Pillow, this code)": best_ms(lambda: png_bytes(indices)),
        "palette indices of the cells (this code)": best_ms(
            lambda: map_indices(m, "flap_pp_deg")),
        "whole figure: PNG, read-outs, legends": best_ms(
            lambda: map_html(m, "flap_pp_deg", label, 1, "pick")),
    }
    decoded = Image.open(io.BytesIO(rows["palette PNG (Pillow, this code)"][1])).convert("RGB")
    assert np.asarray(decoded).shape == (n, n, 3)            # a real PNG of the map
    return rows


def map_image_table() -> None:
    """Colour + encode a map's cells: this code against the landed code and viser's encoder."""
    from app.viewer.panels import MAP_DEFAULT

    print("\nmap image: colour the cells and encode the PNG, median ms (bytes)")
    for n in (MAP_DEFAULT[2], 200):
        rows = map_image_rows(n)
        base_ms = rows["RGB PNG (landed, hand-written)"][0]
        base_color = rows["ramp (landed, hand-written)"][0]
        print(f"  {n} x {n} cells:")
        for name, (ms, out) in rows.items():
            png = isinstance(out, bytes)
            size = f" ({len(out)} B)" if png else ""
            ratio = ms / (base_ms if png else base_color)
            same = "" if isinstance(out, str) else f"  x{ratio:.2f} of the landed one"
            print(f"    {name:38s} {ms:7.3f} ms{size}{same}")


SLIDERS = {"geometry (crank_radius_mm)": "crank_radius_mm", "drive (crank_hz)": "crank_hz"}


def slider_values(name: str, repeats: int) -> list[float]:
    if name == "crank_radius_mm":
        return [1.5 + 0.05 * (i % 10 + 1) for i in range(repeats)]
    return [20.0 + (i % 10) for i in range(repeats)]


def slider_figures(viewer, pages: list[Page], repeats: int, forces: bool = True) -> dict:
    """Per slider: {"server", "cpu", "received", "bytes"} lists (see `measure_updates`);
    without `forces`, with the Forces panel's update (if the viewer has one) left out, as
    in the baseline commit, which has none."""
    panel = getattr(viewer, "forces", None)
    if panel is not None and not forces:
        panel.on_cycle = lambda cycle: None
    try:
        return {what: measure_updates(viewer, pages, name, slider_values(name, repeats))
                for what, name in SLIDERS.items()}
    finally:
        if panel is not None:
            panel.__dict__.pop("on_cycle", None)


def sliders_only(repeats: int) -> None:
    """Print the slider figures of the `app` on the path as one JSON line (baseline runs)."""
    viewer = start_viewer(Room())
    viewer.gui.playing.value = False
    pages = [Page(viewer_address(viewer))]
    try:
        settle(pages, quiet=0.5)
        print(json.dumps(slider_figures(viewer, pages, repeats)))
    finally:
        pages[0].close()
        viewer.stop()


def baseline_figures(ref: str, repeats: int) -> dict | None:
    """`sliders_only` of commit `ref`'s app in a subprocess, or None without git or `ref`."""
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(root), "archive", ref, "app"],
                             capture_output=True, check=False)
    if archive.returncode != 0:
        return None
    with tempfile.TemporaryDirectory(prefix="flaplab-baseline-") as tmp:
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(tmp, filter="data")
        run = subprocess.run(
            [sys.executable, __file__, "--sliders-only", "--repeats", str(repeats)],
            env={**os.environ, "PYTHONPATH": tmp}, capture_output=True, text=True,
            timeout=900, check=False)
    lines = [line for line in run.stdout.splitlines() if line.startswith("{")]
    return json.loads(lines[-1]) if run.returncode == 0 and lines else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=60, help="updates per slider")
    parser.add_argument("--baseline", default=BASELINE_REF,
                        help="git ref whose slider figures are measured as the baseline")
    parser.add_argument("--sliders-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sliders_only:
        sliders_only(args.repeats)
        return
    load = os.getloadavg()[0]
    baseline = baseline_figures(args.baseline, args.repeats)
    viewer = start_viewer(Room())
    viewer.gui.playing.value = False        # only our updates on the wire
    pages = [Page(viewer.address)]
    try:
        settle(pages, quiet=0.5)
        print(f"viewer on {viewer_address(viewer)}, 1 page connected, "
              f"{viewer.shared.samples} samples per cycle; load average {load:.1f} "
              f"(2 cores: above 2, every time here is stretched)")
        base = viewer.shared.design
        radii = slider_values("crank_radius_mm", args.repeats)
        floor, floor_cpu = measure_solve([base.replace(crank_radius_mm=r) for r in radii])
        print(f"\nfloor: solve(360) of the same designs (ms)        {stats(floor)}")
        print(f"  ... its CPU time (ms)                       {stats(floor_cpu)}")
        with_forces = slider_figures(viewer, pages, args.repeats)
        figures = slider_figures(viewer, pages, args.repeats, forces=False)
        if hasattr(viewer, "forces"):
            print("\nwith the Forces panel (forces of every cycle, three more charts):")
            for what, r in with_forces.items():
                print(f"  {what:28s} server {stats(r['server'])}")
                print(f"  {'':28s} CPU    {stats(r['cpu'])}, "
                      f"{statistics.median(r['bytes']):.0f} B")
            print("the rest without it (the baseline commit has no Forces panel):")
        for what, r in figures.items():
            p50, p95 = p50_p95(r["server"])
            size = statistics.median(r["bytes"])
            print(f"\nslider change, {what}, {len(r['server'])} updates")
            print(f"  server: set -> solved, placed, sent (ms)    {stats(r['server'])}")
            print(f"  ... its CPU time in the calling thread (ms) {stats(r['cpu'])}")
            print(f"  page:   set -> last byte received (ms)      {stats(r['received'])}")
            print(f"  bytes sent per update to one page          median {size:.0f}")
            print(f"  minus the solve floor (p50): server {p50 - float(np.median(floor)):.2f} ms, "
                  f"CPU {float(np.median(r['cpu'])) - float(np.median(floor_cpu)):.2f} ms")
            if baseline is None:
                print(f"  (no baseline: {args.baseline} is not in this checkout's git)")
                continue
            b = baseline[what]
            b50, b95 = p50_p95(b["server"])
            c50, c95 = p50_p95(r["cpu"])
            bc50, bc95 = p50_p95(b["cpu"])
            bsize = statistics.median(b["bytes"])
            print(f"  baseline {args.baseline}, same run: server p50 {b50:.2f}  p95 {b95:.2f} ms,"
                  f" {bsize:.0f} B -> now x{p50 / b50:.2f} p50, x{p95 / b95:.2f} p95, "
                  f"x{size / bsize:.2f} bytes")
            print(f"  baseline CPU p50 {bc50:.2f}  p95 {bc95:.2f} ms -> now x{c50 / bc50:.2f} p50, "
                  f"x{c95 / bc95:.2f} p95")
        steps = measure_mesh_steps(viewer, pages, [base.replace(crank_radius_mm=r)
                                                   for r in radii[:20]])
        new, old = p50_p95(steps["new"]), p50_p95(steps["legacy"])
        nb, ob = statistics.median(steps["new_bytes"]), statistics.median(steps["legacy_bytes"])
        print("\nmesh step of a geometry change, atomic + flushed, same run:")
        print(f"  landed: rebuild every part, resend vertices  p50 {old[0]:6.2f}  p95 "
              f"{old[1]:6.2f} ms, {ob:.0f} B")
        print(f"  now:    move and scale the pieces            p50 {new[0]:6.2f}  p95 "
              f"{new[1]:6.2f} ms, {nb:.0f} B  (x{new[0] / old[0]:.2f} time, "
              f"x{nb / max(ob, 1):.2f} bytes)")
        frame = measure_frames(viewer, 2000)
        print(f"\nanimation frame (3 body poses, atomic + flush), ms  {stats(frame)}")
        for count in (1, 5):
            while len(pages) < count:
                pages.append(Page(viewer.address))
            settle(pages, quiet=0.5)
            burst = burst_rate(viewer, pages)
            delivered = {fps: paced_delivery(viewer, pages, fps) for fps in (30, 60, 120, 240)}
            sustained = max((f for f, share in delivered.items() if share >= 0.95), default=0)
            shares = ", ".join(f"{f} fps {100 * d:.0f}%" for f, d in delivered.items())
            print(f"{count} page(s): server produces {burst:.0f} frames/s back to back; "
                  f"every frame delivered up to {sustained} fps ({shares})")
        while len(pages) > 1:
            pages.pop().close()
        live = measure_live_map(viewer, pages, radii[:20])
        n = viewer.gui.map.x.cells.value
        print(f"\nlive map, {n} x {n} cells (hinge angle x rod length), 20 design changes:")
        print(f"  design change -> map repainted, flushed (ms) {stats(live['repaint'])}")
        print(f"  of which the map: requested -> flushed (ms) {stats(live['map'])}")
        print(f"  of which the sweep alone (ms)               {stats(live['sweep'])}")
        print(f"  bytes per design change to one page, with the map  median "
              f"{statistics.median(live['bytes']):.0f}, of which the map figure "
              f"{statistics.median(live['figure']):.0f} (zstd, as viser sends text)")
        drag = measure_drag(viewer, "crank_radius_mm", radii[:40])
        print(f"  slider updates every 50 ms while it follows (server, ms) {stats(drag)}")
        map_image_table()
    finally:
        for p in pages:
            p.close()
        viewer.stop()


if __name__ == "__main__":
    main()
