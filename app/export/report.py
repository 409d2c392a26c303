"""A `Cycle` (and its forces) as text, CSV and JSON: the one place that turns a cycle into a
document.

The CSV and JSON exports carry the forces of the cycle (`app.forces.forces_of`): the CSV as
more columns after the kinematic ones, the JSON as a "forces" section; `cycle_to_dict` (what
POST /api/solve returns) stays kinematic, `forces_to_dict` is what POST /api/forces returns.

CSV and JSON also come in pieces (`cycle_csv_chunks`, `cycle_json_chunks`) of at most
`CHUNK_VALUES` numbers each, so a 20,000-sample cycle (25 MB of JSON) is never held as one
string and no piece keeps the interpreter busy for long (the web service streams them).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from ..forces import ForceCycle, forces_of
from ..kinematics import Cycle, joint_axes

CHUNK_VALUES = 4096     # numbers per piece (about 80 kB of JSON)

_AXES = ("x", "y", "z")
#: Force arrays named after a joint (the reactions), kept apart in the JSON.
JOINT_PREFIXES = ("crank_", "c1_", "c2_", "c3_")
#: Significant digits of every CSV number: far below the solver's accuracy, and short.
CSV_DIGITS = 10
_COLUMN_NAMES = {
    "joint_angles_deg": ("crank", "c1", "c2", "c3"),
    "slides_mm": ("c1", "c2", "c3"),
}


def cycle_document(cycle: Cycle, arrays: bool = True) -> dict[str, Any]:
    """The cycle's document: design, summary, warnings, joint axes and (optionally) the
    per-sample arrays (N, ...) and body poses (N, 4, 4), those as numpy arrays."""
    out: dict[str, Any] = {
        "method": cycle.method,
        "samples": cycle.samples,
        "design": cycle.design.as_dict(),
        "summary": cycle.summary.as_dict(),
        "warnings": [w.as_dict() for w in cycle.warnings],
        "failures": [e.as_dict() for e in getattr(cycle, "failures", ())],
        "joint_axes": {k: a.as_dict() for k, a in joint_axes(cycle.design).items()},
    }
    if arrays:
        out["arrays"] = dict(cycle.arrays())
        out["poses"] = dict(cycle.poses)
    return out


def cycle_to_dict(cycle: Cycle, arrays: bool = True) -> dict:
    """JSON-ready dict: `cycle_document` with the arrays as nested lists."""
    out = cycle_document(cycle, arrays)
    for key in ("arrays", "poses") if arrays else ():
        out[key] = {name: value.tolist() for name, value in out[key].items()}
    return out


def forces_to_dict(forces: ForceCycle, arrays: bool = True) -> dict:
    """JSON-ready dict of a turn's forces: design, per-cycle summary, warnings, mass
    properties, the wing root and (optionally) every per-sample array and joint reaction."""
    out = {
        "samples": forces.samples,
        "design": forces.design.as_dict(),
        "summary": forces.summary.as_dict(),
        "warnings": [w.as_dict() for w in forces.warnings],
        "kinematic_summary": forces.cycle.summary.as_dict(),
        "mass": {b: m.as_dict() for b, m in forces.mass.items()},
        "wing_root_mm": forces.wing_root_mm,
    }
    if arrays:
        out["arrays"] = {name: value.tolist() for name, value in forces.arrays().items()
                         if not name.startswith(JOINT_PREFIXES)}
        out["arrays"]["crank_deg"] = forces.cycle.crank_deg.tolist()
        out["arrays"]["time_s"] = forces.cycle.time_s.tolist()
        out["reactions"] = {j: r.as_dict() for j, r in forces.reactions.items()}
    return out


def cycle_json(cycle: Cycle, forces: ForceCycle | None = None) -> str:
    """The export file: the whole cycle (`cycle_to_dict`) with its forces (`forces_to_dict`,
    computed when not given) as "forces"."""
    return b"".join(cycle_json_chunks(cycle, forces=forces or forces_of(cycle))).decode()


def cycle_json_chunks(cycle: Cycle, arrays: bool = True,
                      forces: ForceCycle | None = None) -> Iterator[bytes]:
    """`cycle_to_dict(cycle, arrays)` as compact JSON, in pieces (non-finite numbers: null),
    with a "forces" section (`forces_to_dict`) when `forces` is given."""
    document = cycle_document(cycle, arrays)
    if forces is not None:
        document["forces"] = forces_to_dict(forces, arrays)
    return json_chunks(document)


def json_chunks(value: Any) -> Iterator[bytes]:
    """Compact JSON of `value` (dicts, lists, scalars and numpy arrays, which become nested
    lists), in pieces of at most `CHUNK_VALUES` array numbers."""
    if isinstance(value, dict):
        yield b"{"
        for i, (key, item) in enumerate(value.items()):
            yield (b"," if i else b"") + msgspec.json.encode(str(key)) + b":"
            yield from json_chunks(item)
        yield b"}"
    elif isinstance(value, np.ndarray) and value.ndim > 0:
        rows = max(1, CHUNK_VALUES // max(1, value[0].size))
        yield b"["
        for start in range(0, len(value), rows):
            piece = msgspec.json.encode(value[start:start + rows].tolist())
            yield (b"," if start else b"") + piece[1:-1]
        yield b"]"
    else:
        yield msgspec.json.encode(value.tolist() if isinstance(value, np.generic | np.ndarray)
                                  else value)


def cycle_csv(cycle: Cycle, forces: ForceCycle | None = None) -> str:
    """One row per sample; vector fields split into named columns (e.g. wing_tip_mm_x): the
    kinematic columns, then the forces' (motor torque and power, lift, reactions...); numbers
    to `CSV_DIGITS` significant digits."""
    return "".join(cycle_csv_chunks(cycle, forces))


def cycle_csv_chunks(cycle: Cycle, forces: ForceCycle | None = None) -> Iterator[str]:
    """`cycle_csv(cycle, forces)` in pieces of at most `CHUNK_VALUES` numbers."""
    columns, header = [], []
    forces = forces or forces_of(cycle)
    for name, value in (*cycle.arrays().items(), *forces.arrays().items()):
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
    rows = max(1, CHUNK_VALUES // len(header))
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for start in range(0, len(table), rows):
        writer.writerows([[f"{x:.{CSV_DIGITS}g}" for x in row]
                          for row in table[start:start + rows]])
        yield buf.getvalue()
        buf.seek(0)
        buf.truncate()
    if not len(table):
        yield buf.getvalue()


def write_csv(cycle: Cycle, path: str | Path, forces: ForceCycle | None = None) -> None:
    Path(path).write_text(cycle_csv(cycle, forces))


def write_json(cycle: Cycle, path: str | Path, forces: ForceCycle | None = None) -> None:
    Path(path).write_text(cycle_json(cycle, forces))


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


def format_forces(forces: ForceCycle) -> str:
    """A readable summary of a turn's forces (will it fly?), with their warnings."""
    s, d = forces.summary, forces.design
    loads = ", ".join(f"{j} {1e3 * n:.2f}" for j, n in s.peak_reaction_n.items())
    lines = [
        f"  will it fly?      lift-to-weight {s.lift_to_weight:.3f}: {s.mean_lift_mn:.3f} mN "
        f"of {s.weight_mn:.2f} mN ({d.vehicle_mass_g:g} g, two wings)",
        f"  motor             torque peak {s.motor_torque_peak_mn_m:.4f} mN m (rms "
        f"{s.motor_torque_rms_mn_m:.4f}, {100 * s.inertial_share:.0f}% inertia at the peak)",
        f"  power             mean {s.motor_power_mean_mw:.3f} mW, peak "
        f"{s.motor_power_peak_mw:.3f} mW (into the air {s.aero_power_mean_mw:.3f} mW)",
        f"  joint loads       peak {loads} mN",
        f"  masses            crank {s.body_mass_mg['crank']:.1f}, rod "
        f"{s.body_mass_mg['rod']:.1f}, frame {s.body_mass_mg['frame']:.1f} mg (wing "
        f"{s.wing_mass_mg:.1f})",
        f"  spring hint       {s.spring_stiffness_n_m_rad * 1e3:.3f} mN m/rad about c3 "
        f"cancels the frame's inertia at {d.crank_hz:g} Hz",
        f"  quasi-steady      stroke arc {s.stroke_arc_chords:.2f} chords, Re "
        f"{s.reynolds_number:.0f}, alpha {s.angle_of_attack_deg:g} deg",
    ]
    if forces.warnings:
        lines.append("  force warnings:")
        lines += [f"    - {w.code}: {w.message}" for w in forces.warnings]
    return "\n".join(lines)
