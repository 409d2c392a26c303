"""The comparison table: every mechanism sized to one target, one row each, and the curves.

    >>> from app.comparison.table import compare
    >>> table = compare(17.95)
    >>> [row["mechanism"] for row in table.rows]
    ['rccc', 'four-bar', 'scotch-yoke', 'slider-crank', 'slotted-lever']

Per row: the sizing (which dimension, its value, whether the target was reached), peak-to-peak,
up/down split, minimum transmission angle (None for the spatial R-C-C-C), the envelope of the
moving linkage over the turn (bounding box of its parts without the wing, mm), links and joints
by type, moving mass (wing included), peak motor torque, mean motor power, the most loaded
joint and its peak force, lift-to-weight, and the peak-to-peak's p5-p95 under manufacturing
error. A table is cached per target (it costs about a second, mostly the R-C-C-C's 10^4-sample
spread).
"""

from __future__ import annotations

import csv
import functools
import io
import math
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..forces import solve_forces
from ..kinematics import MECHANISMS, solve
from ..kinematics.mechanisms import TITLES
from ..kinematics.mechanisms.sizing import (
    PROTOTYPE_PP_DEG,
    Sizing,
    Spread,
    amplitude_spread,
    check_target,
    size_to,
)
from ..meshes import part_meshes
from ..meshes.mechanisms import mechanism_parts
from .dynamics import joints_of, solve_mechanism_forces
from .lesson import lesson_of

SAMPLES = 360
ENVELOPE_STEP = 5           # every 5th sample of the turn for the envelope
RCCC_JOINTS = {"R": 1, "C": 3}
JOINT_WORDS = {"R": "R", "slot": "pin-in-slot", "P": "P", "C": "C"}
#: Column order of the CSV export (the JSON rows carry the same keys).
COLUMNS = ("mechanism", "title", "sized_by", "sized_value_mm", "reached", "note", "flap_pp_deg",
           "upstroke_fraction", "downstroke_fraction", "min_transmission_deg",
           "envelope_x_mm", "envelope_y_mm", "envelope_z_mm", "links", "joints",
           "moving_mass_mg", "motor_torque_peak_mn_m", "motor_power_mean_mw", "peak_joint",
           "peak_joint_force_mn", "lift_to_weight", "wing_tip_speed_max_m_s",
           "spread_p5_deg", "spread_p95_deg", "spread_rejected_share")


@dataclass(frozen=True)
class Comparison:
    """The table at one target: `rows` (JSON-ready dicts, in `MECHANISMS` order), each
    mechanism's `cycles` (for the curves and the scene), and the `lesson` (sentences)."""

    target_pp_deg: float
    rows: list[dict[str, Any]]
    cycles: dict[str, Any]
    lesson: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: a number that is not finite (a spread with no sample) is None."""
        return {"target_pp_deg": self.target_pp_deg,
                "mechanisms": [{k: _finite(v) for k, v in row.items()} for row in self.rows],
                "lesson": list(self.lesson)}

    def csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in self.rows:
            writer.writerow([_cell(_finite(row[c])) for c in COLUMNS])
        return out.getvalue()


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _cell(value: Any) -> Any:
    if isinstance(value, dict):
        return " ".join(f"{k}:{v}" for k, v in value.items())
    return "" if value is None else value


def compare(target_pp_deg: float = PROTOTYPE_PP_DEG) -> Comparison:
    """Every mechanism sized to `target_pp_deg` and compared (cached per target).

    Raises:
        DesignError: `invalid-parameter` for a target outside `TARGET_RANGE_DEG`.
    """
    check_target(target_pp_deg)
    return _compare(float(target_pp_deg))


@functools.lru_cache(maxsize=16)
def _compare(target: float) -> Comparison:
    rows, cycles = [], {}
    for name in MECHANISMS:
        sizing = size_to(name, target)
        cycle = solve(sizing.design, samples=SAMPLES)
        cycles[name] = cycle
        rows.append(_row(name, sizing, cycle, amplitude_spread(name, sizing.design)))
    return Comparison(target, rows, cycles, lesson_of(target, rows))


def _row(name: str, sizing: Sizing, cycle: Any, spread: Spread) -> dict[str, Any]:
    s = cycle.summary
    if name == "rccc":
        f = solve_forces(sizing.design, SAMPLES).summary
        peak_joint = max(f.peak_reaction_n, key=f.peak_reaction_n.get)
        forces = dict(moving_mass_mg=sum(f.body_mass_mg.values()),
                      motor_torque_peak_mn_m=f.motor_torque_peak_mn_m,
                      motor_power_mean_mw=f.motor_power_mean_mw, peak_joint=peak_joint,
                      peak_joint_force_mn=1e3 * f.peak_reaction_n[peak_joint],
                      lift_to_weight=f.lift_to_weight)
        joints, links, transmission = dict(RCCC_JOINTS), len(cycle.poses), None
    else:
        f = solve_mechanism_forces(cycle)
        joint, peak = f.peak_joint
        forces = dict(moving_mass_mg=f.moving_mass_mg,
                      motor_torque_peak_mn_m=f.motor_torque_peak_mn_m,
                      motor_power_mean_mw=f.motor_power_mean_mw, peak_joint=joint,
                      peak_joint_force_mn=1e3 * peak, lift_to_weight=f.lift_to_weight)
        joints = dict(Counter(JOINT_WORDS[j.kind] for j in joints_of(cycle)))
        links, transmission = len(cycle.tracks), s.min_transmission_deg
    box = envelope_mm(name, cycle)
    return {
        "mechanism": name, "title": TITLES[name], "sized_by": sizing.parameter,
        "sized_value_mm": sizing.value_mm, "reached": sizing.reached, "note": sizing.note,
        "flap_pp_deg": s.flap_pp_deg, "upstroke_fraction": s.upstroke_fraction,
        "downstroke_fraction": s.downstroke_fraction, "min_transmission_deg": transmission,
        "envelope_x_mm": box[0], "envelope_y_mm": box[1], "envelope_z_mm": box[2],
        "links": links, "joints": joints, **forces,
        "wing_tip_speed_max_m_s": s.wing_tip_speed_max_m_s,
        "spread_p5_deg": spread.p5_deg, "spread_p95_deg": spread.p95_deg,
        "spread_rejected_share": spread.rejected_share,
    }


def moving_parts(name: str, cycle: Any) -> dict[str, Any]:
    """The parts that move, the wing left out (name -> PartMesh)."""
    parts = part_meshes(cycle.design) if name == "rccc" else mechanism_parts(cycle)
    return {k: p for k, p in parts.items() if p.body != "ground" and k != "wing"}


def envelope_mm(name: str, cycle: Any) -> tuple[float, float, float]:
    """Size (x, y, z) of the box that holds the moving linkage all turn long, mm."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for part in moving_parts(name, cycle).values():
        poses = cycle.poses[part.body][::ENVELOPE_STEP]
        v = part.vertices
        moved = np.einsum("nij,vj->nvi", poses[:, :3, :3], v) + poses[:, None, :3, 3]
        lo = np.minimum(lo, moved.min(axis=(0, 1)))
        hi = np.maximum(hi, moved.max(axis=(0, 1)))
    return tuple(float(x) for x in hi - lo)
