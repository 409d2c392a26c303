"""Benchmark of the force model: solve_forces against solve, and force maps per second.

    python benchmarks/bench_forces.py [--quick] [--json FILE] [--baseline-root DIR] [--wall]

One process, interleaved runs (so both sides see the same machine load), CPU time (`--wall`:
wall time), median and p95:
- solve(360) and solve_forces(360) of the paper prototype with a different crank radius each
  run (no cache can help either), their ratio and what the forces add over the kinematics;
- a force map (200 x 50 designs, the sweep's 36 samples) in designs/s, against the kinematic
  map of the same grid;
- without `--quick`: a slider update of the live viewer (server side: from assigning the
  slider's value to the return of the call, everything solved, drawn and flushed) with the
  Forces panel, against the same viewer with the panel's update switched off, alternating;
  and how long after that the headline's hover synthesis (in the background) is on screen.
With `--baseline-root`, the same figures of that checkout, measured in the same run, stand
beside them; without, solve(360) is the baseline of solve_forces(360).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report_rows import (  # noqa: E402
    med,
    ms,
    timed_main,
    use_app_root,
)

use_app_root()
from app.forces import forces_of, solve_forces  # noqa: E402
from app.forces.sweep import force_sweep  # noqa: E402
from app.kinematics import PRESETS, solve  # noqa: E402
from app.kinematics.sweep import SWEEP_SAMPLES, sweep  # noqa: E402


def _viewer_update(repeats: int, clock) -> dict:
    """Slider updates with and without the Forces panel's part, alternating."""
    from app.rooms import Room
    from app.viewer import start_viewer

    viewer = start_viewer(Room())
    try:
        viewer.gui.playing.value = False
        handle = viewer.gui.params["crank_radius_mm"]
        panel_update = viewer.forces.on_cycle
        with_panel, without, hover = [], [], []
        for k in range(repeats):
            for on in (True, False):
                viewer.forces.on_cycle = panel_update if on else (lambda cycle: None)
                viewer.forces.wait_idle(30.0)
                value = 1.2 + 0.01 * (2 * k + on)
                t0 = clock()
                handle.value = value
                t1 = clock()
                (with_panel if on else without).append(t1 - t0)
                if on:
                    viewer.forces.wait_idle(30.0)
                    hover.append(clock() - t1)
        viewer.forces.on_cycle = panel_update
    finally:
        viewer.stop()
    return {"update_with": with_panel, "update_without": without, "hover": hover}


def measure(quick: bool, clock) -> dict:
    base = PRESETS["paper-prototype"]
    runs = 30 if quick else 80
    solve_forces(base)                       # warm-up (numpy, the icosphere's constants)
    kin, forces, only = [], [], []
    for k in range(runs):
        design = base.replace(crank_radius_mm=1.2 + 0.6 * k / runs)
        t0 = clock()
        cycle = solve(design, 360)
        t1 = clock()
        solve_forces(design, 360)
        t2 = clock()
        forces_of(cycle)
        t3 = clock()
        kin.append(t1 - t0)
        forces.append(t2 - t1)
        only.append(t3 - t2)
    raw: dict = {"solve": kin, "solve_forces": forces, "forces_of": only}
    x, y = "crank_radius_mm", "rod_length_mm"
    xs, ys = np.linspace(0.5, 3.0, 200), np.linspace(6.0, 20.0, 25 if quick else 50)
    force_sweep(base, x, xs[:8], y, ys[:8])  # warm-up (both maps)
    sweep(base, x, xs[:8], y, ys[:8])
    f_times, k_times = [], []
    for _ in range(2 if quick else 5):
        t0 = clock()
        m = force_sweep(base, x, xs, y, ys)
        t1 = clock()
        sweep(base, x, xs, y, ys)
        t2 = clock()
        f_times.append(t1 - t0)
        k_times.append(t2 - t1)
    raw.update(cells=int(m.reason.size), grid=f"{len(ys)} x {len(xs)}", force_map=f_times,
               kin_map=k_times)
    if not quick:
        raw.update(_viewer_update(30, clock))
    return raw


def main() -> None:
    measured = timed_main(__file__, __doc__.splitlines()[0], measure)
    if measured is None:
        return
    args, rows, now, base, kind = measured
    rows.add(f"solve(360), {kind}", ms(now["solve"]), ms(base["solve"]) if base else "")
    rows.add(f"solve_forces(360), {kind}", ms(now["solve_forces"]),
             ms(base["solve_forces"]) if base else ms(now["solve"]) + " solve(360)")

    def ratio(raw) -> str:
        return f"{med(raw['solve_forces']) / med(raw['solve']):.2f}x"

    rows.add("solve_forces(360) / solve(360) (target: at most 1.2x)", ratio(now),
             ratio(base) if base else "1x")
    rows.add("forces of a solved cycle (forces_of) alone", ms(now["forces_of"]),
             ms(base["forces_of"]) if base else "")

    def rate(raw, key) -> str:
        return f"{raw['cells'] / med(raw[key]):,.0f} designs/s"

    rows.add(f"force map {now['grid']}, {SWEEP_SAMPLES} samples/design", rate(now, "force_map"),
             rate(base, "force_map") if base else rate(now, "kin_map") + " kinematic map")
    rows.add("kinematic map of the same grid", rate(now, "kin_map"),
             rate(base, "kin_map") if base else "")
    if "update_with" in now:
        rows.add("viewer slider update with the Forces panel", ms(now["update_with"], 1),
                 ms(base["update_with"], 1) if base else ms(now["update_without"], 1)
                 + " without")
        rows.add("hover headline after the update (background)", ms(now["hover"], 0),
                 ms(base["hover"], 0) if base else "")
    rows.write(args.json)


if __name__ == "__main__":
    main()
