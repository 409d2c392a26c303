"""The speed colour scale of the tip trails: one ramp and one legend for the viewer and the
offline HTML page, so both colour a trail the same way."""

from __future__ import annotations

import numpy as np

#: Speed colour scale for the trails, slow -> fast, RGB 0-255 (legend and trails share it).
SPEED_ANCHORS = np.array([
    [40, 70, 200], [0, 165, 190], [110, 190, 60], [240, 160, 20], [214, 30, 40]], float)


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


def trail_top_m_s(cycle) -> float:
    """Top of the speed scale of a cycle's trails: its fastest tip (m/s)."""
    s = cycle.summary
    return max(s.wing_tip_speed_max_m_s, s.lever_tip_speed_max_m_s, 1e-9)
