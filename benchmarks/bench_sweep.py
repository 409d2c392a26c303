"""Benchmark of sweep maps: designs per second, against a solve() loop and the bare law.

    python benchmarks/bench_sweep.py [--quick]

Same process, same 200 x 200 designs (crank radius x rod length of the paper prototype), same
36 samples per design: the map (`sweep`, every cell what `solve(design, 36)` gives), one
`solve` per design on random cells, and the bare numpy law (flapping angle, rate, one tip) for
all 40,000 designs at once (`baselines.bare_law`). Medians of wall time.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import bare_law, median_time  # noqa: E402

from app.kinematics import PRESETS, DesignError, solve  # noqa: E402
from app.kinematics.solver import crank_angles  # noqa: E402
from app.kinematics.sweep import SWEEP_SAMPLES, compiled_available, sweep  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    base = PRESETS["paper-prototype"]
    x, y = "crank_radius_mm", "rod_length_mm"
    xs, ys = np.linspace(0.2, 5.0, 200), np.linspace(2.0, 30.0, 200)
    t0 = time.perf_counter()
    sweep(base, x, xs[:4], y, ys[:4])
    first = time.perf_counter() - t0
    holder = {}
    med = median_time(lambda: holder.setdefault("m", sweep(base, x, xs, y, ys)),
                      5 if args.quick else 11)
    m = holder["m"]
    cells = m.reason.size
    accepted = int((m.reason == "").sum())
    print(f"compiled loop: {compiled_available()} (first map in this process: {first:.2f} s, "
          "compile or cache load included)")
    print(f"sweep 200 x 200 ({x} x {y}), {SWEEP_SAMPLES} samples/design: median "
          f"{med * 1e3:.1f} ms, {cells / med:,.0f} designs/s ({accepted} accepted, "
          f"{cells - accepted} rejected)")

    gx, gy = np.meshgrid(xs, ys)
    ok = gy.ravel() > gx.ravel()
    tan_delta = np.tan(np.arcsin(gx.ravel()[ok] / gy.ravel()[ok]))
    omega = np.full(tan_delta.size, base.crank_rad_s)
    span = np.full(tan_delta.size, base.wing_span_mm)
    theta = crank_angles(SWEEP_SAMPLES)
    law = median_time(lambda: bare_law(tan_delta, omega, span, theta), 5 if args.quick else 11)
    law_rate = tan_delta.size / law
    print(f"bare law, {tan_delta.size} designs at once: median {law * 1e3:.1f} ms, "
          f"{law_rate:,.0f} designs/s; the sweep takes {med / law * tan_delta.size / cells:.1f}x "
          "its time per design")

    rng = np.random.default_rng(0)
    picks = rng.integers(0, 200, size=(300 if args.quick else 1000, 2))
    t0 = time.perf_counter()
    for i, j in picks:
        with contextlib.suppress(DesignError):
            solve(base.replace(**{x: float(xs[j]), y: float(ys[i])}), SWEEP_SAMPLES)
    per_design = (time.perf_counter() - t0) / len(picks)
    print(f"solve() loop, {len(picks)} random cells of the same map: {1 / per_design:,.0f} "
          f"designs/s; the sweep is {per_design * cells / med:.0f}x faster")
    print(f"target 1,000,000 designs/s: {'met' if cells / med >= 1e6 else 'missed'} "
          f"({cells / med / 1e6:.2f}x); 200 x 200 in {med * 1e3:.1f} ms (target 40 ms)")


if __name__ == "__main__":
    main()
