"""The lesson under the design: the law that applies to the shown design, with its numbers.

`lesson(cycle)` picks the law from the design (KINEMATICS.md section 3) and writes it with the
design's own values, symbols named as the sliders are (L1 = crank radius, r = rod length, ...),
next to what the solved cycle shows, so the sentence and the screen can be compared:

- spatial reading, hinge at 90 deg: tan psi = tan delta sin theta, 2 delta peak-to-peak;
- spatial reading, inclined hinge: sin psi_max = sin delta / sin gamma, with the stroke split;
- spatial reading, hinge below the tilt: the output spins round instead of rocking;
- other twists than 90 deg: the spherical four-bar's input-output equation;
- then the trail: c2 offset and hinge offset open it into a leaf or a figure-of-eight;
- planar reading: the slotted lever, asin((L1 + e) / D) + asin((L1 - e) / D);
- Table 1 literally: why the rotations lock.
A failing design (its `cycle.failures`) adds what fails and what the animation shows.
"""

from __future__ import annotations

import math

from ..kinematics import Cycle, Design, DesignError, parameter_words
from .failures import failures_of

RIGHT_DEG = 90.0
TOLERANCE_DEG = 1e-9


def lesson(cycle: Cycle) -> str:
    """Markdown paragraphs: the law of the shown design, its trail, what fails (if anything)."""
    d = cycle.design
    if d.reading == "table-1":
        parts = [table_1_law(cycle)]
    elif d.reading == "planar":
        parts = [planar_law(cycle)]
    else:
        parts = [spatial_law(cycle), trail_law(cycle)]
    parts += [failure_note(err, cycle) for err in failures_of(cycle)
              if err.reason != "no-flapping"]     # Table 1's law already says why
    return "\n\n".join(parts)


def tilt_sentence(d: Design) -> str:
    """delta = asin(L1 / r) with the slider values."""
    return (f"c1 is tilted on the crank by δ = asin(L1 / r), with L1 = crank radius "
            f"**{d.crank_radius_mm:.2f} mm** and r = rod length **{d.rod_length_mm:.3f} mm**: "
            f"δ = **{d.tilt_deg:.2f}°**.")


def spatial_law(cycle: Cycle) -> str:
    d, s = cycle.design, cycle.summary
    delta, gamma = d.tilt_deg, d.hinge_angle_deg
    shown = f"(shown: **{s.flap_pp_deg:.2f}°**, strokes up {_pct(s.upstroke_fraction)} / " \
            f"down {_pct(s.downstroke_fraction)} of the turn)"
    if gamma < delta:
        return (f"**Hinge below the tilt: the output spins.** {tilt_sentence(d)} The hinge "
                f"angle γ = **{gamma:g}°** is smaller than δ, so sin δ / sin γ = "
                f"{_ratio(delta, gamma):.3f} > 1: no rocking angle ψ satisfies sin ψmax = "
                "sin δ / sin γ, and the frame turns right round with the crank instead of "
                "flapping. Rocking needs γ > δ.")
    if not _right(d.twist_c1_c2_deg) or not _right(d.twist_c2_c3_deg):
        return (f"**Spherical four-bar with other twists.** {tilt_sentence(d)} With the "
                f"c1-c2 angle **{d.twist_c1_c2_deg:g}°** and the c2-c3 angle "
                f"**{d.twist_c2_c3_deg:g}°** (not both 90°), the rotations follow the "
                "spherical four-bar's input-output equation A cos ψ + B sin ψ + C = 0, whose "
                "coefficients hold only the angles between the axes (δ, the hinge angle γ = "
                f"{gamma:g}° and the two twists) {shown}. Lengths and offsets never change the "
                "swing; they shape the trail and the slides.")
    if _right(gamma):
        return (f"**Perpendicular hinge (hinge angle γ = 90°).** {tilt_sentence(d)} As the "
                "crank turns, c1 sweeps a cone about the crank axis; c2 stays perpendicular "
                "to c1 and c3 to c2, so the frame rocks about the c3 hinge with "
                "tan ψ = tan δ · sin θ (θ = crank angle): ψ swings ±δ, "
                f"**2δ = {2 * delta:.2f}°** peak-to-peak {shown}, the two strokes equal. "
                "The swing is set by the angles between the axes alone, never by lengths; "
                "offsets only shape the trail and the slides.")
    psi_max = math.degrees(math.asin(_ratio(delta, gamma)))
    return (f"**Inclined hinge (hinge angle γ = {gamma:g}°).** {tilt_sentence(d)} With the "
            "hinge inclined to the crank axis, the frame rocks with "
            f"sin ψmax = sin δ / sin γ = sin {delta:.2f}° / sin {gamma:g}° = "
            f"{_ratio(delta, gamma):.3f}: ψmax = {psi_max:.2f}°, "
            f"**{2 * psi_max:.2f}°** peak-to-peak {shown}. The strokes no longer take equal "
            f"time: up **{_pct(s.upstroke_fraction)}** / down **{_pct(s.downstroke_fraction)}** "
            "of the turn, a quick return. At γ = 90° both take half the turn; at γ = δ the "
            "assembly modes meet and below it the output spins.")


def trail_law(cycle: Cycle) -> str:
    """Why the tip trail is an arc, a leaf or a figure-of-eight (KINEMATICS.md section 6)."""
    d, s = cycle.design, cycle.summary
    delta = math.radians(d.tilt_deg)
    big_delta, b = d.c2_offset_mm, d.hinge_offset_mm
    c1 = -big_delta * math.sin(delta) * math.cos(delta)
    s2 = b * math.sin(delta) ** 2 / 2.0
    predicted = "figure-of-eight" if abs(big_delta) < abs(b) * math.tan(delta) else "leaf"
    if big_delta == 0.0 and b == 0.0:
        predicted = "plain arc"
    others = [f"{parameter_words(n)} {getattr(d, n):g}" for n in
              ("rod_offset_mm", "c1_skew_deg") if getattr(d, n) != 0.0]
    extra = (f" ({' and '.join(others)} also shape it, beyond this leading-order rule)"
             if others else "")
    return (f"**Tip trail.** The frame only turns about c3 and slides along it, so a tip moves "
            f"on a cylinder about c3; unrolled, u = R (ψ − ψmid) across and w = the c3 slide "
            f"along it, w ≈ C1 cos θ + S2 sin 2θ. The c2 offset Δ = **{big_delta:g} mm** gives "
            f"C1 ≈ −Δ sin δ cos δ = {c1:.3f} mm (opens a leaf); the hinge offset "
            f"b = **{b:g} mm** gives S2 ≈ b sin²δ / 2 = {s2:.3f} mm (a figure-of-eight when "
            f"|Δ| < |b| tan δ = {abs(b) * math.tan(delta):.3f} mm). Expected: {predicted}"
            f"{extra}; shown: **{_shape(s.trail_shape)}**, the c3 slide spanning "
            f"{s.slide_stroke_mm[2]:.3f} mm (see the stroke-plane plot).")


def planar_law(cycle: Cycle) -> str:
    d, s = cycle.design, cycle.summary
    l1, big_d = d.crank_radius_mm, d.rod_length_mm
    e = d.frame_width_mm + d.rod_offset_mm
    swing = math.degrees(math.asin(min(1.0, (l1 + e) / big_d))
                         + math.asin(max(-1.0, min(1.0, (l1 - e) / big_d))))
    split = ("equal strokes, since the slot passes through the hinge (e = 0)" if e == 0.0 else
             f"strokes up **{_pct(s.upstroke_fraction)}** / down "
             f"**{_pct(s.downstroke_fraction)}** of the turn: the offset slot gives a quick "
             "return")
    return (f"**Planar reading: a crank and a slotted lever.** c1 and c3 are parallel to the "
            f"crank axis. The crank pin, at L1 = crank radius **{l1:.2f} mm**, slides in the "
            f"slot c2 of a lever hinged at D = rod length **{big_d:.3f} mm** from the motor "
            f"axis, the slot offset from the hinge by e = frame width + rod offset = "
            f"**{e:g} mm**: swing = asin((L1 + e) / D) + asin((L1 − e) / D) = "
            f"**{swing:.2f}°** (shown: **{s.flap_pp_deg:.2f}°**), {split}. The rod and the "
            "frame can also slide together along the parallel axes: an *idle slide* nothing "
            "drives (held at 0 here), and one constraint is redundant, so a real build locks "
            "or jams if c1 and c3 are 0.5° out of parallel.")


def table_1_law(cycle: Cycle) -> str:
    d, s = cycle.design, cycle.summary
    gamma = d.hinge_angle_deg
    shuttle = 2.0 * d.crank_radius_mm / max(math.sin(math.radians(gamma)), 1e-12)
    return ("**Table 1 taken literally cannot flap.** With c1 parallel to the crank axis, "
            f"the crank pin (L1 = crank radius **{d.crank_radius_mm:.2f} mm**) carries c1 round "
            "a circle without ever changing its direction. c2 must stay perpendicular to c1 "
            "and c3 perpendicular to c2, so no axis direction can change and the rotations "
            f"lock (flapping **{s.flap_pp_deg:.2f}°**): the frame only shuttles "
            f"**{s.slide_stroke_mm[2]:.2f} mm** along c3 (2 L1 / sin γ = {shuttle:.2f} mm at the "
            f"hinge angle γ = {gamma:g}°), which is what the animation shows. The paper's DH "
            "table is an open chain whose 'forward kinematics' treats dependent joint "
            "variables as free inputs. Tilt c1 on the crank (spatial reading) to make the "
            "wing flap.")


def failure_note(err: DesignError, cycle: Cycle) -> str:
    """What a failing design does wrong, and what the animation shows of it."""
    if err.reason == "stroke-exceeded":
        return (f"**Why it cannot run as built ({err.reason}).** {err.message} The animation "
                "shows the motion the joint would need: its sleeve in red, its travel as a "
                "red bar with the end stops marked.")
    return f"**Why it cannot flap ({err.reason}).** {err.message}"


def _ratio(delta_deg: float, gamma_deg: float) -> float:
    return math.sin(math.radians(delta_deg)) / max(math.sin(math.radians(gamma_deg)), 1e-12)


def _right(angle_deg: float) -> bool:
    return abs(angle_deg - RIGHT_DEG) < TOLERANCE_DEG


def _pct(fraction: float) -> str:
    return f"{100 * fraction:.1f} %"


def _shape(shape: str) -> str:
    return {"figure-eight": "figure-of-eight", "arc": "plain arc"}.get(shape, shape)
