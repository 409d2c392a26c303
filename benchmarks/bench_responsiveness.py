"""Responsiveness of the public server under load: /api/health latency while heavy work runs.

    python benchmarks/bench_responsiveness.py [--quick] [--runs N] [--window S]
                                              [--loads NAME...] [--app-root DIR]
                                              [--json FILE] [--baseline-root DIR]

Starts a real server (`python -m app --port 0`: viewer, proxy and API on one loopback port)
in a subprocess, then for each load below probes GET /api/health back to back (one
keep-alive connection) for the load's window and prints p50 / p95 / max latency, medians
over the runs, next to an idle baseline measured the same way in the same server:

  solves   8 clients, each POST /api/solve with 20,000 samples (a 25 MB answer) again and
           again (a client told 429 busy waits the Retry-After it was given)
  sweeps   50 clients at once, each POST /api/sweep of 200 x 200 cells, likewise
  churn    200 viewer websockets opened (through the proxy) and dropped, in bursts
  held     200 viewer websockets opened and held (each reading what viser sends)

Goal: p95 under 50 ms and max under 250 ms under each load. The server's peak resident
memory during each load is printed too. `--app-root` serves another checkout; with
`--baseline-root` the same loads then run against a server of that checkout (e.g. /work/base,
the landed main) in the same run, and its figures stand beside these. Everything runs on
127.0.0.1; every loop is bounded by its window.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import http.client
import json
import os
import re
import statistics
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import msgspec
import viser
import websockets
from viser import _messages

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import Rows, arguments  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SUBPROTOCOL = f"viser-v{viser.__version__}"
PROBE_TIMEOUT_S = 30.0
GOAL_P95_MS, GOAL_MAX_MS = 50.0, 250.0
SOCKETS = 200
SETTLE_S = 5.0          # after the server prints its address, before the first probe


# ---------------------------------------------------------------- the server


@contextlib.contextmanager
def server(root: Path = ROOT):
    """`python -m app --port 0` of the checkout at `root`, in a subprocess; yields
    (host, port, pid)."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0"], cwd=root, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            match = re.search(r"open http://([\d.]+):(\d+)/", line)
            if match:
                break
            if not line and proc.poll() is not None:
                raise RuntimeError("the server did not start")
        else:
            raise RuntimeError("the server did not print its address")
        threading.Thread(target=proc.stdout.read, daemon=True).start()   # keep the pipe drained
        time.sleep(SETTLE_S)     # start-up work (the compiled sweep's warm-up) done
        yield match.group(1), int(match.group(2)), proc.pid
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()


def rss_mb(pid: int) -> float:
    """The process's resident memory now (MB)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


# ---------------------------------------------------------------- the probe


def probe(host: str, port: int, stop: threading.Event, latencies: list[float]) -> None:
    """GET /api/health back to back until `stop`; latencies in ms (a failure counts as the
    time it took, at least the timeout's)."""
    conn = http.client.HTTPConnection(host, port, timeout=PROBE_TIMEOUT_S)
    while not stop.is_set():
        start = time.perf_counter()
        try:
            conn.request("GET", "/api/health")
            response = conn.getresponse()
            response.read()
            ok = response.status == 200
        except (OSError, http.client.HTTPException):
            ok = False
        elapsed = (time.perf_counter() - start) * 1e3
        latencies.append(elapsed if ok else max(elapsed, PROBE_TIMEOUT_S * 1e3))
        if not ok:
            conn.close()
            conn = http.client.HTTPConnection(host, port, timeout=PROBE_TIMEOUT_S)
        time.sleep(0.005)
    conn.close()


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


# ---------------------------------------------------------------- the loads


def post_loop(host: str, port: int, path: str, body: dict, stop: threading.Event,
              counts: Counter) -> None:
    """POST `body` again and again until `stop`, reading each answer; on 429 wait the
    Retry-After it gives (bounded by the window)."""
    payload = json.dumps(body).encode()
    conn = http.client.HTTPConnection(host, port, timeout=120)
    while not stop.is_set():
        try:
            conn.request("POST", path, payload, {"content-type": "application/json"})
            response = conn.getresponse()
            size = len(response.read())
        except (OSError, http.client.HTTPException) as err:
            counts[type(err).__name__] += 1
            conn.close()
            conn = http.client.HTTPConnection(host, port, timeout=120)
            continue
        counts[response.status] += 1
        counts["MB"] += size / 1e6
        if response.status == 429:
            stop.wait(float(response.getheader("Retry-After", "1")))
    conn.close()


def posting(clients: int, path: str, body: dict) -> Callable:
    def load(host: str, port: int, stop: threading.Event, counts: Counter) -> None:
        threads = [threading.Thread(target=post_loop, args=(host, port, path, body, stop,
                                                             counts)) for _ in range(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    return load


def camera_frame() -> bytes:
    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 1.0), fov=1.0, near=0.01, far=100.0,
        image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(message.as_serializable_dict())


async def _socket(url: str, hold: asyncio.Event | None, counts: Counter) -> None:
    """One viewer socket: open, send a camera, read; drop at once or when `hold` is set."""
    try:
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=30,
                                      max_size=None, compression=None) as ws:
            counts["opened"] += 1
            await ws.send(camera_frame())
            if hold is None:
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(ws.recv(), 5)
                return
            reader = asyncio.ensure_future(_drain(ws))
            await hold.wait()
            reader.cancel()
    except (OSError, asyncio.TimeoutError, websockets.WebSocketException) as err:
        counts[type(err).__name__] += 1


async def _drain(ws) -> None:
    with contextlib.suppress(websockets.ConnectionClosed):
        async for _ in ws:
            pass


def sockets(held: bool) -> Callable:
    def load(host: str, port: int, stop: threading.Event, counts: Counter) -> None:
        url = f"ws://{host}:{port}/viewer"

        async def run() -> None:
            if held:
                release = asyncio.Event()
                tasks = [asyncio.ensure_future(_socket(url, release, counts))
                         for _ in range(SOCKETS)]
                while not stop.is_set():
                    await asyncio.sleep(0.05)
                release.set()
                await asyncio.gather(*tasks)
                return
            while not stop.is_set():
                await asyncio.gather(*(_socket(url, None, counts) for _ in range(SOCKETS)))
                counts["bursts"] += 1

        asyncio.run(run())
    return load


LOADS = {
    "solves": posting(8, "/api/solve", {"samples": 20_000}),
    "sweeps": posting(50, "/api/sweep", {"x_param": "crank_radius_mm",
                                         "y_param": "rod_length_mm", "nx": 200, "ny": 200}),
    "churn": sockets(held=False),
    "held": sockets(held=True),
}


def measure(host: str, port: int, pid: int, load: Callable | None, window_s: float
            ) -> tuple[list[float], Counter, float]:
    """Health latencies (ms) while `load` runs for `window_s`, its counts, peak RSS (MB)."""
    stop, latencies, counts = threading.Event(), [], Counter()
    worker = threading.Thread(target=load, args=(host, port, stop, counts)) if load else None
    if worker:
        worker.start()
    prober = threading.Thread(target=probe, args=(host, port, stop, latencies))
    prober.start()
    peak, deadline = rss_mb(pid), time.monotonic() + window_s
    while time.monotonic() < deadline:
        time.sleep(0.1)
        peak = max(peak, rss_mb(pid))
    stop.set()
    prober.join()
    if worker:
        worker.join()
    time.sleep(1.0)       # let the server settle before the next load
    return latencies, counts, peak


def measure_tree(root: Path, runs: int, window: float, loads: list[str]
                 ) -> dict[str, list[tuple[float, float, float]]]:
    """(p50, p95, max) health latency (ms) per load and run, on a server of `root`."""
    rows: dict[str, list[tuple[float, float, float]]] = {}
    with server(root.resolve()) as (host, port, pid):
        print(f"{root}: server pid {pid} on {host}:{port}; {runs} run(s) of "
              f"{window:g} s per load; load average {os.getloadavg()[0]:.1f}")
        for _ in range(runs):
            for name in ["idle", *loads]:
                latencies, counts, peak = measure(host, port, pid, LOADS.get(name), window)
                rows.setdefault(name, []).append((percentile(latencies, 0.5),
                                                  percentile(latencies, 0.95), max(latencies)))
                shown = ", ".join(f"{k}: {v:.0f}" for k, v in sorted(counts.items(),
                                                                     key=lambda kv: str(kv[0])))
                print(f"  {name:7s} p50 {rows[name][-1][0]:7.1f} ms  p95 "
                      f"{rows[name][-1][1]:7.1f} ms  max {rows[name][-1][2]:8.1f} ms  "
                      f"({len(latencies)} probes; peak RSS {peak:.0f} MB; {shown})", flush=True)
    return rows


def summary(rows: dict[str, list[tuple[float, float, float]]]) -> dict[str, tuple]:
    return {name: tuple(statistics.median(v[i] for v in values) for i in range(3))
            for name, values in rows.items()}


def main() -> None:
    parser = arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--window", type=float, default=10.0, help="seconds per load")
    parser.add_argument("--loads", nargs="*", default=list(LOADS), choices=list(LOADS))
    parser.add_argument("--app-root", type=Path, default=ROOT, help="checkout to serve")
    args = parser.parse_args()
    runs, window = (1, 3.0) if args.quick else (args.runs, args.window)
    report = Rows(__file__, f"; baseline tree {args.baseline_root}" if args.baseline_root
                  else "")
    now = summary(measure_tree(args.app_root, runs, window, args.loads))
    base = (summary(measure_tree(args.baseline_root, runs, window, args.loads))
            if args.baseline_root else None)
    print(f"\n/api/health latency, medians over {runs} run(s) (goal: p95 < {GOAL_P95_MS:g} ms, "
          f"max < {GOAL_MAX_MS:g} ms)")
    idle = now["idle"][1]
    for name, (p50, p95, worst) in now.items():
        verdict = "" if name == "idle" else (
            "  meets goal" if p95 < GOAL_P95_MS and worst < GOAL_MAX_MS else "  MISSES goal")
        print(f"  {name:7s} p50 {p50:7.1f}  p95 {p95:7.1f}  max {worst:8.1f} ms  "
              f"(p95 {p95 / idle:5.1f}x idle){verdict}")

    def shown(v) -> str:
        return f"{v[0]:.1f} / {v[1]:.1f} / {v[2]:.1f} ms (p50 / p95 / max)"

    for name, values in now.items():
        natural = "" if name == "idle" else shown(now["idle"]) + " idle"
        report.add(f"/api/health under {name}" + ("" if name == "idle" else
                                                   " (goal: p95 < 50 ms, max < 250 ms)"),
                   shown(values), shown(base[name]) if base and name in base else natural)
    report.write(args.json)


if __name__ == "__main__":
    main()
