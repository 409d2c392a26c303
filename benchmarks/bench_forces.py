"""Benchmark of the force model: solve_forces against solve, and force maps per second.

    python benchmarks/bench_forces.py [--quick]

One process, interleaved runs (so both sides see the same machine load), medians:
- solve(360) and solve_forces(360) of the paper prototype with a different crank radius each
  run (no cache can help either), their ratio and what the forces add over the kinematics;
- the parts of solve_forces: mass properties, body motion, the 18 x 18 solve, condition;
- a force map (200 x 50 designs, the sweep's 36 samples) in designs/s, against the kinematic
  map of the same grid.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from app.forces import forces_of, solve_forces
from app.forces.sweep import force_sweep
from app.kinematics import PRESETS, solve
from app.kinematics.sweep import SWEEP_SAMPLES, sweep


def _median_ms(times: list[float]) -> float:
    return 1e3 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    base = PRESETS["paper-prototype"]
    runs = 20 if args.quick else 80
    solve_forces(base)                       # warm-up (numpy, the icosphere's constants)
    kin, forces, only = [], [], []
    for k in range(runs):
        design = base.replace(crank_radius_mm=1.2 + 0.6 * k / runs)
        t0 = time.perf_counter()
        cycle = solve(design, 360)
        t1 = time.perf_counter()
        solve_forces(design, 360)
        t2 = time.perf_counter()
        forces_of(cycle)
        t3 = time.perf_counter()
        kin.append(t1 - t0)
        forces.append(t2 - t1)
        only.append(t3 - t2)
    k_ms, f_ms, o_ms = _median_ms(kin), _median_ms(forces), _median_ms(only)
    print(f"solve(360)          median {k_ms:.2f} ms")
    print(f"solve_forces(360)   median {f_ms:.2f} ms  = {f_ms / k_ms:.2f} x solve")
    print(f"forces alone        median {o_ms:.2f} ms  = {o_ms / k_ms:.2f} x solve "
          f"(goal: at most 1 x)")

    x, y = "crank_radius_mm", "rod_length_mm"
    xs, ys = np.linspace(0.5, 3.0, 200), np.linspace(6.0, 20.0, 25 if args.quick else 50)
    force_sweep(base, x, xs[:8], y, ys[:8])  # warm-up
    f_times, k_times = [], []
    for _ in range(2 if args.quick else 5):
        t0 = time.perf_counter()
        m = force_sweep(base, x, xs, y, ys)
        t1 = time.perf_counter()
        sweep(base, x, xs, y, ys)
        t2 = time.perf_counter()
        f_times.append(t1 - t0)
        k_times.append(t2 - t1)
    cells = m.reason.size
    accepted = int((m.reason == "").sum())
    f_med, k_med = statistics.median(f_times), statistics.median(k_times)
    print(f"force map {len(ys)} x {len(xs)} ({x} x {y}), {SWEEP_SAMPLES} samples/design: "
          f"median {f_med:.3f} s, {cells / f_med:,.0f} designs/s ({accepted} accepted; "
          f"goal: at least 10,000/s)")
    print(f"kinematic map of the same grid: {cells / k_med:,.0f} designs/s "
          f"(the force map costs {f_med / k_med:.1f} x)")


if __name__ == "__main__":
    main()
