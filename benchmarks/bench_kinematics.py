"""Benchmark of the kinematics core: closed form against the numerical solver, same process.

    python benchmarks/bench_kinematics.py [--quick]

Prints medians (and p95) of wall time per solve, velocities and accelerations included.
"""

from __future__ import annotations

import argparse
import statistics
import time

from app.kinematics import PRESETS, solve


def _times(fn, repeats: int) -> list[float]:
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _row(label: str, times: list[float]) -> float:
    med = statistics.median(times)
    p95 = sorted(times)[int(0.95 * (len(times) - 1))]
    print(f"{label:<44} median {med * 1e3:9.3f} ms   p95 {p95 * 1e3:9.3f} ms   (n={len(times)})")
    return med


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    design = PRESETS["paper-prototype"]
    reps = 50 if args.quick else 500
    print("design: paper-prototype; closed form = solve(design, N), numeric = Newton continuation")
    closed = {}
    for n in (360, 3600, 36000):
        closed[n] = _row(f"closed form, N = {n}", _times(lambda n=n: solve(design, n),
                                                         max(5, reps * 360 // n)))
    numeric = _row("numeric, N = 360", _times(lambda: solve(design, 360, method="numeric"),
                                              3 if args.quick else 7))
    print(f"speed-up closed form / numeric at N = 360: {numeric / closed[360]:.0f}x")
    print(f"cost growth: N x10 -> x{closed[3600] / closed[360]:.1f}, "
          f"N x100 -> x{closed[36000] / closed[360]:.1f}")
    per_sample = (closed[36000] - closed[360]) / (36000 - 360)
    print(f"marginal cost per sample: {per_sample * 1e9:.0f} ns; fixed cost "
          f"{(closed[360] - 360 * per_sample) * 1e6:.0f} us")


if __name__ == "__main__":
    main()
