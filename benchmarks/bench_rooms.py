"""Rooms: memory per room, server CPU with pages playing, time to the first frame, and
/api/health while viewer sockets are held or churned (issue 8 point 1, issue 9 point 6).

    python benchmarks/bench_rooms.py [--quick] [--json FILE] [--baseline-root DIR] [--only PART]

- memory: RSS of this process with 0, 1, 8 and 32 open rooms (each a real viewer with its
  own viser server), per room.
- CPU: `python -m app` in a subprocess; its CPU (utime + stime from /proc) over a window
  with 8 rooms open and no page (the baseline), then with one page playing in each of them.
  A "page" is a headless websocket client through the public port that sends viser's first
  camera message (so the room counts it as a browser and animates) and reads every frame.
- first frame: GET / -> 303 -> GET /r/<id>/ (viser's page) -> websocket /r/<id> -> the first
  frame, and the frame that ends viser's replay (the page has everything to draw), for fresh
  rooms one after another.
- /api/health: sequential GETs (keep-alive) from this process while another process holds
  200 viewer sockets (reading frames; a refused one tries again every second) on one room
  and spread over 8 rooms, and while it opens and drops 200 sockets at once, over and over;
  the baseline is the same poll on the idle server. The caps (40 per room, 80 in all, 20 new
  per second) turn the rest away.
Medians (and p95 / max for latencies) are printed; the machine is shared, so compare ratios.
With `--baseline-root`, the same figures of that checkout (its server, its rooms), measured in
the same run, stand beside them; without, each figure's idle or empty baseline.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import multiprocessing
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import Rows, arguments, now_and_baseline, use_app_root  # noqa: E402

ROOT = use_app_root()

import httpx  # noqa: E402
import msgspec  # noqa: E402
import viser  # noqa: E402
import zstandard  # noqa: E402
from viser import _messages  # noqa: E402

SUBPROTOCOL = f"viser-v{viser.__version__}"
CLK_TCK = os.sysconf("SC_CLK_TCK")


def rss_mb() -> float:
    with open(f"/proc/{os.getpid()}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS")


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def camera_message() -> bytes:
    message = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.1, -0.1, 0.1), fov=1.0, near=0.001, far=10.0,
        image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0), up_direction=(0, 0, 1))
    return msgspec.msgpack.encode(message.as_serializable_dict())


def has_replay_done(frame: bytes) -> bool:
    start = frame.find(b"\x28\xb5\x2f\xfd")
    inner = zstandard.ZstdDecompressor().decompressobj().decompress(frame[start:])
    return b"ReplayDoneMessage" in inner


# ---------------------------------------------------------------- memory


def bench_memory(counts: list[int]) -> dict:
    from app.kinematics import PRESETS
    from app.rooms import RoomRegistry
    from app.server import TurnRecorder, viewer_factory  # wherever the server takes it from

    recorder = TurnRecorder()
    rooms = RoomRegistry(PRESETS["paper-prototype"], viewer_factory("http://x/", recorder),
                         max_rooms=max(counts))
    rooms.create().face.stop()      # imports and first-use caches out of the measure
    rooms.close_all()
    time.sleep(0.5)
    base, opened, steps = rss_mb(), 0, []
    print(f"memory: {base:.0f} MB with no room (imports loaded)")
    for count in counts:
        while opened < count:
            before = rss_mb()
            rooms.create()
            steps.append(rss_mb() - before)
            opened += 1
        time.sleep(0.5)
        print(f"  {count:3d} rooms: RSS {rss_mb():6.1f} MB, +{(rss_mb() - base) / count:.2f} "
              f"MB per room, threads {len(os.listdir('/proc/self/task'))}")
    print(f"  median step per room: {statistics.median(steps):.2f} MB")
    per_room = (rss_mb() - base) / counts[-1]
    rooms.close_all()
    recorder.close()
    return {"memory_rooms": counts[-1], "memory_per_room_mb": per_room,
            "memory_step_mb": statistics.median(steps), "memory_base_mb": base}


# ---------------------------------------------------------------- a served lab


@contextlib.contextmanager
def served_lab(*options: str):
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0", *options], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        line = proc.stdout.readline()
        url = re.search(r"open (http://\S+)/", line).group(1)
        yield proc, url
    finally:
        proc.terminate()
        proc.wait(30)


async def page(url: str, room_id: str, read: bool = True, hold_s: float = 1e9,
               stats: dict | None = None) -> None:
    """One headless page in a room: camera message, then read frames until `hold_s`."""
    from websockets.asyncio.client import connect

    ws_url = url.replace("http", "ws") + f"/r/{room_id}"
    try:
        async with connect(ws_url, subprotocols=[SUBPROTOCOL], compression=None,
                           max_size=64 * 1024 * 1024, open_timeout=60) as ws:
            await ws.send(camera_message())
            deadline = time.monotonic() + hold_s
            while time.monotonic() < deadline:
                try:
                    await asyncio.wait_for(ws.recv(), max(deadline - time.monotonic(), 0.01))
                except asyncio.TimeoutError:
                    break
                if stats is not None:
                    stats["frames"] = stats.get("frames", 0) + 1
                if not read:
                    await asyncio.sleep(hold_s)
    except Exception as err:                       # turned away, or the server closed it
        if stats is not None:
            stats.setdefault("refused", []).append(type(err).__name__)


def new_ids(url: str, count: int) -> list[str]:
    with httpx.Client(base_url=url, timeout=30) as client:
        return [client.get("/").headers["location"].split("/")[2] for _ in range(count)]


def bench_cpu(window_s: float) -> dict:
    with served_lab() as (proc, url):
        ids = new_ids(url, 8)

        async def open_rooms() -> None:     # open the 8 rooms, then leave them empty
            await asyncio.gather(*(page(url, i, hold_s=1.0) for i in ids))

        asyncio.run(open_rooms())
        time.sleep(2.0)
        start = cpu_seconds(proc.pid)
        time.sleep(window_s)
        idle = (cpu_seconds(proc.pid) - start) / window_s
        stats = [{} for _ in ids]

        async def playing() -> float:
            tasks = [asyncio.create_task(page(url, i, hold_s=window_s + 4, stats=s))
                     for i, s in zip(ids, stats)]
            await asyncio.sleep(3.0)
            before, frames = cpu_seconds(proc.pid), sum(s.get("frames", 0) for s in stats)
            await asyncio.sleep(window_s)
            used = (cpu_seconds(proc.pid) - before) / window_s
            per_page = (sum(s.get("frames", 0) for s in stats) - frames) / window_s / len(ids)
            await asyncio.gather(*tasks)
            print(f"  8 rooms, one page playing in each: {100 * used:.0f} % of a core "
                  f"(baseline, 8 empty rooms: {100 * idle:.1f} %), {per_page:.1f} frames/s "
                  f"per page")
            return used

        print(f"CPU of the server over {window_s:.0f} s windows:")
        used = asyncio.run(playing())
    return {"cpu_playing": used, "cpu_idle": idle}


def bench_first_frame(count: int) -> dict:
    from websockets.sync.client import connect

    firsts, readies = [], []
    with served_lab() as (_, url), httpx.Client(base_url=url, timeout=60) as client:
        for _ in range(count):
            start = time.perf_counter()
            path = client.get("/").headers["location"]
            assert client.get(path).status_code == 200
            with connect(url.replace("http", "ws") + path.rstrip("/"),
                         subprotocols=[SUBPROTOCOL], open_timeout=60,
                         max_size=64 * 1024 * 1024) as ws:
                frame = ws.recv(timeout=60)
                firsts.append(time.perf_counter() - start)
                while not has_replay_done(frame):
                    frame = ws.recv(timeout=60)
                readies.append(time.perf_counter() - start)
    print(f"open the URL -> first frame (fresh room each, n={count}): median "
          f"{1e3 * statistics.median(firsts):.0f} ms; -> whole initial state: median "
          f"{1e3 * statistics.median(readies):.0f} ms (max {1e3 * max(readies):.0f} ms)")
    return {"first_frame": firsts, "first_ready": readies}


# ---------------------------------------------------------------- /api/health under load


def load(url: str, kind: str, ids: list[str], seconds: float, ready) -> None:
    """In a child process: hold 200 viewer sockets (a refused one tries again every second,
    so the caps stay full), or open and drop 200 at once, over and over."""
    async def holder(room_id: str, deadline: float) -> None:
        while time.monotonic() < deadline:
            await page(url, room_id, hold_s=deadline - time.monotonic())
            await asyncio.sleep(1.0)

    async def hold(targets: list[str]) -> None:
        ready.set()
        deadline = time.monotonic() + seconds
        await asyncio.gather(*(holder(targets[k % len(targets)], deadline)
                               for k in range(200)))

    async def churn() -> None:
        ready.set()
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            await asyncio.gather(*(page(url, ids[k % len(ids)], hold_s=0.05)
                                   for k in range(200)))

    asyncio.run(churn() if kind == "churn" else hold(ids[:1] if kind == "one" else ids))


def poll_health(url: str, seconds: float) -> list[float]:
    times = []
    with httpx.Client(base_url=url, timeout=60) as client:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            start = time.perf_counter()
            client.get("/api/health").raise_for_status()
            times.append(time.perf_counter() - start)
            time.sleep(0.02)
    return times


def describe(times: list[float]) -> str:
    q = statistics.quantiles(times, n=100)
    return (f"median {1e3 * statistics.median(times):5.1f} ms, p95 {1e3 * q[94]:6.1f} ms, "
            f"max {1e3 * max(times):6.1f} ms (n={len(times)})")


HEALTH_LOADS = {"one": "200 sockets held on one room", "spread": "200 sockets held over 8 rooms",
                "churn": "200 sockets opened and dropped"}


def bench_health(seconds: float, kinds, *options: str) -> dict:
    out = {}
    with served_lab(*options) as (proc, url):
        ids = new_ids(url, 8)
        base = poll_health(url, seconds)
        out["health_idle"] = base
        print(f"/api/health, idle server:                   {describe(base)}")
        for kind in kinds:
            label = HEALTH_LOADS[kind]
            ready = multiprocessing.Event()
            child = multiprocessing.Process(target=load, args=(url, kind, ids, seconds + 6,
                                                               ready))
            child.start()
            ready.wait(30)
            time.sleep(3.0)                 # the sockets are open (or turned away)
            cpu, start = cpu_seconds(proc.pid), time.monotonic()
            times = poll_health(url, seconds)
            cpu = (cpu_seconds(proc.pid) - cpu) / (time.monotonic() - start)
            child.join(seconds + 60)
            ratio = statistics.quantiles(times, n=100)[94] / \
                statistics.quantiles(base, n=100)[94]
            print(f"/api/health, {label + ':':34s}{describe(times)}, p95 x{ratio:.1f}; "
                  f"server CPU {100 * cpu:.0f} %")
            out[f"health_{kind}"] = times
            time.sleep(2.0)
    return out


PARTS = ("memory", "cpu", "first-frame", "health")


def measure(quick: bool, only: str | None, server_options: list[str]) -> dict:
    window = 3.0 if quick else 10.0
    parts = {"memory": lambda: bench_memory([1, 4] if quick else [1, 8, 32]),
             "cpu": lambda: bench_cpu(window),
             "first-frame": lambda: bench_first_frame(3 if quick else 10),
             "health": lambda: bench_health(window, ("spread",) if quick else tuple(HEALTH_LOADS),
                                            *server_options)}
    raw: dict = {}
    for name, run in parts.items():
        if only in (None, name):
            raw.update(run())
    return raw


def add_rows(rows: Rows, now: dict, base: dict | None) -> None:
    def pair(key, fmt, natural: str = "") -> tuple[str, str]:
        return fmt(now[key]), (fmt(base[key]) if base and key in base else natural)

    def lat(values) -> str:
        q = sorted(values)
        return (f"{1e3 * statistics.median(q):.1f} / {1e3 * q[int(0.95 * (len(q) - 1))]:.1f} "
                f"ms (median / p95)")

    if "memory_per_room_mb" in now:
        rows.add(f"memory per room ({now['memory_rooms']} rooms, RSS)",
                 *pair("memory_per_room_mb", lambda v: f"{v:.1f} MB"))
    if "cpu_playing" in now:
        rows.add("server CPU, 8 rooms with one page playing in each",
                 *pair("cpu_playing", lambda v: f"{100 * v:.0f} % of a core",
                       f"{100 * now['cpu_idle']:.1f} % (8 empty rooms)"))
    if "first_frame" in now:
        rows.add("open the URL -> first frame (fresh room)", *pair("first_frame", lat))
        rows.add("open the URL -> whole initial state", *pair("first_ready", lat))
    for kind, label in HEALTH_LOADS.items():
        if f"health_{kind}" in now:
            rows.add(f"/api/health, {label}", *pair(f"health_{kind}", lat,
                                                    lat(now["health_idle"]) + " idle"))


def main() -> None:
    parser = arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0]))
    parser.add_argument("--only", choices=PARTS, help="run one part")
    parser.add_argument("--server", nargs=argparse.REMAINDER, default=[],
                        help="options for `python -m app` in the health part, e.g. "
                             "--max-viewers 40")
    args = parser.parse_args()
    measured = now_and_baseline(__file__, args,
                                lambda: measure(args.quick, args.only, args.server),
                                *(["--only", args.only] if args.only else []),
                                *(["--server", *args.server] if args.server else []))
    if measured is None:
        return
    rows, now, base = measured
    add_rows(rows, now, base)
    rows.write(args.json)


if __name__ == "__main__":
    main()
