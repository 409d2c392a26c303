"""A class dragging sliders: K headless Chromium pages, each in a room of its own, each
dragging crank radius at 20 changes/s for 10 s through the public port, animation playing.

    python benchmarks/bench_classroom.py [--students 1 2 4 8] [--workers 1 2] [--seconds 10]
        [--rate 20] [--app-root DIR] [--baseline-root DIR] [--quick] [--json FILE]

Each page presses the arrow key on its focused crank-radius slider (a key event in the page,
every 1/rate s, end to end and back, 0.05 mm a step); what viser's client then sends is
recorded in the page (its websocket's `send`), with `performance.now()`. A MutationObserver
records when the readout line ("Flapping ... peak-to-peak X°", drawn from the server's solve)
changes, and which value it names (the bench's own table of value -> readout). Per value
sent: the time until the page shows that value or a later one of the drag (p50 / p95 / max
over every page); values sent and shown; whether the last value of each drag was shown within
200 ms; the CPU seconds of every server process over the drag (launcher, nginx, each worker)
and per value sent.

Servers: without `--workers`, `python -m app` (one process); `--workers 1 2` runs
`python -m app --workers 1` and `--workers 2` (nginx in front) in the same run and prints
the p95 ratio. `--app-root` serves another checkout (e.g. /work/base, which has no
--workers), `--baseline-root` also measures that checkout (one process) as the baseline
column. The machine's load average is printed beside every figure.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import queue
import re
import shlex
import signal
import statistics
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import viser
import websockets
import zstandard

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from app.kinematics import PRESETS  # noqa: E402
from app.kinematics.design import parameter_range  # noqa: E402
from app.workers import process_tree  # noqa: E402

CHROMIUM = os.environ.get("FLAPLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking", "--disable-sync",
                 "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
                 "--disable-backgrounding-occluded-windows"]
VIEWPORT = {"width": 640, "height": 420}     # small: software WebGL costs the cores too
LABEL = "crank radius (mm)"
LAST_SHOWN_MS = 200.0
STEP = 0.05                                   # mm: the crank radius slider's step
START_S, PAGE_MS = 180.0, 300_000     # pages on a loaded 2-core machine open slowly

#: In every page before its scripts: when the readout shows which value; the 3D canvas drawn
#: at a few pixels (a student's own GPU would draw it: here the pages share the server's cores).
PAGE_PROBE = r"""
window.__bench = {changes: [], shown: []};
let lastShown = null;
function readout() {
  const node = document.evaluate("//p[starts-with(normalize-space(.), 'Flapping')]", document,
                                 null, 9, null).singleNodeValue;
  const m = node && /peak-to-peak\s*([0-9.]+)/.exec(node.textContent);
  return m ? m[1] : null;
}
new MutationObserver(() => {
  const now = performance.timeOrigin + performance.now(), text = readout();
  if (text !== null && text !== lastShown) {
    lastShown = text;
    window.__bench.shown.push([now, text]);
  }
}).observe(document, {subtree: true, childList: true, characterData: true});
if (window.__benchSmallCanvas) {
  document.addEventListener("DOMContentLoaded", () => {
    const style = document.createElement("style");
    style.textContent = "canvas { width: 4px !important; height: 4px !important; }";
    document.head.appendChild(style);
  });
}
"""

#: Drag the crank radius slider: a key every `period` ms, `count` keys, end to end and back;
#: each change (page ms, the value it sets) recorded as the key is pressed.
DRAG = r"""([label, count, period, step]) => new Promise((done) => {
  const name = [...document.querySelectorAll("*")].find(
    (e) => e.children.length === 0 && e.textContent.trim() === label);
  let box = name;
  while (box && !box.querySelector("[role=slider]")) box = box.parentElement;
  const thumb = box.querySelector("[role=slider]");
  const lo = parseFloat(thumb.getAttribute("aria-valuemin"));
  const hi = parseFloat(thumb.getAttribute("aria-valuemax"));
  let value = parseFloat(thumb.getAttribute("aria-valuenow"));
  thumb.focus();
  let sent = 0, dir = 1;
  const timer = setInterval(() => {
    if (value >= hi - 1e-9) dir = -1;
    if (value <= lo + 1e-9) dir = 1;
    const key = dir > 0 ? "ArrowRight" : "ArrowLeft";
    value = Math.min(hi, Math.max(lo, Math.round((value + dir * step) / step) * step));
    thumb.dispatchEvent(new KeyboardEvent("keydown", {key, code: key, bubbles: true}));
    window.__bench.changes.push([performance.timeOrigin + performance.now(), value]);
    if (++sent >= count) { clearInterval(timer); done(performance.now()); }
  }, period);
})"""


# ---------------------------------------------------------------- servers


@dataclass
class Server:
    url: str
    proc: subprocess.Popen
    label: str

    def processes(self) -> dict[int, str]:
        """pid -> name of every process of the server (the launcher's tree)."""
        named = {}
        for pid in process_tree(self.proc.pid):
            with contextlib.suppress(OSError):
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                text = b" ".join(argv).decode(errors="replace")
                if "nginx" in text:
                    named[pid] = "nginx" + (" master" if "-c" in text else " worker")
                elif "app.workers" in text:
                    named[pid] = "worker " + argv[argv.index(b"--index") + 1].decode()
                elif pid == self.proc.pid:
                    named[pid] = "launcher" if "--workers" in text else "server"
        return named


def cpu_seconds(pid: int) -> float:
    with contextlib.suppress(OSError):
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return 0.0


@contextlib.contextmanager
def server(root: Path, workers: int | None):
    args = [sys.executable, "-m", "app", "--port", "0", "--idle-minutes", "0.05"]
    if workers is not None:
        args += ["--workers", str(workers)]
    env = {**os.environ, "PYTHONPATH": str(root)}
    proc = subprocess.Popen(args, cwd=root, env=env, stdout=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    label = "1 process" if workers is None else f"{workers} worker{'s' * (workers > 1)}"
    if root != ROOT:
        label += f" ({root})"
    try:
        url = None
        while url is None:
            found = re.search(r"open (http://\S+?)/? ", lines.get(timeout=START_S))
            url = found and found.group(1)
        yield Server(url, proc, label)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


# ---------------------------------------------------------------- the socket hand


def _frame_messages(frame: bytes) -> list[dict]:
    start = frame.find(b"\x28\xb5\x2f\xfd")       # zstd magic number
    payload = zstandard.ZstdDecompressor().decompressobj().decompress(frame[start:])
    return msgspec.msgpack.decode(payload).get("messages", [])


async def _slider_uuid(ws) -> str:
    """The crank radius slider's id, from the GUI viser sends a new client."""
    while True:
        frame = await ws.recv()
        if isinstance(frame, bytes):
            for m in _frame_messages(frame):
                props = m.get("props") or {}
                if isinstance(props, dict) and props.get("label") == LABEL:
                    return m["uuid"]


async def _drain(ws) -> None:
    with contextlib.suppress(websockets.ConnectionClosed):
        async for _ in ws:
            pass


async def _hand(url: str, room: str, count: int, rate: float, start: float,
                changes: list) -> None:
    """One student's hand as viser's client sends it: GuiUpdateMessage values of the crank
    radius slider, `rate` a second, end to end and back; (epoch ms, value) recorded."""
    from viser import _messages

    host = url.removeprefix("http://")
    async with websockets.connect(f"ws://{host}/r/{room}", origin=url, max_size=None,
                                  subprotocols=[f"viser-v{viser.__version__}"]) as ws:
        await ws.send(msgspec.msgpack.encode(_messages.ViewerCameraMessage(   # as a page does
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 1.0), fov=1.0, near=0.01, far=100.0,
            image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0),
            up_direction=(0.0, 0.0, 1.0)).as_serializable_dict()))
        uuid = await asyncio.wait_for(_slider_uuid(ws), 60)
        drain = asyncio.create_task(_drain(ws))
        rng = parameter_range("crank_radius_mm")
        value, direction = start, 1
        t0 = time.monotonic() + 0.5
        for i in range(count):
            await asyncio.sleep(max(0.0, t0 + i / rate - time.monotonic()))
            if value >= rng.max - 1e-9:
                direction = -1
            if value <= rng.min + 1e-9:
                direction = 1
            value = round(min(rng.max, max(rng.min, value + direction * STEP)), 6)
            changes.append((time.time() * 1e3, value))
            await ws.send(msgspec.msgpack.encode(
                _messages.GuiUpdateMessage(uuid, {"value": value}).as_serializable_dict()))
        await asyncio.sleep(1.0)
        drain.cancel()


def drag_by_socket(url: str, rooms: list[str], count: int, rate: float) -> list[list]:
    changes: list[list] = [[] for _ in rooms]

    async def run() -> None:
        start = PRESETS["paper-prototype"].crank_radius_mm
        await asyncio.gather(*(_hand(url, r, count, rate, start, c)
                               for r, c in zip(rooms, changes)))

    thread = threading.Thread(target=asyncio.run, args=(run(),))   # Playwright owns this loop
    thread.start()
    thread.join()
    return changes


# ---------------------------------------------------------------- one class


def readout_table() -> dict[str, list[float]]:
    """readout text ("18.55") -> the crank radii that show it (the paper prototype)."""
    from app.kinematics import solve

    rng, base = parameter_range("crank_radius_mm"), PRESETS["paper-prototype"]
    table: dict[str, list[float]] = {}
    steps = round((rng.max - rng.min) / rng.step)
    for i in range(steps + 1):
        value = round(rng.min + i * rng.step, 6)
        try:
            cycle = solve(base.replace(crank_radius_mm=value), 360, require=False)
        except Exception:
            continue
        table.setdefault(f"{cycle.summary.flap_pp_deg:.2f}", []).append(value)
    return table


@dataclass
class PageResult:
    latencies: list[float] = field(default_factory=list)   # ms, per value sent and shown
    sent: int = 0
    shown: int = 0
    last_ms: float | None = None       # the drag's last value: ms until shown (None: never)
    rate: float = 0.0                  # changes per second the page managed


def page_result(sent: list[tuple[float, float]], shown: list, table) -> PageResult:
    """Per value sent, the first time the page showed it or a later one."""
    result = PageResult(sent=len(sent))
    if not sent:
        return result
    if len(sent) > 1:
        result.rate = 1e3 * (len(sent) - 1) / (sent[-1][0] - sent[0][0])
    marks = []            # (page ms, index of the newest value sent by then that it names)
    for t, text in shown:
        values = table.get(text, [])
        index = max((i for i, (ts, v) in enumerate(sent) if ts <= t
                     and any(abs(v - w) < 1e-6 for w in values)), default=None)
        if index is not None:
            marks.append((t, index))
    result.shown = len({i for _, i in marks})
    reach = -1
    first_at: dict[int, float] = {}
    for t, index in marks:
        for i in range(reach + 1, index + 1):
            first_at[i] = t
        reach = max(reach, index)
    result.latencies = [first_at[i] - sent[i][0] for i in sorted(first_at)]
    last = len(sent) - 1
    result.last_ms = first_at[last] - sent[last][0] if last in first_at else None
    return result


def run_class(browser, srv: Server, students: int, seconds: float, rate: float,
              table, draw_3d: bool = False, hand: str = "socket") -> dict:
    contexts = [browser.new_context(viewport=VIEWPORT) for _ in range(students)]
    try:
        pages = []
        for context in contexts:
            context.add_init_script(f"window.__benchSmallCanvas = {str(not draw_3d).lower()};"
                                    + PAGE_PROBE)
            page = context.new_page()
            page.goto(srv.url + "/", wait_until="domcontentloaded")
            pages.append(page)
        for page in pages:
            page.wait_for_selector('[role="slider"]', state="attached", timeout=PAGE_MS)
            page.get_by_text(LABEL, exact=True).first.wait_for(timeout=PAGE_MS)
        time.sleep(2.0)                                  # first frames, camera, plots
        for page in pages:
            page.evaluate("() => { window.__bench.changes = []; window.__bench.shown = []; }")
        processes = srv.processes()
        browsers = [p for p in process_tree(os.getpid()) if p not in processes
                    and p != os.getpid() and p not in process_tree(srv.proc.pid)]
        before = {pid: cpu_seconds(pid) for pid in [*processes, *browsers]}
        wall = time.monotonic()
        count = round(seconds * rate)
        rooms = [page.url.split("/r/")[1].split("/")[0] for page in pages]
        if hand == "socket":
            by_socket = drag_by_socket(srv.url, rooms, count, rate)
        else:
            for page in pages:          # started in every page, then awaited
                page.evaluate(f"(a) => {{ window.__drag = ({DRAG})(a); }}",
                              [LABEL, count, 1000.0 / rate, STEP])
            for page in pages:
                page.evaluate("() => window.__drag")
            time.sleep(1.0)                                   # what is still on its way
        wall = time.monotonic() - wall
        cpu = {name: 0.0 for name in processes.values()}
        for pid, name in processes.items():
            cpu[name] += cpu_seconds(pid) - before[pid]
        pages_cpu = sum(cpu_seconds(pid) - before[pid] for pid in browsers)
        results = []
        for i, page in enumerate(pages):
            probe = page.evaluate("() => window.__bench")
            changes = by_socket[i] if hand == "socket" else probe["changes"]
            results.append(page_result(changes, probe["shown"], table))
    finally:
        for context in contexts:
            context.close()
    return {**summarise(results, cpu, wall, rooms), "pages_cpu": pages_cpu}


def summarise(results: list[PageResult], cpu: dict[str, float], wall: float,
              rooms: list[str]) -> dict:
    latencies = sorted(x for r in results for x in r.latencies)
    sent, shown = sum(r.sent for r in results), sum(r.shown for r in results)
    rates = [r.rate for r in results if r.rate]
    last_ok = sum(r.last_ms is not None and r.last_ms <= LAST_SHOWN_MS for r in results)
    return {"p50": _pct(latencies, 50), "p95": _pct(latencies, 95),
            "max": latencies[-1] if latencies else float("nan"),
            "sent": sent, "shown": shown,
            "last_ok": last_ok, "pages": len(results),
            "rate": statistics.median(rates) if rates else float("nan"),
            "last_ms": [r.last_ms for r in results], "cpu": cpu, "wall": wall,
            "cpu_per_change_ms": 1e3 * sum(cpu.values()) / sent if sent else float("nan"),
            "cpu_per_shown_ms": 1e3 * sum(cpu.values()) / shown if shown else float("nan"),
            "rooms": sorted({r[:3] if r[:2] in ("w0", "w1", "w2", "w3") else "-" for r in rooms})}


def _pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1]


# ---------------------------------------------------------------- output


def load() -> str:
    return "load " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def line(label: str, k: int, r: dict) -> str:
    cpu = ", ".join(f"{n} {s:.1f} s" for n, s in sorted(r["cpu"].items()))
    lasts = " ".join("-" if x is None else f"{x:.0f}" for x in r["last_ms"])
    return (f"{label:>22} | {k} student{'s' * (k > 1)}: p50 {r['p50']:.0f} ms, p95 "
            f"{r['p95']:.0f} ms, max {r['max']:.0f} ms; changes {r['sent']} (at "
            f"{r['rate']:.1f}/s), shown {r['shown']}; last value shown within "
            f"{LAST_SHOWN_MS:.0f} ms in {r['last_ok']}"
            f"/{r['pages']} rooms (ms: {lasts}); CPU over {r['wall']:.1f} s: {cpu} "
            f"({r['cpu_per_change_ms']:.1f} ms per change sent, {r['cpu_per_shown_ms']:.1f} ms "
            f"per value shown; the pages' Chromium "
            f"{r['pages_cpu']:.1f} s); workers used "
            f"{','.join(r['rooms'])}; {load()}")


def figure(r: dict) -> str:
    return (f"p50 {r['p50']:.0f} ms / p95 {r['p95']:.0f} ms, {r['shown']} of {r['sent']} "
            f"shown, last shown <200 ms in {r['last_ok']}/{r['pages']}, "
            f"server CPU {r['cpu_per_change_ms']:.1f} ms per change sent, "
            f"{r['cpu_per_shown_ms']:.0f} ms per value shown")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--students", type=int, nargs="+", default=[1, 2, 4, 8])
    p.add_argument("--workers", type=int, nargs="+", default=None,
                   help="run `python -m app --workers N` for each N (default: one process)")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--rate", type=float, default=20.0, help="changes per second per page")
    p.add_argument("--app-root", type=Path, default=ROOT)
    p.add_argument("--baseline-root", type=Path, default=None,
                   help="also measure this checkout (one process) as the baseline")
    p.add_argument("--hand", choices=("socket", "keys"), default="socket", help=(
        "socket: each page's room gets the values as viser's client sends them, from a "
        "websocket of the bench's own (an exact rate); keys: arrow keys pressed in the page "
        "(its main thread shares the cores with the software-drawn pages)"))
    p.add_argument("--draw-3d", action="store_true", help="let the pages draw the 3D view at "
                   "full size (by default a few pixels: it costs the shared cores)")
    p.add_argument("--quick", action="store_true", help="2 students, 4 s drags")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args()
    if args.quick:
        args.students, args.seconds = [2], 4.0
    from playwright.sync_api import sync_playwright

    table = readout_table()
    modes = [(args.app_root, w) for w in (args.workers or [None])]
    if args.baseline_root:
        modes.append((args.baseline_root, None))
    print(f"bench_classroom: {args.students} students x {args.seconds:g} s at "
          f"{args.rate:g} changes/s; {os.cpu_count()} cores; {load()}", flush=True)
    found: dict[tuple, dict] = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            for root, workers in modes:
                with server(root, workers) as srv:
                    for k in args.students:
                        r = run_class(browser, srv, k, args.seconds, args.rate, table,
                                      args.draw_3d, args.hand)
                        found[(str(root), workers, k)] = r
                        print(line(srv.label, k, r), flush=True)
        finally:
            browser.close()
    rows = report(args, found)
    if args.json:
        Path(args.json).write_text(json.dumps({
            "benchmark": "bench_classroom.py", "command": shlex.join(sys.argv),
            "load_avg": list(os.getloadavg()), "cpu_count": os.cpu_count(), "rows": rows},
            indent=2))


def report(args, found: dict) -> list[dict]:
    rows = []
    base = str(args.baseline_root) if args.baseline_root else None
    for k in args.students:
        baseline = found.get((base, None, k)) if base else None
        for workers in args.workers or [None]:
            r = found[(str(args.app_root), workers, k)]
            name = "1 process" if workers is None else f"--workers {workers}"
            rows.append({"figure": f"{k} students dragging, {name}: latency to the screen",
                         "now": figure(r), "baseline": figure(baseline) if baseline else ""})
        if args.workers and 1 in args.workers and 2 in args.workers:
            one = found[(str(args.app_root), 1, k)]
            two = found[(str(args.app_root), 2, k)]
            ratio = one["p95"] / two["p95"] if two["p95"] > 0 else float("nan")
            print(f"{k} students: p95 with 1 worker / with 2 workers = {ratio:.2f}x "
                  f"(p50 {one['p50'] / two['p50']:.2f}x); {load()}")
            rows.append({"figure": f"{k} students: p95 ratio, 1 worker / 2 workers",
                         "now": f"{ratio:.2f}x", "baseline": ""})
    return rows


if __name__ == "__main__":
    main()
