"""Benchmark of the viewer: update latency, bytes per update, frame cost, sustained frame rate.

Run: .venv/bin/python benchmarks/bench_viewer.py [--repeats 60]

Pages are raw websocket clients (subprotocol viser-v<version>) in this process that count
every byte viser sends them; no browser renders anything, so these are server-side numbers.
Timings:
- update, server: from assigning a slider's `.value` to the return of the call, which has
  solved the cycle, rebuilt what changed, queued everything and flushed it.
- update, received: from the assignment until the last byte of the update reached a page,
  including the Jacobian panel, which is evaluated in the background after the update.
- frame: one `show_sample` (poses of the three moving bodies, atomic, flushed).
- sustained fps: frames produced back to back (server bound), and the highest paced rate at
  which the slowest page still got at least 95 % of the frames as separate messages.
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time

import numpy as np
import viser
from websockets.sync.client import unix_connect

from app.guarded_viser import door_header
from app.state import SharedDesign
from app.viewer import start_viewer

QUIET_S = 0.03          # no byte for this long: the update is complete


class Page:
    """A raw websocket client that records (time, bytes) of every message it receives."""

    def __init__(self, address: str):
        self.log: list[tuple[float, int]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ws = unix_connect(address, uri="ws://flaplab.internal/",
                                additional_headers=door_header(),
                                subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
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
    """Assign `values` to slider `name` one by one; per update: times and bytes per page."""
    handle = viewer.gui.params[name]
    server_ms, received_ms, sizes = [], [], []
    for value in values:
        settle(pages, quiet=QUIET_S)
        t0 = time.perf_counter()
        handle.value = value
        server_ms.append(1e3 * (time.perf_counter() - t0))
        time.sleep(QUIET_S)
        settle(pages, quiet=QUIET_S)
        log = pages[0].since(t0)
        received_ms.append(1e3 * (log[-1][0] - t0) if log else float("nan"))
        sizes.append(sum(n for _, n in log))
    return {"server": server_ms, "received": received_ms, "bytes": sizes}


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
    return f"p50 {np.median(a):7.2f}  p95 {np.percentile(a, 95):7.2f}  max {a.max():7.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=60, help="updates per slider")
    args = parser.parse_args()
    viewer = start_viewer(SharedDesign())
    viewer.gui.playing.value = False        # only our updates on the wire
    pages = [Page(viewer.address)]
    try:
        settle(pages, quiet=0.5)
        print(f"viewer on {viewer.address}, 1 page connected, "
              f"{viewer.shared.samples} samples per cycle")
        radii = [1.5 + 0.05 * (i % 10 + 1) for i in range(args.repeats)]
        hz = [20.0 + (i % 10) for i in range(args.repeats)]
        for label, name, values in (("geometry (crank_radius_mm)", "crank_radius_mm", radii),
                                    ("drive (crank_hz)", "crank_hz", hz)):
            r = measure_updates(viewer, pages, name, values)
            print(f"\nslider change, {label}, {len(values)} updates")
            print(f"  server: set -> solved, rebuilt, sent (ms)   {stats(r['server'])}")
            print(f"  page:   set -> last byte received (ms)      {stats(r['received'])}")
            print(f"  bytes sent per update to one page          "
                  f"median {statistics.median(r['bytes']):.0f}")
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
    finally:
        for p in pages:
            p.close()
        viewer.stop()


if __name__ == "__main__":
    main()
