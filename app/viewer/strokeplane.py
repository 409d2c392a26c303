"""The tip paths in the stroke plane: a 2-D figure (SVG) where a thin leaf or figure-of-eight
can be seen, beside the 3-D trail where it cannot.

The frame only turns about c3 and slides along it, so a tip at distance R from c3 moves on a
cylinder about c3. Unrolled (docs/model.md section 7): u = R (psi - psi_mid) across the stroke
and w = the c3 slide along it, both in mm. The figure draws (u, w) of the wing and lever tips
twice: with equal axes (the true shape, mm for mm), then with w magnified by a stated round
factor so a trail a fraction of a millimetre wide fills the height. A pinned reference is
drawn dashed grey in both.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import Cycle

WIDTH_PX = 372
MARGIN_PX = (34, 10, 26, 16)        # left, right, bottom, top
MAGNIFIED_HEIGHT_PX = 150
MAX_EQUAL_HEIGHT_PX = 220           # a trail mostly along c3 (Table 1) is scaled to fit
MIN_EQUAL_HEIGHT_PX = 18
MIN_SPAN_MM = 1e-3
FLAT_MM = 1e-6                      # strokes closer than this lie on one another
TIPS = {"wing": ("wing_span_mm", "#2e70de", 2.0), "lever": ("lever_length_mm", "#ec8a24", 1.4)}
REFERENCE_COLOR = "#8a8a96"
NICE = (1, 2, 5)
FIGURE_POINTS = 180                 # points per path drawn (a drawing: sub-pixel)


@dataclass(frozen=True)
class TipPath:
    """One tip's unrolled path: u, w (N,) mm."""

    tip: str
    u: np.ndarray
    w: np.ndarray


def unrolled(cycle: Cycle) -> dict[str, TipPath]:
    """tip -> its path (u, w) in mm: u = R (psi - psi_mid), w = the c3 slide."""
    psi = np.unwrap(np.radians(cycle.flap_deg))
    mid = 0.5 * (psi.max() + psi.min())
    w = np.asarray(cycle.slides_mm[:, 2], float)
    return {tip: TipPath(tip, float(getattr(cycle.design, radius)) * (psi - mid), w)
            for tip, (radius, _, _) in TIPS.items()}


def magnification(w_span_mm: float, px_per_mm: float, height_px: float) -> float:
    """The largest round factor (1, 2, 5, 10, 20, ...) by which a w span of `w_span_mm`, drawn
    at `px_per_mm`, still fits in `height_px` (1 when it already fills it)."""
    if w_span_mm <= FLAT_MM:
        return 1.0
    wanted = height_px / (w_span_mm * px_per_mm)
    if wanted <= 1.0:
        return 1.0
    exponent = math.floor(math.log10(wanted))
    steps = [n * 10.0 ** exponent for n in NICE] + [10.0 ** (exponent + 1)]
    return max(s for s in steps if s <= wanted)


def stroke_plane_html(cycle: Cycle, reference: Cycle | None = None) -> str:
    """The figure (HTML with two SVG panels) of `cycle`'s tip paths, with `reference` dashed
    (the last figure is kept: the same cycle and reference give it again at once)."""
    global _last
    last = _last
    if last[0] is cycle and last[1] is reference:
        return last[2]
    text = _figure(cycle, reference)
    _last = (cycle, reference, text)
    return text


#: (cycle, reference, figure) of the last figure drawn (one tuple: read and written whole).
_last: tuple = (None, None, "")


def _figure(cycle: Cycle, reference: Cycle | None) -> str:
    paths = unrolled(cycle)
    ref = unrolled(reference) if reference is not None else {}
    every = [*paths.values(), *ref.values()]
    u_lo, u_hi = _span([p.u for p in every])
    w_lo, w_hi = _span([p.w for p in every])
    w_spread = max(float(np.ptp(p.w)) for p in every)
    inner_w = WIDTH_PX - MARGIN_PX[0] - MARGIN_PX[1]
    scale = min(inner_w / (u_hi - u_lo), MAX_EQUAL_HEIGHT_PX / (w_hi - w_lo))
    u_mid, u_half = 0.5 * (u_lo + u_hi), 0.5 * inner_w / scale     # u fills the width
    u_lo, u_hi = u_mid - u_half, u_mid + u_half
    k = magnification(w_hi - w_lo, scale, MAGNIFIED_HEIGHT_PX) if w_spread > FLAT_MM else 1.0
    wing = paths["wing"]
    flat = " The strokes lie on one another (w does not change): a plain arc." \
        if w_spread <= FLAT_MM else ""
    caption = (f"Tip paths in the stroke plane, unrolled about c3: u across the stroke, w along "
               f"c3 (mm). Wing tip {np.ptp(wing.u):.2f} mm × {np.ptp(wing.w):.3f} mm "
               f"({cycle.summary.trail_shape}); dot: crank angle 0.{flat}")
    panels = [_panel("equal axes (true shape)", paths, ref, (u_lo, u_hi), (w_lo, w_hi),
                     scale, scale)]
    if k > 1.0:
        panels.append(_panel(f"w magnified ×{k:g}", paths, ref, (u_lo, u_hi), (w_lo, w_hi),
                             scale, scale * k))
    legend = " · ".join(f'<span style="color:{color}">━ {tip} tip</span>'
                        for tip, (_, color, _) in TIPS.items())
    if ref:
        legend += f' · <span style="color:{REFERENCE_COLOR}">┅ reference</span>'
    return ('<div class="flaplab-stroke-plane" style="font-size:0.78em;padding:0 0.5em">'
            f"<div>{html.escape(caption)}</div>{''.join(panels)}<div>{legend}</div></div>")


def _span(arrays: list[np.ndarray]) -> tuple[float, float]:
    lo = min(float(a.min()) for a in arrays)
    hi = max(float(a.max()) for a in arrays)
    if hi - lo < MIN_SPAN_MM:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - MIN_SPAN_MM, mid + MIN_SPAN_MM
    return lo, hi


def _panel(title: str, paths: dict[str, TipPath], ref: dict[str, TipPath],
           u_range: tuple[float, float], w_range: tuple[float, float],
           sx: float, sy: float) -> str:
    """One SVG panel: sx, sy px per mm along u and w."""
    left, right, bottom, top = MARGIN_PX
    height = max(MIN_EQUAL_HEIGHT_PX, (w_range[1] - w_range[0]) * sy)
    total_h = top + height + bottom
    pad = 0.5 * (height - (w_range[1] - w_range[0]) * sy)

    def xy(u: np.ndarray, w: np.ndarray) -> str:
        every = max(1, len(u) // FIGURE_POINTS)       # a drawing: the trail's samples
        x = np.round(left + (u[::every] - u_range[0]) * sx, 2)
        y = np.round(top + pad + (w_range[1] - w[::every]) * sy, 2)
        return " ".join(map("{:g},{:g}".format, x.tolist(), y.tolist()))

    lines = []
    for path in ref.values():
        lines.append(f'<polygon points="{xy(path.u, path.w)}" fill="none" '
                     f'stroke="{REFERENCE_COLOR}" stroke-width="1.2" stroke-dasharray="4 3"/>')
    for tip, path in paths.items():
        _, color, width = TIPS[tip]
        lines.append(f'<polygon points="{xy(path.u, path.w)}" fill="none" stroke="{color}" '
                     f'stroke-width="{width}" stroke-linejoin="round"/>')
        start = xy(path.u[:1], path.w[:1]).split(",")
        lines.append(f'<circle cx="{start[0]}" cy="{start[1]}" r="2.6" fill="{color}"/>')
    ticks = _ticks(u_range, left, sx, top + height + 12, horizontal=True)
    ticks += _ticks(w_range, top + pad, sy, left - 3, horizontal=False)
    return (f'<svg viewBox="0 0 {WIDTH_PX} {total_h:.1f}" width="100%" '
            f'preserveAspectRatio="xMidYMid meet" style="display:block;margin:2px 0">'
            f'<rect x="{left}" y="{top}" width="{WIDTH_PX - left - right}" height="{height:.1f}" '
            f'fill="#fafafa" stroke="#ccc"/>'
            f'<text x="{left + 2}" y="{top - 4}" font-size="10" fill="#555">'
            f"{html.escape(title)}</text>{''.join(ticks)}{''.join(lines)}</svg>")


def _ticks(rng: tuple[float, float], start_px: float, per_mm: float, at_px: float,
           horizontal: bool) -> list[str]:
    """Tick labels (mm) along one axis, about every 60 px."""
    lo, hi = rng
    step = _nice_step(60.0 / per_mm)
    first = math.ceil(lo / step) * step
    out = []
    for k in range(int((hi - first) / step) + 1):
        value = round(first + k * step, 9)
        if horizontal:
            x = start_px + (value - lo) * per_mm
            out.append(f'<text x="{x:.1f}" y="{at_px:.1f}" font-size="9" fill="#666" '
                       f'text-anchor="middle">{value:g}</text>')
        else:
            y = start_px + (hi - value) * per_mm
            out.append(f'<text x="{at_px:.1f}" y="{y + 3:.1f}" font-size="9" fill="#666" '
                       f'text-anchor="end">{value:g}</text>')
    return out


def _nice_step(raw: float) -> float:
    exponent = math.floor(math.log10(raw))
    for n in (1, 2, 5, 10):
        if n * 10.0 ** exponent >= raw:
            return n * 10.0 ** exponent
    return 10.0 ** (exponent + 1)
