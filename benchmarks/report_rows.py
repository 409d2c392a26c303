"""What every benchmark shares: `--quick`, `--json FILE`, `--baseline-root DIR`, the rows it
writes for `make_report.py`, and the same-run baseline measured on another checkout.

The JSON a benchmark writes (`--json FILE`):

    {"benchmark": "bench_x.py", "command": "<the command line>", "load_avg": [1, 5, 15 min],
     "cpu_count": N, "rows": [{"figure": "...", "now": "...", "baseline": "..."}]}

`now` and `baseline` are strings with their units. `baseline` is the same figure measured in
the same run on the `--baseline-root` checkout (e.g. /work/base, the landed main) or, without
one, the figure's natural baseline (the bare law for a solve), or "" where it has none.

A baseline checkout is measured by running the same benchmark script (this checkout's) in a
subprocess whose `app` package is the other checkout's (`PYTHONPATH=DIR`, `--raw-out FILE`):
the script then only measures and writes its raw numbers, which must be APIs both checkouts
have.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options every benchmark takes."""
    parser.add_argument("--quick", action="store_true", help="a short run (under a minute)")
    parser.add_argument("--json", type=Path, metavar="FILE",
                        help="also write the figures as JSON rows (see make_report.py)")
    parser.add_argument("--baseline-root", type=Path, metavar="DIR",
                        help="measure the same figures on this checkout in the same run "
                             "(e.g. /work/base); default: each figure's natural baseline")
    parser.add_argument("--raw-out", type=Path, help=argparse.SUPPRESS)
    return parser


def app_root() -> Path:
    """The checkout whose `app` this process imports: the first PYTHONPATH entry that holds
    one, else this checkout."""
    for entry in os.environ.get("PYTHONPATH", "").split(os.pathsep):
        if entry and (Path(entry) / "app" / "__init__.py").exists():
            return Path(entry).resolve()
    return ROOT


def use_app_root() -> Path:
    """Put `app_root()` first on sys.path (a script's own folder comes first otherwise)."""
    root = app_root()
    if str(root) not in sys.path[:1]:
        sys.path.insert(0, str(root))
    return root


def measure_in(root: Path, script: str, *args: str, timeout_s: float = 600.0) -> dict:
    """Run `script` (a file of this folder) with `--raw-out` against the checkout at `root`
    and return the raw numbers it wrote."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "raw.json"
        env = {**os.environ, "PYTHONPATH": str(Path(root).resolve())}
        subprocess.run([sys.executable, str(Path(__file__).parent / script),
                        "--raw-out", str(out), *args], env=env, cwd=root, check=True,
                       timeout=timeout_s, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def write_raw(path: Path, raw: dict) -> None:
    path.write_text(json.dumps(raw))


def now_and_baseline(script: str, args: argparse.Namespace, measure, *extra: str):
    """This checkout's raw figures and, with `--baseline-root`, the same script's on that
    checkout (run after, in the same run): (Rows, now, baseline or None: also where that
    checkout cannot run the script, which a row then says). In a `--raw-out`
    run (the baseline side) only measure, write the raw figures and return None."""
    if args.raw_out:
        write_raw(args.raw_out, measure())
        return None
    rows = Rows(script, f"; baseline tree {args.baseline_root}" if args.baseline_root else "")
    now = measure()
    base = None
    if args.baseline_root:
        try:
            base = measure_in(args.baseline_root, Path(script).name,
                              *(["--quick"] * args.quick), *extra)
        except subprocess.CalledProcessError as err:   # e.g. it lacks what is measured
            rows.add(f"baseline tree {args.baseline_root}", "could not run this benchmark "
                     f"(exit {err.returncode}): the figures' natural baselines stand instead")
    return rows, now, base


class Rows:
    """The figures of one run, printed as they come and written as JSON at the end."""

    def __init__(self, script: str, baseline_label: str = ""):
        self.script = Path(script).name
        self.rows: list[dict[str, str]] = []
        self.load_before = os.getloadavg()
        print(f"{self.script}: {os.cpu_count()} CPUs, load average "
              f"{fmt_load(self.load_before)}{baseline_label}", flush=True)

    def add(self, figure: str, now: str, baseline: str = "") -> None:
        self.rows.append({"figure": figure, "now": now, "baseline": baseline})
        print(f"  {figure}: {now}" + (f"   (baseline {baseline})" if baseline else ""),
              flush=True)

    def write(self, path: Path | None) -> None:
        load = os.getloadavg()
        print(f"load average at the end: {fmt_load(load)}")
        if path is None:
            return
        doc = {"benchmark": self.script, "command": command_line(), "load_avg": list(load),
               "load_avg_before": list(self.load_before), "cpu_count": os.cpu_count(),
               "rows": self.rows}
        Path(path).write_text(json.dumps(doc, indent=1) + "\n")



def timed_main(script: str, description: str, measure):
    """The command line of a benchmark timed in CPU time (or wall time with `--wall`):
    parses the options, runs `measure(quick, clock)` here and on the baseline, and returns
    `(args, rows, now, baseline, kind)`, or None when this process only measured for another."""
    parser = arguments(argparse.ArgumentParser(description=description))
    parser.add_argument("--wall", action="store_true", help="wall time, not process CPU time")
    args = parser.parse_args()
    clock = time.perf_counter if args.wall else time.process_time
    measured = now_and_baseline(script, args, lambda: measure(args.quick, clock),
                                *["--wall"] * args.wall)
    if measured is None:
        return None
    return (args, *measured, "wall" if args.wall else "CPU")

def command_line() -> str:
    argv = [Path(sys.argv[0]).as_posix()] + sys.argv[1:]
    with contextlib.suppress(ValueError):
        argv[0] = str(Path(argv[0]).resolve().relative_to(ROOT))
    return "python " + shlex.join(argv)


def fmt_load(load) -> str:
    return " / ".join(f"{v:.2f}" for v in load)


def timings(fn, repeats: int, warmup: int = 1, clock=time.process_time) -> list[float]:
    """Times (s) of fn() over `repeats` runs after `warmup` runs: CPU time of this process by
    default (steadier than wall time on a shared, loaded machine)."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        out.append(clock() - t0)
    return out


def p95(values) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(0.95 * (len(ordered) - 1))))]


def med(values) -> float:
    return statistics.median(values)


def ms(values, digits: int = 3) -> str:
    """'median / p95 ms' of times in seconds (a single number: that value)."""
    if isinstance(values, (int, float)):
        return f"{1e3 * values:.{digits}f} ms"
    return f"{1e3 * med(values):.{digits}f} / {1e3 * p95(values):.{digits}f} ms (median / p95)"
