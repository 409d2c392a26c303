"""The lesson under the design: the law that applies to the shown design, with its numbers.

`lesson(cycle)` picks the law from the design (docs/model.md section 4) and writes it with
the design's own values, symbols named as the sliders are (L1 = crank radius, r = rod length,
...), next to what the solved cycle shows (`cycle.summary`, the numbers of the
readouts beside it), so the sentence and the screen can be compared:

- spatial reading, hinge at 90 deg: tan psi = tan delta sin theta, 2 delta peak-to-peak;
- spatial reading, inclined hinge: sin psi_max = sin delta / sin gamma, with the stroke split;
- spatial reading, hinge below the tilt: the output spins round instead of rocking;
- other twists than 90 deg: the spherical four-bar's input-output equation;
- then the trail: c2 offset and hinge offset open it into a leaf or a figure-of-eight;
- planar reading: the slotted lever, swing asin((L1 + e) / D) + asin((L1 - e) / D) and its
  quick return, strokes (180 deg +- swing) / 360 deg of the turn;
- Table 1 literally: why the rotations lock.
A failing design (its `cycle.failures`) adds what fails and what the animation shows.

House rule, which tests/test_viewer_lessons.py checks over presets and random designs: a bold
figure is a claim about the screen. Every bold split ("**55.0 %**"), every bold amplitude
followed by "peak-to-peak" and every bold trail shape is the summary's own value; a law's
value is printed beside the shown one only where the two agree, otherwise the sentence says
that the law does not apply and shows what the cycle does.
"""

from __future__ import annotations

import math

from ..kinematics import Cycle, Design, DesignError, parameter_words
from .failures import failures_of

RIGHT_DEG = 90.0
TOLERANCE_DEG = 1e-9
#: Offsets that move the axes off the one point they share in the paper's drawing.
OFFSETS = ("c2_offset_mm", "hinge_offset_mm", "frame_width_mm", "rod_offset_mm", "c1_skew_deg")
#: What makes each trail shape (how the classifier in app/kinematics/summary.py tells them).
OPENING = {"arc": "the two strokes retrace one path",
           "leaf": "the two strokes pass each flapping angle at different c3 slides without "
                   "crossing",
           "figure-eight": "the two strokes cross each other"}
#: The trail shapes of `app.kinematics.TRAIL_SHAPES` in words.
SHAPE_WORDS = {"arc": "plain arc", "leaf": "leaf", "figure-eight": "figure-of-eight"}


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


def split_words(cycle: Cycle) -> str:
    """The stroke split the readouts show: "up **55.0 %** / down **45.0 %** of the turn"."""
    s = cycle.summary
    return (f"up **{_pct(s.upstroke_fraction)}** / down **{_pct(s.downstroke_fraction)}** "
            "of the turn")


def equal_split(cycle: Cycle) -> bool:
    """Whether the readouts show the two strokes taking the same time (to their 0.1 %)."""
    s = cycle.summary
    return _pct(s.upstroke_fraction) == _pct(s.downstroke_fraction)


def spatial_law(cycle: Cycle) -> str:
    d, s = cycle.design, cycle.summary
    delta, gamma = d.tilt_deg, d.hinge_angle_deg
    if gamma < delta:
        return (f"**Hinge below the tilt: the output spins.** {tilt_sentence(d)} The hinge "
                f"angle γ = **{gamma:g}°** is smaller than δ, so sin δ / sin γ = "
                f"{_ratio(delta, gamma):.3f} > 1: no rocking angle ψ satisfies sin ψmax = "
                "sin δ / sin γ, and the frame turns right round with the crank instead of "
                "flapping. Rocking needs γ > δ.")
    shown = f"(shown: **{s.flap_pp_deg:.2f}°** peak-to-peak, strokes {split_words(cycle)})"
    if not _right(d.twist_c1_c2_deg) or not _right(d.twist_c2_c3_deg):
        return (f"**Spherical four-bar with other twists.** {tilt_sentence(d)} With the "
                f"c1-c2 angle **{d.twist_c1_c2_deg:g}°** and the c2-c3 angle "
                f"**{d.twist_c2_c3_deg:g}°** (not both 90°), the rotations follow the "
                "spherical four-bar's input-output equation A cos ψ + B sin ψ + C = 0, whose "
                "coefficients hold only the angles between the axes (δ, the hinge angle γ = "
                f"{gamma:g}° and the two twists) {shown}. Lengths and offsets never change the "
                "swing; they shape the trail and the slides.")
    if _right(gamma):
        strokes = ("the two strokes take equal time, half the turn each, as the sine is "
                   "symmetric" if equal_split(cycle) else f"strokes {split_words(cycle)}")
        return (f"**Perpendicular hinge (hinge angle γ = 90°).** {tilt_sentence(d)} As the "
                "crank turns, c1 sweeps a cone about the crank axis; c2 stays perpendicular "
                "to c1 and c3 to c2, so the frame rocks about the c3 hinge with "
                "tan ψ = tan δ · sin θ (θ = crank angle): ψ swings ±δ, "
                f"2δ = **{2 * delta:.2f}°** peak-to-peak (shown: **{s.flap_pp_deg:.2f}°** "
                f"peak-to-peak); {strokes}. The swing is set by the angles between the axes "
                "alone, never by lengths; offsets only shape the trail and the slides.")
    psi_max = math.degrees(math.asin(_ratio(delta, gamma)))
    return (f"**Inclined hinge (hinge angle γ = {gamma:g}°).** {tilt_sentence(d)} With the "
            "hinge inclined to the crank axis, the frame rocks with "
            f"sin ψmax = sin δ / sin γ = sin {delta:.2f}° / sin {gamma:g}° = "
            f"{_ratio(delta, gamma):.3f}: ψmax = {psi_max:.2f}°, "
            f"**{2 * psi_max:.2f}°** peak-to-peak {shown}. {inclined_strokes(cycle)} At "
            "γ = 90° both take half the turn; at γ = δ the assembly modes meet and below it "
            "the output spins.")


def inclined_strokes(cycle: Cycle) -> str:
    """The stroke split (shown just before) in words: a quick return, unless so close to
    90 deg that the readout cannot tell."""
    if equal_split(cycle):
        return "So close to 90° the strokes still take equal time to the readout's 0.1 %."
    return "The strokes no longer take equal time: a quick return."


def trail_law(cycle: Cycle) -> str:
    """Why the tip trail is an arc, a leaf or a figure-of-eight (docs/model.md section 7):
    the leading-order rule where it applies, and what the solved trail is."""
    d = cycle.design
    delta = math.radians(d.tilt_deg)
    big_delta, b = d.c2_offset_mm, d.hinge_offset_mm
    c1 = -big_delta * math.sin(delta) * math.cos(delta)
    s2 = b * math.sin(delta) ** 2 / 2.0
    limit = abs(b) * math.tan(delta)
    rule = (f"**Tip trail.** The frame only turns about c3 and slides along it, so a tip moves "
            f"on a cylinder about c3; unrolled, u = R (ψ − ψmid) across and w = the c3 slide "
            f"along it, w ≈ C1 cos θ + S2 sin 2θ. The c2 offset Δ = **{big_delta:g} mm** gives "
            f"C1 ≈ −Δ sin δ cos δ = {_fixed(c1, 3)} mm (opens a leaf); the hinge offset "
            f"b = **{b:g} mm** gives S2 ≈ b sin²δ / 2 = {_fixed(s2, 3)} mm (a figure-of-eight "
            f"when |Δ| < |b| tan δ = {_fixed(limit, 3)} mm).")
    return f"{rule} {trail_verdict(cycle)}"


def trail_verdict(cycle: Cycle) -> str:
    """The trail the cycle shows, and why, without claiming a shape the screen contradicts."""
    d, s = cycle.design, cycle.summary
    shown = (f"{OPENING[s.trail_shape]}: the trail is a **{_shape(s.trail_shape)}**, the c3 "
             f"slide spanning {_fixed(s.slide_stroke_mm[2], 3)} mm (see the stroke-plane plot)")
    apart = [f"{parameter_words(n)} {getattr(d, n):g} {_unit(n)}" for n in OFFSETS
             if getattr(d, n) != 0.0]
    if not apart:
        return f"All the axes meet at one point, so nothing slides: {shown}."
    why_not = _rule_misses(d)
    if why_not:
        return (f"That rule is for a perpendicular hinge (γ = 90°), axes at right angles to "
                f"each other and c1 through the crank axis; here {why_not}, so it predicts "
                f"nothing. The axes do not all meet at one point ({', '.join(apart)}), and "
                f"the solved cycle shows what that does: {shown}.")
    limit = abs(d.hinge_offset_mm) * math.tan(math.radians(d.tilt_deg))
    predicted = "figure-eight" if abs(d.c2_offset_mm) < limit else "leaf"
    if predicted == s.trail_shape:
        return f"To leading order: a {_shape(predicted)}. Solved, {shown}."
    return (f"To leading order the rule gives a {_shape(predicted)}, but it leaves out the "
            f"frame width ({d.frame_width_mm:g} mm) and higher powers of δ, which decide "
            f"here: {shown}.")


def _rule_misses(d: Design) -> str:
    """Why the leading-order trail rule does not apply to `d` (empty when it does)."""
    misses = []
    if not _right(d.hinge_angle_deg):
        misses.append(f"the hinge angle γ is {d.hinge_angle_deg:g}°")
    if not _right(d.twist_c1_c2_deg) or not _right(d.twist_c2_c3_deg):
        misses.append(f"the c1-c2 and c2-c3 angles are {d.twist_c1_c2_deg:g}° and "
                      f"{d.twist_c2_c3_deg:g}°")
    if d.rod_offset_mm != 0.0:
        misses.append(f"the rod offset ({d.rod_offset_mm:g} mm) keeps c1 off c2")
    if d.c1_skew_deg != 0.0:
        misses.append(f"the c1 tilt azimuth ({d.c1_skew_deg:g}°) takes c1 past the crank axis")
    return " and ".join(misses)


def planar_law(cycle: Cycle) -> str:
    """The crank and slotted lever: its swing, its quick return (even with e = 0) and its
    trail, each beside what the cycle shows."""
    d, s = cycle.design, cycle.summary
    l1, big_d = d.crank_radius_mm, d.rod_length_mm
    e = d.frame_width_mm + d.rod_offset_mm
    swing = math.degrees(math.asin(min(1.0, (l1 + e) / big_d))
                         + math.asin(max(-1.0, min(1.0, (l1 - e) / big_d))))
    slow, quick = (180.0 + swing) / 360.0, (180.0 - swing) / 360.0
    return (f"**Planar reading: a crank and a slotted lever.** c1 and c3 are parallel to the "
            f"crank axis. The crank pin, at L1 = crank radius **{l1:.2f} mm**, slides in the "
            f"slot c2 of a lever hinged at D = rod length **{big_d:.3f} mm** from the motor "
            f"axis, the slot offset from the hinge by e = frame width + rod offset = "
            f"**{e:g} mm**: swing = asin((L1 + e) / D) + asin((L1 − e) / D) = "
            f"**{swing:.2f}°** peak-to-peak (shown: **{s.flap_pp_deg:.2f}°** peak-to-peak). "
            f"{planar_strokes(cycle, slow, quick, e)} {planar_trail(cycle)} The rod and the "
            "frame can also slide together along the parallel axes: an *idle slide* nothing "
            "drives (held at 0 here), and one constraint is redundant, so a real build locks "
            "or jams if c1 and c3 are 0.5° out of parallel.")


def planar_strokes(cycle: Cycle, slow: float, quick: float, e: float) -> str:
    """The slotted lever's quick return: its ends are where the slot touches the crank
    circle, two crank positions 180 deg - swing apart."""
    s = cycle.summary
    law = (f"The lever turns back where the slot is tangent to the crank circle, and those two "
           f"crank positions are 180° − swing apart, so the strokes take (180° ± swing) / 360° "
           f"of the turn: {_pct(slow)} and {_pct(quick)}")
    if {_pct(slow), _pct(quick)} != {_pct(s.upstroke_fraction), _pct(s.downstroke_fraction)}:
        return f"{law}; shown: {split_words(cycle)}."
    even = " even with the slot through the hinge (e = 0)" if e == 0.0 else ""
    return (f"{law}, shown as {split_words(cycle)}: a crank and slotted lever returns "
            f"quickly{even}.")


def planar_trail(cycle: Cycle) -> str:
    shape = cycle.summary.trail_shape
    if shape == "arc":
        return ("Every part moves in planes across the crank axis, so the two strokes retrace "
                f"one path: the trail is a **{_shape(shape)}**.")
    return f"The trail is a **{_shape(shape)}**."


def table_1_law(cycle: Cycle) -> str:
    d, s = cycle.design, cycle.summary
    gamma = d.hinge_angle_deg
    shuttle = 2.0 * d.crank_radius_mm / max(math.sin(math.radians(gamma)), 1e-12)
    return ("**Table 1 taken literally cannot flap.** With c1 parallel to the crank axis, "
            f"the crank pin (L1 = crank radius **{d.crank_radius_mm:.2f} mm**) carries c1 round "
            "a circle without ever changing its direction. c2 must stay perpendicular to c1 "
            "and c3 perpendicular to c2, so no axis direction can change and the rotations "
            f"lock (flapping **{s.flap_pp_deg:.2f}°** peak-to-peak): the frame only shuttles "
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
    return f"{_fixed(100 * fraction, 1)} %"


def _fixed(value: float, digits: int) -> str:
    """`value` to `digits` decimals, never "-0.000" (a negative number that rounds to 0)."""
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _unit(name: str) -> str:
    return "°" if name.endswith("_deg") else "mm"


def _shape(shape: str) -> str:
    return SHAPE_WORDS.get(shape, shape)
