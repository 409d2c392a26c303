"""Benchmark of the kinematics core: solve() against the bare law, in the same process.

    python benchmarks/bench_kinematics.py [--quick]

Prints medians of wall time per `solve(design, N)` (velocities, accelerations, poses, tips,
summary and warnings included) next to the bare numpy evaluation of the flapping law, its rate
and one tip on the same N samples (`baselines.bare_law`), the ratio of the two, how the cost
grows with N, and the numerical solver for scale.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baselines import bare_law, median_time  # noqa: E402

from app.kinematics import PRESETS, solve  # noqa: E402
from app.kinematics.solver import crank_angles  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    design = PRESETS["paper-prototype"]
    reps = 60 if args.quick else 400
    tan_delta = np.array([math.tan(math.radians(design.tilt_deg))])
    omega, span = np.array([design.crank_rad_s]), np.array([design.wing_span_mm])
    print("design: paper-prototype; medians of wall time")
    closed = {}
    for n in (360, 3600, 36000):
        theta = crank_angles(n)
        k = max(5, reps * 360 // n)
        law = median_time(lambda theta=theta: bare_law(tan_delta, omega, span, theta), k)
        closed[n] = median_time(lambda n=n: solve(design, n), k)
        print(f"solve(N = {n:>5}): {closed[n] * 1e3:8.3f} ms   bare law {law * 1e3:8.3f} ms   "
              f"ratio {closed[n] / law:6.1f}x")
    numeric = median_time(lambda: solve(design, 360, method="numeric"), 3 if args.quick else 5)
    print(f"numeric (Newton continuation), N = 360: {numeric * 1e3:.1f} ms "
          f"({numeric / closed[360]:.0f}x the closed form)")
    print(f"cost growth: N x10 -> x{closed[3600] / closed[360]:.1f}, "
          f"N x100 -> x{closed[36000] / closed[360]:.1f}")
    per_sample = (closed[36000] - closed[360]) / (36000 - 360)
    print(f"marginal cost per sample: {per_sample * 1e9:.0f} ns; fixed cost "
          f"{(closed[360] - 360 * per_sample) * 1e6:.0f} us")


if __name__ == "__main__":
    main()
