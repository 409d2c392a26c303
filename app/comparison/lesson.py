"""What the comparison says about the paper's claim, written from the table's own numbers.

The paper calls its R-C-C-C "lighter", "less complex" and built of "minimal components" than
the four-bars, string and six-bar designs and its authors' slotted lever, in words only. Each
sentence here is made from the rows it is shown with (sorted, compared, counted), so no
sentence can say what the numbers do not. `LAWS` is each mechanism's own lesson: its law,
its symbols named as its sliders are.
"""

from __future__ import annotations

from typing import Any

LAWS = {
    "rccc": (
        "R-C-C-C: tan(psi) = tan(delta) sin(theta), the tilt delta of c1 given by sin(delta) = "
        "crank radius / rod length; peak-to-peak 2 delta = 2 asin(crank radius / rod length) "
        "(hinge angle 90 deg). Both strokes take half the turn."),
    "four-bar": (
        "Four-bar: the rocker turns back at the two toggle positions, where crank and coupler "
        "lie in one line. Extended (crank + coupler) and folded (coupler - crank): the law of "
        "cosines in the triangle of ground, rocker and that line gives the rocker's angle, "
        "cos(angle at the hinge) = (rocker^2 + ground^2 - line^2) / (2 rocker ground), so the "
        "swing is the difference of the two. The crank angle between them is not 180 deg, so "
        "the strokes take unequal time. Transmission angle mu between coupler and rocker: "
        "cos(mu) = (coupler^2 + rocker^2 - f^2) / (2 coupler rocker), f the crank pin's "
        "distance from the hinge; worst at crank angle 0 and 180 deg."),
    "scotch-yoke": (
        "Scotch yoke: the yoke rides at height crank radius x sin(theta), so psi = "
        "atan(crank radius sin(theta) / lever arm); peak-to-peak 2 atan(crank radius / lever "
        "arm). Why the strokes are equal: sin(theta) is the same at theta and 180 deg - "
        "theta, so the wing is highest at exactly 90 deg and lowest at exactly 270 deg, half "
        "a turn apart. It is the R-C-C-C's law, with lever arm = sqrt(rod length^2 - crank "
        "radius^2)."),
    "slider-crank": (
        "Slider-crank: the slider sits at s = crank radius cos(theta) + sqrt(rod length^2 - "
        "(offset - crank radius sin(theta))^2) and psi = atan((s - s_mid) / lever arm). Its "
        "dead centres, crank and rod in line, bound the travel; an offset puts them less than "
        "180 deg apart: a quick return."),
    "slotted-lever": (
        "Slotted lever: the lever turns back where its slot is tangent to the crank pin's "
        "circle, sin = (slot offset -+ crank radius) / pivot distance; peak-to-peak "
        "asin((crank radius - slot offset) / pivot distance) + asin((crank radius + slot "
        "offset) / pivot distance). The two tangent points are not opposite: unequal strokes."),
}


def _name(row: dict) -> str:
    return row["title"]


def _split(row: dict) -> str:
    return f"{100 * row['upstroke_fraction']:.1f}/{100 * row['downstroke_fraction']:.1f}"


def lesson_of(target: float, rows: list[dict[str, Any]]) -> tuple[str, ...]:
    """Sentences for the paper's claim, from the rows of the table at `target` deg."""
    by = {r["mechanism"]: r for r in rows}
    rccc = by["rccc"]
    out = []
    missed = [r for r in rows if not r["reached"]]
    out.append(f"Each mechanism was sized to {target:.2f} deg peak-to-peak by one dimension, the "
               "same wing, drive and materials" + (
                   "; " + ", ".join(_name(r) for r in missed) + " could not reach it and "
                   "show their preset." if missed else "; all five reach it."))
    equal = [r for r in rows if abs(r["upstroke_fraction"] - 0.5) < 0.005]
    quick = [r for r in rows if abs(r["upstroke_fraction"] - 0.5) >= 0.005]
    out.append("Equal strokes (up/down within 0.5 % of 50/50): "
               + (", ".join(_name(r) for r in equal) or "none")
               + ("; unequal: " + ", ".join(f"{_name(r)} {_split(r)}" for r in quick)
                  if quick else "") + ".")
    links = sorted(rows, key=lambda r: r["links"])
    fewest = [r for r in rows if r["links"] == links[0]["links"]]
    more = [r for r in rows if r["links"] > rccc["links"]]
    out.append(f"Moving links: the R-C-C-C has {rccc['links']} and "
               f"{sum(rccc['joints'].values())} joints (" + _joints(rccc) + "); fewest: "
               + ", ".join(f"{_name(r)} ({r['links']})" for r in fewest)
               + ("; more than the R-C-C-C: " + ", ".join(_name(r) for r in more)
                  if more else "; none has more") + ". 'Minimal components' "
               + ("holds: no mechanism here has fewer moving links." if rccc in fewest else
                  "does not hold against " + ", ".join(_name(r) for r in fewest) + "."))
    mass = sorted(rows, key=lambda r: r["moving_mass_mg"])
    rank = mass.index(rccc) + 1
    out.append(f"Moving mass with the same {target:.0f} deg wing: lightest {_name(mass[0])} "
               f"({mass[0]['moving_mass_mg']:.1f} mg), heaviest {_name(mass[-1])} "
               f"({mass[-1]['moving_mass_mg']:.1f} mg); the R-C-C-C "
               f"({rccc['moving_mass_mg']:.1f} mg) is number {rank} of {len(rows)}, so "
               + ("'lighter' holds here." if rank == 1 else "'lighter' does not hold with these "
                  "parts (each drawn with one bar size, the R-C-C-C's with its flapping "
                  "lever along the wing; the wing is the same for all)."))
    torque = sorted(rows, key=lambda r: r["motor_torque_peak_mn_m"])
    power = [r["motor_power_mean_mw"] for r in rows]
    out.append(f"Peak motor torque from {torque[0]['motor_torque_peak_mn_m'] * 1e3:.1f} "
               f"({_name(torque[0])}) to {torque[-1]['motor_torque_peak_mn_m'] * 1e3:.1f} uN m "
               f"({_name(torque[-1])}); mean power {min(power):.3f} to {max(power):.3f} mW, "
               "nearly all of it into the air, which the same wing motion sets.")
    lw = [r["lift_to_weight"] for r in rows]
    out.append(f"Lift-to-weight {min(lw):.3f} to {max(lw):.3f}: "
               + ("no mechanism lifts the vehicle at this amplitude and 38 Hz; the amplitude "
                  "and frequency decide that, not the linkage." if max(lw) < 1 else
                  "some mechanisms here lift their weight."))
    width = sorted(rows, key=lambda r: r["spread_p95_deg"] - r["spread_p5_deg"])
    out.append("Under +-0.05 mm on every length the amplitude's p5-p95 band is "
               f"{_band(width[0]):.2f} deg wide at best "
               f"({_name(width[0])}) and {_band(width[-1]):.2f} deg at worst "
               f"({_name(width[-1])}).")
    defined = [r for r in rows if r["min_transmission_deg"] is not None]
    if defined:
        worst = min(defined, key=lambda r: r["min_transmission_deg"])
        out.append(f"Worst transmission angle: {_name(worst)} "
                   f"{worst['min_transmission_deg']:.1f} deg (90 is ideal; the slots push "
                   "square, the price is sliding contact). The spatial R-C-C-C has no planar "
                   "transmission angle.")
    return tuple(out)


def _band(row: dict) -> float:
    return row["spread_p95_deg"] - row["spread_p5_deg"]


def _joints(row: dict) -> str:
    return ", ".join(f"{n} {k}" for k, n in row["joints"].items())
