"""Words on screen: readouts, the status banner, a refused change, the speed note.

The lesson lives in `app.viewer.lessons`; the trails' speed scale and its legend in
`app.export.speed_scale` (the offline HTML page uses them too).

Pure functions from the core's objects to Markdown/HTML strings, so the tests can compare
what is shown with what the solver returned.
"""

from __future__ import annotations

import html
from typing import Any

from ..export.speed_scale import SPEED_ANCHORS, legend_html, ramp, speed_colors
from ..kinematics import Cycle, Design, DesignError, parameter_words
from ..kinematics.design import parameter_names, parameter_range
from .failures import failures_of, shown_sentence

__all__ = ["SPEED_ANCHORS", "box", "legend_html", "ramp", "readouts", "rejection",
           "speed_colors", "speed_note", "status", "tried_words"]

NO_SWING_DEG = 1e-6


def readouts(cycle: Cycle) -> str:
    """Per-cycle figures of the shown design, as Markdown."""
    s = cycle.summary
    slides = " · ".join(f"{name} **{v:.3f}**{_over(v, s.stroke_limit_mm)}"
                        for name, v in zip(("c1", "c2", "c3"), s.slide_stroke_mm))
    strokes = (f"up {100 * s.upstroke_fraction:.1f} % / down "
               f"{100 * s.downstroke_fraction:.1f} % of the turn" if s.flap_pp_deg > NO_SWING_DEG
               else "none: the frame does not turn")
    return "\n\n".join([
        f"**Flapping** {s.flap_min_deg:+.2f}° … {s.flap_max_deg:+.2f}°, "
        f"peak-to-peak **{s.flap_pp_deg:.2f}°**",
        f"**Strokes** {strokes}",
        f"**Max tip speed** wing **{s.wing_tip_speed_max_m_s:.3f} m/s** · lever "
        f"{s.lever_tip_speed_max_m_s:.3f} m/s at {cycle.design.crank_hz:g} Hz",
        f"**Slide strokes** {slides} mm (limit {s.stroke_limit_mm:g} mm)",
        f"**Tip trail** {s.trail_shape}",
    ])


def _over(value: float, limit: float) -> str:
    if value > limit * (1.0 + 1e-9):
        return " (**over the limit**)"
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


def status(cycle: Cycle, generation: int, name: str) -> str:
    """Banner (HTML) for the design shown: accepted (with its warnings), or that it cannot
    flap and what the animation shows instead. `name`: the design in words."""
    failures = failures_of(cycle)
    head = (f"{title_tag(name)}<b>Design #{generation}</b> ({html.escape(name)}, "
            f"{cycle.design.reading} reading)")
    if failures:
        items = "".join(f"<li><b>Cannot flap ({e.reason})</b>: {html.escape(e.message)} "
                        f"<i>{html.escape(shown_sentence(e, cycle))}</i></li>"
                        for e in failures)
        return box("error", f'{head}: <b>cannot flap</b>.<ul style="margin:0.3em 0 0 1.1em;'
                            f'padding:0">{items}</ul>')
    if not cycle.warnings:
        return box("ok", f"{head}: accepted.")
    items = "".join(f"<li>{html.escape(w.message)}</li>" for w in cycle.warnings)
    return box("warn", f'{head}: accepted.<ul style="margin:0.3em 0 0 1.1em;padding:0">'
                       f"{items}</ul>")


def rejection(err: DesignError, tried: str, shown: str) -> str:
    """Banner (HTML) for a refused change: what was tried, why not, what stays on screen.

    Args:
        tried: the change in words, e.g. "crank radius 4.9 mm" or "preset table-1-literal".
        shown: the design still shown, in words.
    """
    where = getattr(err, "crank_deg", None)
    turn = (f" The turn fails at crank angle <b>{where:.0f}°</b>." if where is not None
            else "")
    return box("error", f"{title_tag(shown)}<b>Refused: {html.escape(tried)}</b> ({err.reason}): "
                        f"{html.escape(err.message)}{turn}<br><i>Still showing the last valid "
                        f"design ({html.escape(shown)}); the control is back at its value."
                        "</i>")


def title_tag(name: str) -> str:
    """A hidden element naming the tab: the viewer page's script (static/viewer-title.js)
    makes it the document title, "FlapLab - <design>"."""
    return f'<span data-flaplab-title="{html.escape(page_title(name))}" hidden></span>'


def page_title(name: str) -> str:
    """The browser tab's title for the design `name` (in words)."""
    return f"FlapLab - {name}"


def tried_words(name: str, value: Any) -> str:
    """A refused widget value in words: "crank radius 4.9 mm", "reading 'x'"."""
    rng = parameter_range(name) if name in parameter_names() else None
    if rng is not None and isinstance(value, (int, float)) and not isinstance(value, bool):
        return f"{parameter_words(name)} {value:g} {rng.unit}"
    shown = value if isinstance(value, str) and rng is None else repr(value)  # text on a slider
    return f"{parameter_words(name)} {shown}"


def speed_note(design: Design, slowdown: float) -> str:
    """Real crank frequency and what the playback shows, e.g. 38 Hz shown 100x slower."""
    hz = design.crank_hz
    return (f"Real: **{hz:g} Hz** (one beat in {1e3 / hz:.1f} ms). Shown **{slowdown:g}×** "
            f"slower: {hz / slowdown:.3g} turns/s, one beat in {slowdown / hz:.2f} s.")
