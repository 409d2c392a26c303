"""Benchmark of the mechanisms comparison (issue 18): solves, forces, sizing, spread, table.

    python benchmarks/bench_mechanisms.py [--quick] [--json FILE] [--wall]

CPU time of this process (`--wall`: wall time), median and p95. Figures:
- solve(360) of each planar preset, and of the R-C-C-C prototype beside them;
- the planar forces (mass from the meshes, planar Newton-Euler) of the four-bar;
- sizing every mechanism to a target (synthesis) and the 10^4-sample amplitude spreads;
- the whole comparison table at a new target (uncached), which /api/compare and the tab run.
The baseline tree has no mechanisms: the R-C-C-C's solve(360) is the natural baseline.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import ms, timed_main, timings, use_app_root  # noqa: E402

use_app_root()
from app.comparison.dynamics import solve_mechanism_forces  # noqa: E402
from app.comparison.table import _compare  # noqa: E402
from app.kinematics import MECHANISMS, solve  # noqa: E402
from app.kinematics.mechanisms import FourBar  # noqa: E402
from app.kinematics.mechanisms.sizing import amplitude_spread, size_to  # noqa: E402


def measure(quick: bool, clock) -> dict:
    repeats = 5 if quick else 20
    raw = {name: timings(lambda c=cls: solve(c()), repeats * 4, clock=clock)
           for name, cls in MECHANISMS.items()}
    cycle = solve(FourBar())
    raw["forces"] = timings(lambda: solve_mechanism_forces(cycle), repeats, clock=clock)
    raw["sizing"] = timings(lambda: [size_to(n, 25.0) for n in MECHANISMS], repeats,
                            clock=clock)
    designs = {n: size_to(n).design for n in MECHANISMS}
    raw["spread"] = timings(lambda: [amplitude_spread(n, d) for n, d in designs.items()],
                            max(2, repeats // 4), clock=clock)
    targets = iter(20.0 + 0.01 * k for k in range(1000))     # every one new: no cache

    def table() -> None:
        _compare(next(targets))
    raw["table"] = timings(table, max(2, repeats // 4), clock=clock)
    return raw


def main() -> None:
    measured = timed_main(__file__, __doc__.splitlines()[0], measure)
    if measured is None:
        return
    args, rows, now, _, kind = measured
    for name in MECHANISMS:
        if name != "rccc":
            rows.add(f"solve(360) of the {name} preset, {kind}", ms(now[name]),
                     ms(now["rccc"]) + " R-C-C-C prototype")
    rows.add(f"planar forces of the four-bar (meshes, Newton-Euler), {kind}",
             ms(now["forces"]))
    rows.add(f"sizing all five to 25 deg, {kind}", ms(now["sizing"]))
    rows.add(f"five amplitude spreads, 10^4 samples each, {kind}", ms(now["spread"]))
    rows.add(f"comparison table at a new target (/api/compare uncached), {kind}",
             ms(now["table"]))
    rows.write(args.json)


if __name__ == "__main__":
    main()
