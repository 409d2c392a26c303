"""What a person waits for in a real browser: the first screen, the frames, a key, a share link.

    python benchmarks/bench_browser.py [--quick] [--json FILE] [--app-root DIR]
                                       [--presses N] [--no-baseline] [--breakdown]

For the tree under test (this checkout) and the baseline tree (`--app-root`, also spelled
`--baseline-root` as benchmarks/make_report.py passes it; default /work/base, the landed
main, where it exists), in the same run and one after the other, it starts
`python -m app --port 0` of that tree in a subprocess and opens it in headless Debian Chromium
(software WebGL through SwiftShader, no GPU) with a SMALL viewport of 640 x 480, then measures:

- GUI visible: from navigation start to the first slider in the page (ms, in the page's clock);
- first full frame: from navigation start to the first WebGL frame that draws at least 90 % of
  the draw calls of the steady scene (every mesh of the mechanism, its trails and the grid);
  draw calls are counted by wrapping WebGL2's draw functions before the page's scripts run;
- frames/s in the first seconds: frames that drew anything, from the first full frame on, over
  `FPS_WINDOW_S` (the animation plays, as it does when a page opens);
- key to screen: one arrow key on the crank radius slider (alternately right and left) to the
  readout showing the new peak-to-peak angle, p50 and p95; also key to the page handing the
  change to viser's websocket worker ("key to send", the client's own share), measured by
  wrapping `Worker.prototype.postMessage`; with 1 page open, then with 3 pages open in the same
  room (pressing in turn: the others draw and receive meanwhile), animation playing; and with
  1 page, animation paused;
- share link: from opening `/share?preset=figure-eight&crank_radius_mm=2` to its new room's
  page showing crank radius 2 (ms).

`--breakdown` times the key path of this tree stage by stage instead (the lab runs in this
process, so its guard, its readouts widget and viser's flush are timed on the same clock as
the page): the key to the page's handler (input delay while the page is busy), to the
server's guard, the server's work, the flush, the batch reaching the page's main thread, the
readout in the DOM; and how much of the time the page's main thread spends in long tasks.

Every figure is printed with the load average beside it: on a loaded machine compare the two
trees of the same run, not runs of different days. `--json FILE` writes the rows in the shape
benchmarks/make_report.py reads; `--quick` is a short run (fewer presses, shorter windows).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = Path("/work/base")
CHROMIUM = os.environ.get("FLAPLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
VIEWPORT = {"width": 640, "height": 480}
FULL_FRAME_SHARE = 0.9
FPS_WINDOW_S = 4.0
PRESS_TIMEOUT_S = 10.0
PRESS_GAP_S = 0.4
WAIT_MS = 60_000

#: Runs before the page's own scripts: counts WebGL draw calls per animation frame, notes when
#: the first slider appears, every key, every message handed to viser's websocket worker and
#: every change of the readouts' text (page clock: performance.now(), ms since navigation).
RECORDER = r"""
(() => {
  const rec = window.flaplabBench = {frames: [], keys: [], sends: [], readouts: [], gui: null};
  let draws = 0;
  for (const proto of [WebGL2RenderingContext.prototype, WebGLRenderingContext.prototype]) {
    for (const name of ["drawElements", "drawArrays", "drawElementsInstanced",
                        "drawArraysInstanced", "drawRangeElements"]) {
      const original = proto[name];
      if (!original) continue;
      proto[name] = function (...args) { draws += 1; return original.apply(this, args); };
    }
  }
  const tick = () => {
    if (draws) rec.frames.push([performance.now(), draws]);
    draws = 0;
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
  const post = Worker.prototype.postMessage;
  Worker.prototype.postMessage = function (data, ...rest) {
    if (data && data.type === "send" && data.message && data.message.type === "GuiUpdateMessage")
      rec.sends.push(performance.now());
    return post.call(this, data, ...rest);
  };
  // The key's own time stamp (when the browser received it), not when a busy page got to it.
  document.addEventListener("keydown", (e) => rec.keys.push(e.timeStamp), true);
  let readouts = null, last = "";
  const find = () => [...document.querySelectorAll("p, div")].find(
    (el) => el.childElementCount < 40 && /^Flapping/.test(el.textContent.trim())
            && el.textContent.includes("peak-to-peak") && el.textContent.includes("Tip trail"));
  new MutationObserver(() => {
    const now = performance.now();
    if (rec.gui === null && document.querySelector('[role="slider"]')) rec.gui = now;
    if (!readouts || !readouts.isConnected) readouts = find() || null;
    if (!readouts) return;
    const match = readouts.textContent.match(/peak-to-peak\s*([-\d.]+)/);
    const text = match ? match[1] : "";
    if (text !== last) { last = text; rec.readouts.push([now, text]); }
  }).observe(document, {subtree: true, childList: true, characterData: true});
})();
"""


# ---------------------------------------------------------------- the server


@contextlib.contextmanager
def lab(root: Path) -> Iterator[str]:
    """`python -m app --port 0` of the tree at `root` in a subprocess; yields its base URL."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", "0"], cwd=root, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 90
        match = None
        while time.monotonic() < deadline and match is None:
            line = proc.stdout.readline()
            match = re.search(r"open (http://[\d.]+:\d+)/", line)
            if not line and proc.poll() is not None:
                raise RuntimeError(f"the lab of {root} did not start")
        if match is None:
            raise RuntimeError(f"the lab of {root} did not print its address")
        threading.Thread(target=proc.stdout.read, daemon=True).start()
        yield match.group(1)
    finally:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()


# ---------------------------------------------------------------- one page


def open_page(context, url: str):
    page = context.new_page()
    page.set_viewport_size(VIEWPORT)
    page.goto(url, wait_until="domcontentloaded")
    page.wait_for_selector('[role="slider"]', state="attached", timeout=WAIT_MS)
    return page


def record(page) -> dict:
    return page.evaluate("() => window.flaplabBench")


def first_frames(page, window_s: float) -> dict[str, float]:
    """GUI visible, first full frame (ms since navigation) and frames/s after it."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:            # wait for the scene, then its window
        rec = record(page)
        frames = rec["frames"]
        if frames and rec["gui"] is not None:
            steady = max(d for _, d in frames)
            full = next(t for t, d in frames if d >= FULL_FRAME_SHARE * steady)
            if frames[-1][0] - full >= window_s * 1e3:
                break
        page.wait_for_timeout(250)
    rec = record(page)
    frames = rec["frames"]
    steady = max(d for _, d in frames)
    full = next(t for t, d in frames if d >= FULL_FRAME_SHARE * steady)
    shown = [t for t, _ in frames if full <= t <= full + window_s * 1e3]
    return {"gui_ms": rec["gui"], "full_frame_ms": full, "fps": len(shown) / window_s}


def press_once(page, thumb, key: str) -> tuple[float, float] | None:
    """Press `key` on the focused slider thumb; (key to send, key to readout) in ms, or None
    if the readout did not change within `PRESS_TIMEOUT_S`."""
    before = record(page)
    n_keys, n_sends, n_readouts = (len(before["keys"]), len(before["sends"]),
                                   len(before["readouts"]))
    thumb.press(key)
    deadline = time.monotonic() + PRESS_TIMEOUT_S
    while time.monotonic() < deadline:
        rec = record(page)
        if len(rec["readouts"]) > n_readouts and len(rec["keys"]) > n_keys:
            t_key = rec["keys"][n_keys]
            sends = [t for t in rec["sends"][n_sends:] if t >= t_key]
            changed = [t for t, _ in rec["readouts"][n_readouts:] if t >= t_key]
            if changed:
                return (sends[0] - t_key if sends else float("nan"), changed[0] - t_key)
        time.sleep(0.02)
    return None


def crank_thumb(page):
    """The crank radius slider's thumb (its label names it)."""
    label = page.locator("label", has_text=re.compile(r"^crank radius")).first
    return page.locator(f'[id="{label.get_attribute("for")}"] [role="slider"]')


def key_latencies(pages: list, presses: int) -> tuple[list[float], list[float], int]:
    """Presses in turn on `pages` (each its own crank radius thumb), alternating right and
    left; (key to send, key to screen) lists in ms and the number of presses lost."""
    sends, screens, lost = [], [], 0
    thumbs = [crank_thumb(p) for p in pages]
    for thumb in thumbs:
        thumb.focus()
    for i in range(presses):
        page = pages[i % len(pages)]
        thumbs[i % len(pages)].focus()
        got = press_once(page, thumbs[i % len(pages)], "ArrowRight" if i % 2 == 0
                         else "ArrowLeft")
        if got is None:
            lost += 1
        else:
            sends.append(got[0])
            screens.append(got[1])
        time.sleep(PRESS_GAP_S)
    return sends, screens, lost


def share_open_ms(context, base: str) -> float:
    page = context.new_page()
    page.set_viewport_size(VIEWPORT)
    start = time.perf_counter()
    page.goto(f"{base}/share?preset=figure-eight&crank_radius_mm=2", wait_until="commit")
    page.wait_for_url(re.compile(r".*/r/[^/]+/$"), timeout=WAIT_MS)
    thumb = crank_thumb_when_there(page)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and thumb.get_attribute("aria-valuenow") != "2":
        time.sleep(0.02)
    elapsed = (time.perf_counter() - start) * 1e3
    page.close()
    return elapsed


def crank_thumb_when_there(page):
    page.wait_for_selector('[role="slider"]', state="attached", timeout=WAIT_MS)
    return crank_thumb(page)


def pause(page) -> None:
    page.get_by_text("Playing", exact=True).first.click()
    page.wait_for_timeout(1000)


# ---------------------------------------------------------------- one tree


def measure_tree(browser, root: Path, quick: bool, presses: int) -> dict[str, str]:
    """Every figure of one tree, formatted with units."""
    window = 2.0 if quick else FPS_WINDOW_S
    with lab(root) as base, tempfile.TemporaryDirectory():
        context = browser.new_context(viewport=VIEWPORT)
        context.add_init_script(RECORDER)
        try:
            first = open_page(context, f"{base}/")
            frames = first_frames(first, window)
            room = first.url
            one = key_latencies([first], presses)
            others = [open_page(context, room) for _ in range(2)]
            for page in others:
                first_frames(page, 0.5)
            three = key_latencies([first, *others], presses)
            for page in others:
                page.close()
            pause(first)
            paused = key_latencies([first], max(4, presses // 2))
            share = share_open_ms(context, base)
        finally:
            context.close()
    return {
        "GUI visible": f"{frames['gui_ms']:.0f} ms",
        "first full frame": f"{frames['full_frame_ms']:.0f} ms",
        f"frames/s, first {window:g} s": f"{frames['fps']:.1f}",
        "key to screen, 1 page (p50 / p95)": spread(one[1], one[2]),
        "key to send, 1 page (p50 / p95)": spread(one[0], 0),
        "key to screen, 3 pages (p50 / p95)": spread(three[1], three[2]),
        "key to send, 3 pages (p50 / p95)": spread(three[0], 0),
        "key to screen, 1 page paused (p50 / p95)": spread(paused[1], paused[2]),
        "share link to its copy": f"{share:.0f} ms",
    }


def spread(values: list[float], lost: int) -> str:
    good = sorted(v for v in values if v == v)
    if not good:
        return f"no answer ({lost} lost)"
    p95 = good[min(len(good) - 1, round(0.95 * (len(good) - 1)))]
    text = f"{statistics.median(good):.0f} / {p95:.0f} ms (n={len(good)})"
    return text + (f", {lost} lost" if lost else "")


# ---------------------------------------------------------------- where a key's time goes

#: Also notes when viser's websocket worker hands the page a batch with a GUI update, and the
#: page's long tasks (its main thread busy for 50 ms or more).
ARRIVALS = r"""
(() => {
  const rec = window.flaplabBench;
  rec.arrivals = []; rec.long = [];
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) rec.long.push([e.startTime, e.duration]);
  }).observe({entryTypes: ["longtask"]});
  const desc = Object.getOwnPropertyDescriptor(Worker.prototype, "onmessage");
  Object.defineProperty(Worker.prototype, "onmessage", {
    configurable: true, get() { return desc.get.call(this); },
    set(fn) { desc.set.call(this, function (e) {
      if (e.data && e.data.type === "message_batch"
          && e.data.messages.some((m) => m.type === "GuiUpdateMessage"))
        rec.arrivals.push(performance.now());
      return fn.call(this, e); }); } });
})();
"""
STAGES = ("key to the page's handler and viser's send", "send to the server's guard",
          "guard to the readouts set", "readouts set to the flush",
          "flush to the page's main thread", "main thread to the readout in the DOM",
          "key to the readout in the DOM")


def breakdown(presses: int, playing: bool) -> list[dict[str, str]]:
    """The key path of this tree, stage by stage, one epoch clock for page and server (same
    machine): the lab runs in this process (tests/web_helpers.running_lab) so its guard,
    its readouts widget and viser's flush can be timed."""
    sys.path[:0] = [str(ROOT / "tests")]
    import viser
    from playwright.sync_api import sync_playwright
    from web_helpers import running_lab

    import app.viewer.inbound as inbound

    server_t: dict[str, list[float]] = {"guard": [], "readouts": [], "flush": []}
    handle, flush = inbound.InboundGuard._handle, viser.ViserServer.flush
    content = viser.GuiMarkdownHandle.content

    async def timed_handle(self, client_id, message):
        if "value" in message.updates:
            server_t["guard"].append(time.time() * 1e3)
        return await handle(self, client_id, message)

    def timed_flush(self):
        server_t["flush"].append(time.time() * 1e3)
        return flush(self)

    def set_content(self, value):
        if isinstance(value, str) and value.startswith("**Flapping**"):
            server_t["readouts"].append(time.time() * 1e3)
        content.fset(self, value)

    inbound.InboundGuard._handle = timed_handle
    viser.ViserServer.flush = timed_flush
    viser.GuiMarkdownHandle.content = property(content.fget, set_content)
    rows = []
    try:
        with running_lab() as site, sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            context = browser.new_context(viewport=VIEWPORT)
            context.add_init_script(RECORDER)
            context.add_init_script(ARRIVALS)
            page = open_page(context, f"{site.url}/r/{site.rooms.default.id}/")
            first_frames(page, 1.0)
            if not playing:
                site.rooms.default.face.gui.playing.value = False
                page.wait_for_timeout(1000)
            origin = page.evaluate("() => performance.timeOrigin")
            rows = _stages(page, origin, server_t, presses)
            rec = record(page)
            browser.close()
    finally:
        inbound.InboundGuard._handle, viser.ViserServer.flush = handle, flush
        viser.GuiMarkdownHandle.content = content
    long = rec["long"]
    span = max(long[-1][0] + long[-1][1] - long[0][0], 1.0) if long else 1.0
    busy = 100 * sum(d for _, d in long) / span
    mode = "playing" if playing else "paused"
    out = [{"figure": f"{name} ({mode})", "now": spread([r[i] for r in rows], 0),
            "baseline": ""} for i, name in enumerate(STAGES)]
    out.append({"figure": f"page main thread in long tasks ({mode})", "now": f"{busy:.0f} %",
                "baseline": ""})
    return out


def _stages(page, origin: float, server_t: dict[str, list[float]], presses: int
            ) -> list[tuple[float, ...]]:
    thumb = crank_thumb(page)
    thumb.focus()
    rows = []
    for i in range(presses):
        before = record(page)
        n = {k: len(before[k]) for k in ("keys", "sends", "readouts", "arrivals")}
        n_server = {k: len(v) for k, v in server_t.items()}
        thumb.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")
        deadline = time.monotonic() + PRESS_TIMEOUT_S
        while time.monotonic() < deadline:
            rec = record(page)
            if len(rec["readouts"]) > n["readouts"] and \
                    len(server_t["readouts"]) > n_server["readouts"]:
                break
            time.sleep(0.02)
        else:
            continue
        key = origin + rec["keys"][n["keys"]]
        send = origin + rec["sends"][n["sends"]]
        guard = server_t["guard"][n_server["guard"]]
        shown = server_t["readouts"][n_server["readouts"]]
        flushed = next((t for t in server_t["flush"][n_server["flush"]:] if t >= shown), shown)
        arrived = next((origin + t for t in rec["arrivals"][n["arrivals"]:]
                        if origin + t >= flushed), float("nan"))
        dom = origin + rec["readouts"][n["readouts"]][0]
        rows.append((send - key, guard - send, shown - guard, flushed - shown,
                     arrived - flushed, dom - arrived, dom - key))
        time.sleep(PRESS_GAP_S)
    return rows


# ---------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench_browser.py", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short run (under a minute "
                        "or two: fewer presses, shorter windows)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    parser.add_argument("--app-root", "--baseline-root", dest="app_root", type=Path,
                        default=BASELINE if BASELINE.is_dir() else None,
                        help="the baseline tree (default: /work/base where it exists)")
    parser.add_argument("--no-baseline", action="store_true", help="measure this tree only")
    parser.add_argument("--presses", type=int, default=None,
                        help="key presses per scenario (default 20, quick 4)")
    parser.add_argument("--breakdown", action="store_true", help="where a key's time goes, "
                        "stage by stage, in this tree only (the lab in this process)")
    args = parser.parse_args(argv)
    presses = args.presses or (4 if args.quick else 20)
    if args.breakdown:
        return report([*breakdown(presses, True), *breakdown(presses, False)], args.json)
    from playwright.sync_api import sync_playwright

    trees = [("now", ROOT)] + ([] if args.no_baseline or args.app_root is None
                               else [("baseline", args.app_root)])
    results: dict[str, dict[str, str]] = {}
    loads: dict[str, tuple[float, float, float]] = {}
    print(f"Chromium {CHROMIUM}, headless, software WebGL (SwiftShader), viewport "
          f"{VIEWPORT['width']}x{VIEWPORT['height']}; {os.cpu_count()} CPUs")
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS,
                                     headless=True)
        try:
            for name, root in trees:
                results[name] = measure_tree(browser, root, args.quick, presses)
                loads[name] = os.getloadavg()
                print(f"{name} ({root}) done, load average "
                      f"{' '.join(f'{x:.2f}' for x in loads[name])}", flush=True)
        finally:
            browser.close()
    rows = [{"figure": figure, "now": now,
             "baseline": results.get("baseline", {}).get(figure, "")}
            for figure, now in results["now"].items()]
    return report(rows, args.json)


def report(rows: list[dict[str, str]], json_path: str | None) -> int:
    """Print the rows with the load average; with `json_path`, also write them as JSON."""
    width = max(len(r["figure"]) for r in rows)
    print(f"\n{'figure':<{width}}  {'now':<32}  baseline")
    for r in rows:
        print(f"{r['figure']:<{width}}  {r['now']:<32}  {r['baseline']}")
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (1, 5, 15 min), "
          f"{os.cpu_count()} CPUs")
    if json_path:
        command = " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv])
        Path(json_path).write_text(json.dumps({
            "benchmark": "bench_browser.py", "command": command, "load_avg": list(load),
            "cpu_count": os.cpu_count(), "rows": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
