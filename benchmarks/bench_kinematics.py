"""Benchmark of the kinematics core: solve() against the bare law, in the same process.

    python benchmarks/bench_kinematics.py [--quick] [--json FILE] [--baseline-root DIR]

CPU time (of this process) per `solve(design, N)` (velocities, accelerations, poses, tips,
summary and warnings included), median and p95, next to the bare numpy evaluation of the
flapping law, its rate and one tip on the same N samples (`baselines.bare_law`), the ratio
of the two, how the cost grows with N, and the numerical solver for scale. Each run solves a
slightly different design (the crank radius steps), so no cache can help. With
`--baseline-root`, the same figures measured on that checkout in the same run stand beside
them; without, the bare law.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import (  # noqa: E402
    arguments,
    med,
    ms,
    now_and_baseline,
    timings,
    use_app_root,
)

use_app_root()
from baselines import bare_law  # noqa: E402

from app.kinematics import PRESETS, solve  # noqa: E402
from app.kinematics.solver import crank_angles  # noqa: E402

SIZES = (360, 3600, 36000)


def measure(quick: bool) -> dict[str, list[float]]:
    """Raw times (s): solve and the bare law at each N, and the numeric solver at 360."""
    base = PRESETS["paper-prototype"]
    reps = 100 if quick else 400
    designs = [base.replace(crank_radius_mm=1.2 + 0.3 * k / reps) for k in range(reps)]
    tan_delta = np.array([math.tan(math.radians(base.tilt_deg))])
    omega, span = np.array([base.crank_rad_s]), np.array([base.wing_span_mm])
    raw: dict[str, list[float]] = {}
    for n in SIZES:
        theta = crank_angles(n)
        k = max(5, reps * 360 // n)
        it = iter(designs * (k // len(designs) + 2))
        raw[f"law_{n}"] = timings(lambda theta=theta: bare_law(tan_delta, omega, span, theta), k)
        raw[f"solve_{n}"] = timings(lambda n=n, it=it: solve(next(it), n), k, warmup=3)
    raw["numeric_360"] = timings(lambda: solve(base, 360, method="numeric"), 3 if quick else 5)
    return raw


def main() -> None:
    args = arguments(argparse.ArgumentParser(description=__doc__.splitlines()[0])).parse_args()
    measured = now_and_baseline(__file__, args, lambda: measure(args.quick))
    if measured is None:
        return
    rows, now, base = measured
    for n in SIZES:
        natural = ms(now[f"law_{n}"]) + " bare law"
        rows.add(f"solve(N = {n}), paper prototype", ms(now[f"solve_{n}"]),
                 ms(base[f"solve_{n}"]) if base else natural)
    ratio = med(now["solve_360"]) / med(now["law_360"])
    rows.add("solve(360) / bare law on the same samples (target: at most 10x)", f"{ratio:.1f}x",
             f"{med(base['solve_360']) / med(base['law_360']):.1f}x" if base else "1x")
    rows.add("bare law, 360 samples (the same code on both sides: a load check)",
             ms(now["law_360"]), ms(base["law_360"]) if base else "")
    rows.add("solve(360) under 0.5 ms (target)",
             "met" if med(now["solve_360"]) < 5e-4 else "missed", "")
    growth = med(now["solve_36000"]) / med(now["solve_360"])
    rows.add("cost growth N x100 (360 -> 36000)", f"x{growth:.1f}",
             f"x{med(base['solve_36000']) / med(base['solve_360']):.1f}" if base else "")
    numeric = med(now["numeric_360"])
    rows.add("numeric (Newton continuation) solve(360), for scale", ms(numeric, 1),
             ms(med(base["numeric_360"]), 1) if base else "")
    rows.write(args.json)


if __name__ == "__main__":
    main()
