"""Benchmark of sweep maps: vectorised designs per second against one `solve` per design.

    python benchmarks/bench_sweep.py [--quick]

Same process, same designs, same samples per design (the sweep's default).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time

import numpy as np

from app.kinematics import PRESETS, DesignError, solve
from app.kinematics.sweep import SWEEP_SAMPLES, sweep


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    base = PRESETS["paper-prototype"]
    x, y = "crank_radius_mm", "rod_length_mm"
    xs, ys = np.linspace(0.2, 5.0, 200), np.linspace(2.0, 30.0, 200)
    sweep(base, x, xs[:20], y, ys[:20])  # warm-up
    times = []
    for _ in range(3 if args.quick else 7):
        t0 = time.perf_counter()
        m = sweep(base, x, xs, y, ys)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    cells = m.reason.size
    accepted = int((m.reason == "").sum())
    print(f"sweep 200 x 200 ({x} x {y}), {SWEEP_SAMPLES} samples/design: median {med:.3f} s, "
          f"{cells / med:,.0f} designs/s ({accepted} accepted, {cells - accepted} rejected)")

    rng = np.random.default_rng(0)
    picks = rng.integers(0, 200, size=(300 if args.quick else 1000, 2))
    t0 = time.perf_counter()
    for i, j in picks:
        with contextlib.suppress(DesignError):
            solve(base.replace(**{x: float(xs[j]), y: float(ys[i])}), SWEEP_SAMPLES)
    per_design = (time.perf_counter() - t0) / len(picks)
    print(f"baseline: one solve() per design, {len(picks)} random cells of the same map: "
          f"{1 / per_design:,.0f} designs/s")
    print(f"speed-up of the vectorised sweep: {per_design * cells / med:.0f}x")


if __name__ == "__main__":
    main()
