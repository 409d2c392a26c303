"""A `Cycle` as text, CSV and JSON: the one place that turns a cycle into a document."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from ..kinematics import Cycle

_AXES = ("x", "y", "z")
#: Significant digits of every CSV number: far below the solver's accuracy, and short.
CSV_DIGITS = 10
_COLUMN_NAMES = {
    "joint_angles_deg": ("crank", "c1", "c2", "c3"),
    "slides_mm": ("c1", "c2", "c3"),
}


def cycle_to_dict(cycle: Cycle, arrays: bool = True) -> dict:
    """JSON-ready dict: design, summary, warnings, joint axes and (optionally) the arrays."""
    out = {
        "method": cycle.method,
        "samples": cycle.samples,
        "design": cycle.design.as_dict(),
        "summary": cycle.summary.as_dict(),
        "warnings": [w.as_dict() for w in cycle.warnings],
        "failures": [e.as_dict() for e in getattr(cycle, "failures", ())],
        "joint_axes": {k: a.as_dict() for k, a in cycle.design.joint_axes().items()},
    }
    if arrays:
        out["arrays"] = {name: value.tolist() for name, value in cycle.arrays().items()}
        out["poses"] = {name: value.tolist() for name, value in cycle.poses.items()}
    return out


def cycle_json(cycle: Cycle) -> str:
    return json.dumps(cycle_to_dict(cycle), separators=(",", ":"))


def cycle_csv(cycle: Cycle) -> str:
    """One row per sample; vector fields split into named columns (e.g. wing_tip_mm_x);
    numbers to `CSV_DIGITS` significant digits."""
    columns, header = [], []
    for name, value in cycle.arrays().items():
        if value.ndim == 1:
            columns.append(value)
            header.append(name)
            continue
        labels = _COLUMN_NAMES.get(name, _AXES)
        for i, label in enumerate(labels):
            columns.append(value[:, i])
            header.append(f"{name}_{label}" if name not in _COLUMN_NAMES
                          else f"{label}_{name}")
    table = np.column_stack(columns)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([[f"{x:.{CSV_DIGITS}g}" for x in row] for row in table])
    return buf.getvalue()


def write_csv(cycle: Cycle, path: str | Path) -> None:
    Path(path).write_text(cycle_csv(cycle))


def write_json(cycle: Cycle, path: str | Path) -> None:
    Path(path).write_text(cycle_json(cycle))


def format_summary(cycle: Cycle, title: str = "") -> str:
    """A readable summary of a cycle, with its warnings."""
    s = cycle.summary
    d = cycle.design
    strokes = ", ".join(f"{n} {v:.3f}" for n, v in zip(("c1", "c2", "c3"), s.slide_stroke_mm))
    lines = [
        f"FlapLab: {title or 'design'} ({d.reading} reading, {cycle.samples} samples, "
        f"{cycle.method})",
        f"  flapping angle    min {s.flap_min_deg:+.3f} deg   max {s.flap_max_deg:+.3f} deg   "
        f"peak-to-peak {s.flap_pp_deg:.3f} deg",
        f"  strokes           up {100 * s.upstroke_fraction:.1f}% / down "
        f"{100 * s.downstroke_fraction:.1f}% of the turn at {d.crank_hz:g} Hz",
        f"  max tip speed     lever {s.lever_tip_speed_max_m_s:.3f} m/s   wing "
        f"{s.wing_tip_speed_max_m_s:.3f} m/s",
        f"  slide strokes     {strokes} mm (limit {s.stroke_limit_mm:g} mm)",
        f"  tip trail         {s.trail_shape}",
    ]
    if cycle.warnings:
        lines.append("  warnings:")
        lines += [f"    - {w.code}: {w.message}" for w in cycle.warnings]
    return "\n".join(lines)
