"""The comparison as text for a page or a tab: the table (Markdown) and the teaching notes.

Pure strings from a `Comparison` (no viser): the Mechanisms tab shows them, a test reads them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..kinematics.mechanisms import four_bar
from .lesson import LAWS

SHORT = {"rccc": "R-C-C-C", "four-bar": "4-bar", "scotch-yoke": "yoke",
         "slider-crank": "slider", "slotted-lever": "slot"}

#: (label, how to show one row's value): short, so that five columns fit a side panel
METRICS: tuple[tuple[str, Any], ...] = (
    ("pp (deg)", lambda r: f"{r['flap_pp_deg']:.2f}"),
    ("upstroke %", lambda r: f"{100 * r['upstroke_fraction']:.1f}"),
    ("min mu (deg)", lambda r: "-" if r["min_transmission_deg"] is None
     else f"{r['min_transmission_deg']:.1f}"),
    ("box (mm)", lambda r: f"{r['envelope_x_mm']:.0f}x{r['envelope_y_mm']:.0f}x"
                           f"{r['envelope_z_mm']:.0f}"),
    ("links", lambda r: str(r["links"])),
    ("joints", lambda r: " ".join(f"{n}{JOINT_SHORT[k]}" for k, n in r["joints"].items())),
    ("mass (mg)", lambda r: f"{r['moving_mass_mg']:.1f}"),
    ("torque (uN m)", lambda r: f"{1e3 * r['motor_torque_peak_mn_m']:.1f}"),
    ("power (mW)", lambda r: f"{r['motor_power_mean_mw']:.3f}"),
    ("joint (mN)", lambda r: f"{r['peak_joint_force_mn']:.1f}"),
    ("lift/weight", lambda r: f"{r['lift_to_weight']:.3f}"),
    ("pp p5 (deg)", lambda r: _deg(r["spread_p5_deg"])),
    ("pp p95 (deg)", lambda r: _deg(r["spread_p95_deg"])),
)
JOINT_SHORT = {"R": "R", "C": "C", "P": "P", "pin-in-slot": "S"}
KEY = ("pp: peak-to-peak flapping; upstroke: share of the turn the wing rises; mu: "
       "transmission angle (90 ideal); box: the moving linkage's envelope, wing left out; "
       "joints: R revolute, C cylindrical, P sliding, S pin in a slot; mass: moving parts with "
       "the wing; torque: peak motor torque; power: mean motor power; joint: peak joint force; "
       "pp p5, p95: the peak-to-peak's 5th and 95th percentiles with every length off by up to "
       "+-0.05 mm (10^4 samples).")


def _deg(value: float) -> str:
    return f"{value:.2f}" if math.isfinite(value) else "-"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """One column per mechanism, one row per figure."""
    head = "| | " + " | ".join(SHORT[r["mechanism"]] for r in rows) + " |"
    rule = "|---" * (len(rows) + 1) + "|"
    body = [f"| {label} | " + " | ".join(show(r) for r in rows) + " |" for label, show in METRICS]
    sized = "Sized by: " + "; ".join(
        f"{SHORT[r['mechanism']]} {r['sized_by'].removesuffix('_mm').replace('_', ' ')} "
        f"{r['sized_value_mm']:.3f} mm" + ("" if r["reached"] else " (preset)") for r in rows)
    notes = [f"- {r['note']}" for r in rows if r["note"]]
    return "\n".join([head, rule, *body, "", sized + ".", "", *notes, "", f"*{KEY}*"])


def lesson_markdown(lesson: tuple[str, ...]) -> str:
    return "**What the numbers say about the paper's claim**\n\n" + "\n".join(
        f"- {line}" for line in lesson)


def teaching_markdown(cycles: dict[str, Any]) -> str:
    """Each mechanism's law; the four-bar's toggle positions and transmission angle; why the
    Scotch yoke's strokes are equal, with the numbers of the shown designs."""
    out = ["**The laws**"]
    for name, law in LAWS.items():
        out.append(f"- {law}")
        if name == "four-bar" and name in cycles:
            out.append(f"  {four_bar_numbers(cycles[name])}")
        if name == "scotch-yoke" and name in cycles:
            out.append(f"  {yoke_numbers(cycles[name])}")
    return "\n".join(out)


def four_bar_numbers(cycle: Any) -> str:
    d = cycle.design
    te, pe, tf, pf = (float(x) for x in four_bar.toggles(
        d.ground_mm, d.crank_mm, d.coupler_mm, d.rocker_mm, d.branch))
    split = (tf - te) % (2 * math.pi) / (2 * math.pi)
    return (f"Here ({d.branch_name} branch): extended toggle at crank angle "
            f"{math.degrees(te):.1f} deg (line {d.crank_mm + d.coupler_mm:.2f} mm), folded at "
            f"{math.degrees(tf):.1f} deg (line {d.coupler_mm - d.crank_mm:.2f} mm), "
            f"{math.degrees((tf - te) % (2 * math.pi)):.1f} deg apart: strokes "
            f"{100 * split:.1f}/{100 * (1 - split):.1f} %; swing "
            f"{math.degrees(abs(pe - pf)):.2f} deg; transmission angle between "
            f"{cycle.summary.min_transmission_deg:.1f} and 90 deg (drawn: the two toggle lines).")


def yoke_numbers(cycle: Any) -> str:
    psi = np.asarray(cycle.flap_deg)
    hi, lo = cycle.crank_deg[int(np.argmax(psi))], cycle.crank_deg[int(np.argmin(psi))]
    return (f"Here: highest at crank angle {hi:.0f} deg, lowest at {lo:.0f} deg, "
            f"{(lo - hi) % 360:.0f} deg apart, so up and down each take "
            f"{100 * cycle.summary.upstroke_fraction:.1f} % of the turn "
            f"(drawn: the crank pin at the two turning points, opposite on its circle).")
