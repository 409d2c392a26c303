"""A sweep map as a picture: cells coloured with numpy, shown as one HTML figure.

The figure is a PNG of the cells (one pixel per cell, drawn enlarged without smoothing) with
its axis ticks, a colour bar of the shown quantity, the rejection reasons present and a ring
on the current design, all positioned in HTML so the text stays sharp. Pure functions of a
`SweepMap`, so tests compare the pixels with `sweep` itself.
"""

from __future__ import annotations

import base64
import html
import struct
import zlib
from collections.abc import Callable

import numpy as np

from ..forces.sweep import FORCE_QUANTITIES
from ..kinematics import Design
from ..kinematics.sweep import SweepMap
from .text import ramp

#: quantity -> (what it is, unit, number format); the force ones need a `ForceMap`.
QUANTITIES = {
    "flap_pp_deg": ("flap peak-to-peak", "°", "{:.1f}"),
    "wing_tip_speed_max_m_s": ("max wing-tip speed", " m/s", "{:.2f}"),
    **FORCE_QUANTITIES,
}
#: Accepted cells: a perceptually even ramp (viridis anchors), low -> high.
VALUE_ANCHORS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98],
                          [253, 231, 37]], float)
#: Rejected cells, by reason: greys and muted tints that the value ramp never uses.
REASON_COLORS = {
    "invalid-parameter": (236, 236, 236), "not-assemblable": (165, 165, 165),
    "output-rotates": (205, 160, 110), "no-flapping": (185, 200, 222),
    "jams": (80, 80, 80), "stroke-exceeded": (240, 165, 180),
}
UNKNOWN_REASON = (255, 0, 255)
TICKS = 5
FIGURE_HEIGHT_PX = 250


def value_range(m: SweepMap, quantity: str) -> tuple[float, float] | None:
    """(lowest, highest) accepted value of `quantity`, or None when every cell is rejected."""
    values = getattr(m, quantity)
    finite = values[np.isfinite(values)]
    return (float(finite.min()), float(finite.max())) if finite.size else None


def map_rgb(m: SweepMap, quantity: str) -> np.ndarray:
    """Cell colours (ny, nx, 3) uint8, top row = largest y: the value ramp where accepted,
    the reason's colour where rejected."""
    values = getattr(m, quantity)
    lo, hi = value_range(m, quantity) or (0.0, 1.0)
    t = (values - lo) / (hi - lo) if hi > lo else np.full(values.shape, 0.5)
    rgb = ramp(np.nan_to_num(t), VALUE_ANCHORS)
    for reason in np.unique(m.reason[m.reason != ""]):
        rgb[m.reason == reason] = REASON_COLORS.get(str(reason), UNKNOWN_REASON)
    return rgb[::-1]


def png_bytes(rgb: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image as PNG (8-bit RGB, no filter)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, 3 * w)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6)) + chunk(b"IEND", b""))


def cell_fraction(values: np.ndarray, value: float) -> float | None:
    """Where `value` sits across a map axis (0 = left/bottom edge, 1 = right/top), at cell
    centres; None outside the swept range."""
    lo, hi = float(values.min()), float(values.max())
    if not lo - 1e-12 <= value <= hi + 1e-12:
        return None
    n = values.size
    f = 0.5 if hi == lo else (value - values[0]) / (values[-1] - values[0])
    return (0.5 + f * (n - 1)) / n


def png_uri(m: SweepMap, quantity: str) -> str:
    """The map's cells as a PNG data URI."""
    return "data:image/png;base64," + base64.b64encode(png_bytes(map_rgb(m, quantity))).decode()


def map_html(m: SweepMap, quantity: str, current: Design, label_of: Callable[[str], str],
             uri: str | None = None) -> str:
    """The whole figure (HTML): axes with ticks, the map, a ring on `current`, the legends.

    Args:
        label_of: `label_of(parameter)` gives an axis title, e.g. 'crank radius (mm)'.
        uri: `png_uri(m, quantity)`, if already made (it is the costly part).
    """
    uri = uri or png_uri(m, quantity)
    marker = _marker(m, current)
    return (
        '<div class="flaplab-map-figure" style="font-size:0.78em;padding:0 0.5em">'
        '<div style="display:flex">'
        f'<div style="writing-mode:vertical-rl;transform:rotate(180deg);text-align:center;'
        f'padding-left:2px">{html.escape(label_of(m.y_param))}</div>'
        f'<div style="position:relative;width:40px">{_y_ticks(m.y_values)}</div>'
        '<div style="position:relative;flex:1">'
        f'<img class="flaplab-map" alt="sweep map" src="{uri}" style="display:block;width:100%;'
        f'height:{FIGURE_HEIGHT_PX}px;image-rendering:pixelated;outline:1px solid #888">'
        f"{marker}</div></div>"
        f'<div style="position:relative;height:1.3em;margin-left:58px">'
        f"{_x_ticks(m.x_values)}</div>"
        f'<div style="text-align:center;margin-left:58px">{html.escape(label_of(m.x_param))}'
        "</div>"
        f"{_colour_bar(m, quantity)}{_reasons(m)}{_marker_note(m, current, marker, label_of)}"
        "</div>")


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def _ticks(values: np.ndarray) -> list[tuple[float, str]]:
    """(position 0..1 from left/bottom, text) of up to TICKS cell centres."""
    idx = np.unique(np.round(np.linspace(0, values.size - 1, min(TICKS, values.size))))
    return [((i + 0.5) / values.size, _fmt(values[int(i)])) for i in idx]


def _x_ticks(values: np.ndarray) -> str:
    return "".join(f'<span style="position:absolute;left:{100 * p:.2f}%;'
                   f'transform:translateX(-50%)">{t}</span>' for p, t in _ticks(values))


def _y_ticks(values: np.ndarray) -> str:
    return "".join(f'<span style="position:absolute;right:4px;top:{100 * (1 - p):.2f}%;'
                   f'transform:translateY(-50%)">{t}</span>' for p, t in _ticks(values))


def _marker(m: SweepMap, current: Design) -> str:
    fx = cell_fraction(m.x_values, float(getattr(current, m.x_param)))
    fy = cell_fraction(m.y_values, float(getattr(current, m.y_param)))
    if fx is None or fy is None:
        return ""
    return (f'<div class="flaplab-map-marker" title="current design" style="position:absolute;'
            f'left:{100 * fx:.2f}%;top:{100 * (1 - fy):.2f}%;width:10px;height:10px;'
            'margin:-7px 0 0 -7px;border:2px solid #fff;border-radius:50%;'
            'box-shadow:0 0 0 1.5px #000"></div>')


def _marker_note(m: SweepMap, current: Design, marker: str,
                 label_of: Callable[[str], str]) -> str:
    others = [n for n, v in current.as_dict().items()
              if n not in (m.x_param, m.y_param) and v != m.base.as_dict()[n]]
    where = ", ".join(f"{label_of(n)} {_fmt(getattr(current, n))}"
                      for n in (m.x_param, m.y_param))
    text = (f"Ring: the current design ({where})." if marker
            else f"The current design ({where}) is outside this map.")
    if others:
        text += (" The design has changed since this map was computed "
                 f"({', '.join(others)}): compute it again.")
    return f'<div style="margin-top:0.3em">{html.escape(text)}</div>'


def _colour_bar(m: SweepMap, quantity: str) -> str:
    name, unit, fmt = QUANTITIES[quantity]
    span = value_range(m, quantity)
    if span is None:
        return f"<div>{html.escape(name)}: every design of this map is rejected.</div>"
    lo, hi = span
    stops = ", ".join(f"rgb({r:.0f},{g:.0f},{b:.0f})" for r, g, b in VALUE_ANCHORS)
    return (f'<div style="margin-top:0.4em">{html.escape(name)} of accepted designs</div>'
            f'<div style="height:10px;border-radius:3px;background:linear-gradient(to right, '
            f'{stops})"></div><div style="display:flex;justify-content:space-between">'
            f"<span>{fmt.format(lo)}{unit}</span><span>{fmt.format((lo + hi) / 2)}</span>"
            f"<span>{fmt.format(hi)}{unit}</span></div>")


def _reasons(m: SweepMap) -> str:
    reasons, counts = np.unique(m.reason[m.reason != ""], return_counts=True)
    if reasons.size == 0:
        return "<div>Every design of this map is accepted.</div>"
    items = "".join(
        f'<span style="white-space:nowrap;margin-right:0.8em"><span style="display:inline-block;'
        f'width:0.9em;height:0.9em;vertical-align:-0.1em;outline:1px solid #888;background:'
        f'rgb{REASON_COLORS.get(str(r), UNKNOWN_REASON)}"></span> {html.escape(str(r))} '
        f"{100 * c / m.reason.size:.0f} %</span>" for r, c in zip(reasons, counts))
    return f'<div style="margin-top:0.3em">Rejected: {items}</div>'
