"""Words on screen: readouts, the status banner, the per-reading lesson, the colour legend.

Pure functions from the core's objects to Markdown/HTML strings, so the tests can compare
what is shown with what the solver returned.
"""

from __future__ import annotations

import html

import numpy as np

from ..kinematics import Cycle, Design, DesignError

#: Speed colour scale for the trails, slow -> fast, RGB 0-255 (legend and trails share it).
SPEED_ANCHORS = np.array([
    [40, 70, 200], [0, 165, 190], [110, 190, 60], [240, 160, 20], [214, 30, 40]], float)

LESSONS = {
    "spatial": (
        "**Spatial reading (the paper's prototype).** c1 is tilted on the crank by "
        "δ = asin(L1 / r) = **{tilt:.2f}°**. As the crank turns, c1 sweeps a cone about the "
        "crank axis; c2 stays perpendicular to c1 and c3 to c2, so the frame rocks about the "
        "c3 hinge: tan ψ = tan δ · sin θ for a hinge at 90°. The swing is set by the angles "
        "between the axes alone (2δ peak-to-peak), never by lengths; offsets only shape the "
        "trail and the slides."),
    "planar": (
        "**Planar reading.** c1 and c3 are parallel to the crank axis: a crank driving a "
        "slotted lever, swing 2 asin(L1 / D). The rod and the frame can slide together along "
        "the parallel axes: an *idle slide* nothing drives (held at 0 here), and one "
        "constraint is redundant. A real build locks or jams if c1 and c3 are 0.5° out of "
        "parallel, and the two strokes take unequal time (quick return)."),
    "table-1": (
        "**Table 1 taken literally cannot flap.** With c1 parallel to the crank axis, turning "
        "the crank only moves c1 sideways: its direction never changes. c2 must stay "
        "perpendicular to c1 and c3 perpendicular to c2, so no axis direction can change and "
        "the rotations lock: the frame can only shuttle along c3. The paper's DH table is an "
        "open chain whose 'forward kinematics' treats dependent joint variables as free "
        "inputs. Tilt c1 on the crank (spatial reading) to make the wing flap."),
}


def lesson(design: Design, reading: str | None = None) -> str:
    """The teaching paragraph for `reading` (default: the design's own)."""
    return LESSONS[reading or design.reading].format(tilt=design.tilt_deg)


def readouts(cycle: Cycle) -> str:
    """Per-cycle figures of the shown design, as Markdown."""
    s = cycle.summary
    slides = " · ".join(f"{name} **{v:.3f}**{_over(v, s.stroke_limit_mm)}"
                        for name, v in zip(("c1", "c2", "c3"), s.slide_stroke_mm))
    return "\n\n".join([
        f"**Flapping** {s.flap_min_deg:+.2f}° … {s.flap_max_deg:+.2f}°, "
        f"peak-to-peak **{s.flap_pp_deg:.2f}°**",
        f"**Strokes** up {100 * s.upstroke_fraction:.1f} % / down "
        f"{100 * s.downstroke_fraction:.1f} % of the turn",
        f"**Max tip speed** wing **{s.wing_tip_speed_max_m_s:.3f} m/s** · lever "
        f"{s.lever_tip_speed_max_m_s:.3f} m/s at {cycle.design.crank_hz:g} Hz",
        f"**Slide strokes** {slides} mm (limit {s.stroke_limit_mm:g} mm)",
        f"**Tip trail** {s.trail_shape}",
    ])


def _over(value: float, limit: float) -> str:
    return " (near limit)" if value > 0.9 * limit else ""


BOX_STYLES = {
    "ok": ("#e8f5e9", "#2e7d32"),
    "warn": ("#fff8e1", "#b26a00"),
    "error": ("#ffebee", "#c62828"),
}


def box(kind: str, body_html: str) -> str:
    """A coloured banner ("ok", "warn" or "error") around some HTML."""
    background, edge = BOX_STYLES[kind]
    return (f'<div class="flaplab-{kind}" style="background:{background};border-left:4px '
            f'solid {edge};padding:0.4em 0.6em;margin:0 0.5em;font-size:0.85em;'
            f'line-height:1.35">{body_html}</div>')


def status(cycle: Cycle, generation: int) -> str:
    """Banner (HTML) for an accepted design: its warnings, or that all is well."""
    head = f"<b>Design #{generation}</b>: {cycle.design.reading} reading, accepted."
    if not cycle.warnings:
        return box("ok", head)
    items = "".join(f"<li>{html.escape(w.message)}</li>" for w in cycle.warnings)
    return box("warn", f'{head}<ul style="margin:0.3em 0 0 1.1em;padding:0">{items}</ul>')


def rejection(err: DesignError, shown: Design) -> str:
    """Banner (HTML) for a rejected proposal: reason, sentence, and what stays on screen."""
    return box("error", f"<b>Rejected ({err.reason})</b>: {html.escape(err.message)}<br>"
                        f"<i>Still showing the last valid design ({shown.reading} reading).</i>")


def group_note(err: DesignError) -> str:
    """The rejection again, inside the slider group the user is working in (HTML)."""
    blame = f"<br>Parameter: <code>{err.parameter}</code>" if err.parameter else ""
    return box("error", f"<b>Rejected ({err.reason})</b>: {html.escape(err.message)}{blame}")


def speed_note(design: Design, slowdown: float) -> str:
    """Real crank frequency and what the playback shows, e.g. 38 Hz shown 100x slower."""
    hz = design.crank_hz
    return (f"Real: **{hz:g} Hz** (one beat in {1e3 / hz:.1f} ms). Shown **{slowdown:g}×** "
            f"slower: {hz / slowdown:.3g} turns/s, one beat in {slowdown / hz:.2f} s.")


def ramp(t: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """Colours (..., 3) uint8 of `t` (...) in 0..1 (clipped) along evenly spaced anchors
    (K, 3) RGB 0-255."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0) * (len(anchors) - 1)
    lo = np.minimum(t.astype(int), len(anchors) - 2)
    frac = (t - lo)[..., None]
    rgb = anchors[lo] * (1.0 - frac) + anchors[lo + 1] * frac
    return np.round(rgb).astype(np.uint8)


def speed_colors(speed: np.ndarray, top: float) -> np.ndarray:
    """Colours (..., 3) uint8 of speeds (...) on the scale 0..`top` (same units)."""
    return ramp(np.asarray(speed) / max(top, 1e-12), SPEED_ANCHORS)


def legend_html(top_m_s: float) -> str:
    """Colour bar of the trail speed scale, 0 to `top_m_s` m/s."""
    stops = ", ".join(f"rgb({r:.0f},{g:.0f},{b:.0f})" for r, g, b in SPEED_ANCHORS)
    return (
        '<div style="font-size:0.8em;padding:0 0.5em">'
        "<div>Tip trails coloured by speed (solid: wing tip, thin: lever tip; "
        "ball: tip now)</div>"
        f'<div style="height:10px;border-radius:3px;background:linear-gradient(to right, '
        f'{stops})"></div>'
        '<div style="display:flex;justify-content:space-between">'
        f"<span>0 m/s</span><span>{top_m_s / 2:.2f}</span><span>{top_m_s:.2f} m/s</span>"
        "</div></div>")
