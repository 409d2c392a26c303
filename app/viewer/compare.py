"""Compare with a pinned reference: overlaid plot data and the differences of the readouts.

Pure functions of two cycles, so tests can check them against two solves.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..kinematics import Cycle
from .plots import PlotSpec

#: (label, unit, format, value of a cycle) of every compared readout.
FIGURES: tuple[tuple[str, str, str, Callable[[Cycle], float]], ...] = (
    ("flap peak-to-peak", "°", "{:+.2f}", lambda c: c.summary.flap_pp_deg),
    ("upstroke share", " % of the turn", "{:+.1f}", lambda c: 100 * c.summary.upstroke_fraction),
    ("max wing-tip speed", " m/s", "{:+.3f}", lambda c: c.summary.wing_tip_speed_max_m_s),
    ("max lever-tip speed", " m/s", "{:+.3f}", lambda c: c.summary.lever_tip_speed_max_m_s),
    ("c1 slide stroke", " mm", "{:+.3f}", lambda c: c.summary.slide_stroke_mm[0]),
    ("c2 slide stroke", " mm", "{:+.3f}", lambda c: c.summary.slide_stroke_mm[1]),
    ("c3 slide stroke", " mm", "{:+.3f}", lambda c: c.summary.slide_stroke_mm[2]),
)
NO_REFERENCE = "No reference pinned: **Pin as reference** keeps the design shown now to " \
               "compare against while you change it."


def differences(current: Cycle, reference: Cycle) -> dict[str, float]:
    """current - reference of every compared figure, by label (units as in `FIGURES`)."""
    return {label: float(value(current) - value(reference))
            for label, _, _, value in FIGURES}


def compare_markdown(current: Cycle, reference: Cycle | None) -> str:
    """The differences as Markdown lines (current - reference), or how to pin one."""
    if reference is None:
        return NO_REFERENCE
    diffs = differences(current, reference)
    lines = [f"{label}: **{fmt.format(diffs[label])}**{unit}"
             for label, unit, fmt, _ in FIGURES]
    stroke_split = (f"strokes now up {100 * current.summary.upstroke_fraction:.1f} % / "
                    f"reference up {100 * reference.summary.upstroke_fraction:.1f} %")
    return "\n\n".join(["Current − reference (dashed lines and grey trail: reference)",
                        *lines, stroke_split])


def chart_data(spec: PlotSpec, cycle: Cycle, reference: Cycle | None
               ) -> tuple[np.ndarray, ...]:
    """What a chart plots: the cycle's data, with the reference's curves if one is pinned."""
    data = spec.data(cycle)
    return data if reference is None else overlay(data, spec.data(reference), spec.compare)


def chart_series(spec: PlotSpec, with_reference: bool) -> tuple[dict, ...]:
    """A chart's uPlot series, with the reference curves' when one is pinned."""
    return (*spec.series, *reference_series(spec)) if with_reference else spec.series


def reference_series(spec: PlotSpec) -> tuple[dict, ...]:
    """uPlot series of the reference curves of a chart: dashed, same colour, 'ref' label."""
    return tuple({**spec.series[i], "label": f"ref {spec.series[i]['label']}", "dash": (5, 4),
                  "width": 1.5} for i in spec.compare)


def overlay(current: tuple[np.ndarray, ...], reference: tuple[np.ndarray, ...],
            columns: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Chart data with the reference's `columns` appended as extra series.

    Both are (x, y1, y2, ...) over one period of x starting at 0 (crank angle or time). On
    the same x grid the reference is appended as is; otherwise (another crank frequency,
    hence another period) both are resampled on one grid spanning the longer period, each
    repeating with its own period, since the mechanisms keep turning.
    """
    x, rx = current[0], reference[0]
    ref_cols = [reference[i] for i in columns]
    if x.shape == rx.shape and np.allclose(x, rx):
        return (*current, *ref_cols)
    period, ref_period = _period(x), _period(rx)
    grid = np.linspace(0.0, max(period, ref_period), x.size, endpoint=False)
    return (grid, *(np.interp(grid, x, y, period=period) for y in current[1:]),
            *(np.interp(grid, rx, y, period=ref_period) for y in ref_cols))


def _period(x: np.ndarray) -> float:
    """Length of the period sampled by x (N,), evenly spaced from 0 with the end left out."""
    return float(x[-1] + (x[1] - x[0])) if x.size > 1 else 1.0
