"""Benchmark of sweep maps: designs per second, against a solve() loop and the bare law.

    python benchmarks/bench_sweep.py [--quick] [--json FILE] [--baseline-root DIR]

Same process, same 200 x 200 designs (crank radius x rod length of the paper prototype), same
36 samples per design: the map (`sweep`, every cell what `solve(design, 36)` gives), one
`solve` per design on random cells, and the bare numpy law (flapping angle, rate, one tip) for
all designs at once (`baselines.bare_law`); CPU time, median and p95. Then the first map in a
fresh process (wall time): right after `warm_up()` (what the server does at start, in the
background), and cold (numba's import and cache load included); and the first map a fresh
server answers (POST /api/sweep, JSON included). With `--baseline-root`, the
same figures of that checkout, measured in the same run, stand beside them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import (  # noqa: E402
    app_root,
    arguments,
    med,
    ms,
    now_and_baseline,
    timings,
    use_app_root,
)

use_app_root()
from baselines import bare_law  # noqa: E402

from app.kinematics import PRESETS, DesignError, solve  # noqa: E402
from app.kinematics.solver import crank_angles  # noqa: E402
from app.kinematics.sweep import SWEEP_SAMPLES, compiled_available, sweep  # noqa: E402

X, Y = "crank_radius_mm", "rod_length_mm"
XS, YS = np.linspace(0.2, 5.0, 200), np.linspace(2.0, 30.0, 200)

FIRST_MAP = """
import json, sys, time
import numpy as np
from app.kinematics import PRESETS
from app.kinematics import sweep as s
if {warm}:
    s.warm_up()
t0 = time.perf_counter()
s.sweep(PRESETS["paper-prototype"], "crank_radius_mm", np.linspace(0.2, 5.0, 200),
        "rod_length_mm", np.linspace(2.0, 30.0, 200))
print(json.dumps(time.perf_counter() - t0))
"""


def first_map(warm: bool) -> float:
    """Wall time (s) of the first 200 x 200 map in a fresh process of this checkout."""
    env = {**os.environ, "PYTHONPATH": str(app_root())}
    out = subprocess.run([sys.executable, "-c", FIRST_MAP.format(warm=warm)], env=env,
                         check=True, capture_output=True, text=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def first_served_map() -> float:
    """Wall time (s) of the first POST /api/sweep (200 x 200) to a fresh `python -m app` of
    this checkout, once it has settled after start (`bench_responsiveness.server`)."""
    import http.client

    from bench_responsiveness import server

    body = json.dumps({"x_param": X, "y_param": Y, "nx": 200, "ny": 200})
    with server(app_root()) as (host, port, _):
        conn = http.client.HTTPConnection(host, port, timeout=120)
        t0 = time.perf_counter()
        conn.request("POST", "/api/sweep", body, {"content-type": "application/json"})
        response = conn.getresponse()
        response.read()
        elapsed = time.perf_counter() - t0
        conn.close()
    if response.status != 200:
        raise RuntimeError(f"POST /api/sweep answered {response.status}")
    return elapsed


def measure(quick: bool) -> dict:
    base = PRESETS["paper-prototype"]
    sweep(base, X, XS[:4], Y, YS[:4])
    raw: dict = {"compiled": compiled_available()}
    raw["sweep"] = timings(lambda: sweep(base, X, XS, Y, YS), 5 if quick else 11)
    m = sweep(base, X, XS, Y, YS)
    raw["cells"], raw["accepted"] = int(m.reason.size), int((m.reason == "").sum())
    gx, gy = np.meshgrid(XS, YS)
    ok = gy.ravel() > gx.ravel()
    tan_delta = np.tan(np.arcsin(gx.ravel()[ok] / gy.ravel()[ok]))
    omega = np.full(tan_delta.size, base.crank_rad_s)
    span = np.full(tan_delta.size, base.wing_span_mm)
    theta = crank_angles(SWEEP_SAMPLES)
    raw["law_designs"] = int(tan_delta.size)
    raw["law"] = timings(lambda: bare_law(tan_delta, omega, span, theta), 5 if quick else 11)
    picks = np.random.default_rng(0).integers(0, 200, size=(300 if quick else 1000, 2))
    t0 = time.process_time()
    for i, j in picks:
        with contextlib.suppress(DesignError):
            solve(base.replace(**{X: float(XS[j]), Y: float(YS[i])}), SWEEP_SAMPLES)
    raw["solve_each"] = (time.process_time() - t0) / len(picks)
    raw["first_warm"] = [first_map(True) for _ in range(1 if quick else 3)]
    raw["first_cold"] = first_map(False)
    raw["first_served"] = first_served_map()
    return raw


def main() -> None:
    args = arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0])).parse_args()
    measured = now_and_baseline(__file__, args, lambda: measure(args.quick))
    if measured is None:
        return
    rows, now, base = measured

    def rate(raw) -> str:
        return f"{raw['cells'] / med(raw['sweep']):,.0f} designs/s"

    law_rate = f"{now['law_designs'] / med(now['law']):,.0f} designs/s bare law"
    rows.add(f"sweep 200 x 200 ({X} x {Y}), {SWEEP_SAMPLES} samples/design, CPU "
             f"(target: 1,000,000 designs/s)", rate(now), rate(base) if base else law_rate)
    rows.add("the same map, time", ms(now["sweep"], 1), ms(base["sweep"], 1) if base else "")
    rows.add("bare law, the same designs at once (a load check)", law_rate,
             f"{base['law_designs'] / med(base['law']):,.0f} designs/s" if base else "")
    rows.add("solve() per cell, random cells of the same map",
             f"{1 / now['solve_each']:,.0f} designs/s",
             f"{1 / base['solve_each']:,.0f} designs/s" if base else "")
    rows.add("first map in a fresh process after warm_up(), wall (target: under 0.3 s)",
             ms(now["first_warm"], 0), ms(base["first_warm"], 0) if base else "")
    rows.add("first POST /api/sweep 200 x 200 to a fresh server, settled 5 s after start, "
             "wall (target: under 0.3 s)", ms(now["first_served"], 0),
             ms(base["first_served"], 0) if base else "")
    rows.add("first map in a fresh process, cold (numba import and cache load), wall",
             ms(now["first_cold"], 0), ms(base["first_cold"], 0) if base else "")
    rows.add("compiled loop available", str(now["compiled"]), str(base["compiled"]) if base
             else "")
    rows.write(args.json)


if __name__ == "__main__":
    main()
