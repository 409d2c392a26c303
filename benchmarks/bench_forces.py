"""Benchmark of the force model: solve_forces against solve, and force maps per second.

    python benchmarks/bench_forces.py [--quick]

One process, interleaved runs (so both sides see the same machine load), medians:
- solve(360) and solve_forces(360) of the paper prototype with a different crank radius each
  run (no cache can help either), their ratio and what the forces add over the kinematics;
- the parts of solve_forces: mass properties, body motion, the 18 x 18 solve, condition;
- a force map (200 x 50 designs, the sweep's 36 samples) in designs/s, against the kinematic
  map of the same grid;
- a slider update of the live viewer (server side: from assigning the slider's value to the
  return of the call, everything solved, drawn and flushed) with the Forces panel, against
  the same viewer with the panel's update switched off, alternating; and how long after that
  the headline's hover synthesis (in the background) is on screen.

Times are wall-clock medians (`--cpu`: process CPU time instead, steadier on a shared machine).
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


def _viewer_update(repeats: int, clock) -> None:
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
    a, b = _median_ms(with_panel), _median_ms(without)
    print(f"viewer slider update: {a:.1f} ms with the Forces panel, {b:.1f} ms without "
          f"(+{a - b:.1f} ms); the hover headline follows {_median_ms(hover):.0f} ms later "
          "(background)")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cpu", action="store_true", help="process CPU time, not wall time")
    args = parser.parse_args()
    clock = time.process_time if args.cpu else time.perf_counter
    base = PRESETS["paper-prototype"]
    runs = 20 if args.quick else 80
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
        t0 = clock()
        m = force_sweep(base, x, xs, y, ys)
        t1 = clock()
        sweep(base, x, xs, y, ys)
        t2 = clock()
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
    _viewer_update(10 if args.quick else 30, clock)


if __name__ == "__main__":
    main()
