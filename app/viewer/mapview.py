"""A sweep map as a picture you can point at: colours, hover read-outs, click to pick a cell.

The figure (`map_html`, one HTML element) is a palette PNG of the cells (one pixel per cell,
drawn enlarged without smoothing; encoded by Pillow, coloured with viridis from `cmap`), its
axis ticks, a colour bar and the rejection reasons present. Every cell's design and values
ride along as JSON in a `<script type="application/json">` (data, never run), formatted here
exactly as the panel prints them. viser's HTML element does not run `<script>`, but it does
run inline event handlers: a small one (`MAP_SCRIPT`, in `app.viewer.mapscript`) shows the
cell under the pointer and, on a click, writes the cell into the map's hidden "map pick" text
input the way typing would, so the browser sends it to the server like any widget change
(`parse_pick` reads it back).

The ring on the current design and the note under the map are a second, small element
(`marker_html`): following the design never resends the map. It also holds the one style
rule that hides the pick input.

Pure functions of a `SweepMap`, so tests compare pixels and read-outs with `sweep` itself.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
from collections.abc import Callable

import numpy as np
from cmap import Colormap
from PIL import Image

from ..forces.sweep import FORCE_QUANTITIES
from ..kinematics import Design
from ..kinematics.sweep import SweepMap
from .mapscript import MAP_SCRIPT, hide_pick_css

#: quantity (a `SweepMap` field) -> (what it is, unit, number format); the force ones need a
#: `ForceMap`. Hover read-outs list those the map has, in this order; the colour-by dropdown
#: offers each.
QUANTITIES = {
    "flap_pp_deg": ("flap peak-to-peak", "°", "{:.1f}"),
    "wing_tip_speed_max_m_s": ("max wing-tip speed", " m/s", "{:.2f}"),
    **FORCE_QUANTITIES,
}
#: Accepted cells: viridis (perceptually even, readable in grey and by most colour-blind
#: readers), low -> high, in this many levels (the rest of the 256-colour palette is reasons).
VALUE_LEVELS = 240
VALUE_COLORS = np.round(255 * Colormap("viridis").lut(VALUE_LEVELS)[:, :3]).astype(np.uint8)
#: Rejected cells, by reason: greys and muted tints that viridis never uses.
REASON_COLORS = {
    "invalid-parameter": (236, 236, 236), "not-assemblable": (165, 165, 165),
    "output-rotates": (205, 160, 110), "no-flapping": (185, 200, 222),
    "jams": (80, 80, 80), "stroke-exceeded": (240, 165, 180),
}
UNKNOWN_REASON = (255, 0, 255)
REASON_INDEX = {r: VALUE_LEVELS + i for i, r in enumerate(REASON_COLORS)}
UNKNOWN_INDEX = VALUE_LEVELS + len(REASON_COLORS)
PALETTE = np.concatenate([VALUE_COLORS, np.array([*REASON_COLORS.values(), UNKNOWN_REASON],
                                                 dtype=np.uint8)])
TICKS = 5
FIGURE_HEIGHT_PX = 250
COLOUR_BAR_STOPS = 9
PICK_PATTERN = re.compile(r"cell (\d+) (\d+) (\d+) \S+")
FIXED_POINT = re.compile(r"\{:\.(\d)f\}")

def map_quantities(m: SweepMap) -> dict[str, tuple[str, str, str]]:
    """The `QUANTITIES` that map `m` holds (a plain `SweepMap` has no forces)."""
    return {q: spec for q, spec in QUANTITIES.items() if hasattr(m, q)}


def value_range(m: SweepMap, quantity: str) -> tuple[float, float] | None:
    """(lowest, highest) accepted value of `quantity`, or None when every cell is rejected."""
    values = getattr(m, quantity)
    finite = values[np.isfinite(values)]
    return (float(finite.min()), float(finite.max())) if finite.size else None


def reason_codes(m: SweepMap) -> tuple[list[str], np.ndarray]:
    """(names, codes): `codes` (ny, nx) uint8 indexes `names`, the reasons on the map in the
    order of `REASON_COLORS` (then any other), with names[0] = '' for accepted cells.

    One vector comparison per known reason: sorting the cells' reason strings (np.unique)
    costs ten times more on a 200 x 200 map.
    """
    codes = np.zeros(m.reason.shape, np.uint8)
    left = m.reason != ""
    names = [""]
    for reason in REASON_COLORS:
        if not left.any():
            break
        hit = left & (m.reason == reason)
        if hit.any():
            names.append(reason)
            codes[hit] = len(names) - 1
            left &= ~hit
    for reason in np.unique(m.reason[left]).tolist():      # a reason without a colour
        names.append(reason)
        codes[m.reason == reason] = len(names) - 1
    return names, codes


def map_indices(m: SweepMap, quantity: str,
                codes: tuple[list[str], np.ndarray] | None = None) -> np.ndarray:
    """Palette index of every cell (ny, nx) uint8, top row = largest y: the value's level
    where accepted, the reason's entry where rejected. `codes`: `reason_codes(m)`, if made."""
    values = getattr(m, quantity)
    lo, hi = value_range(m, quantity) or (0.0, 1.0)
    t = (values - lo) / (hi - lo) if hi > lo else np.full(values.shape, 0.5)
    idx = np.round(np.clip(np.nan_to_num(t), 0.0, 1.0) * (VALUE_LEVELS - 1)).astype(np.uint8)
    names, codes = codes or reason_codes(m)
    entry = np.array([0] + [REASON_INDEX.get(r, UNKNOWN_INDEX) for r in names[1:]], np.uint8)
    rejected = codes > 0
    idx[rejected] = entry[codes[rejected]]
    return idx[::-1]


def map_rgb(m: SweepMap, quantity: str) -> np.ndarray:
    """Cell colours (ny, nx, 3) uint8, top row = largest y (what the PNG shows)."""
    return PALETTE[map_indices(m, quantity)]


def png_bytes(indices: np.ndarray) -> bytes:
    """An (H, W) uint8 image of `PALETTE` indices as an 8-bit palette PNG (Pillow).

    A palette PNG is a third of an RGB one before compression; Pillow writes it faster and
    smaller than a hand-written RGB encoder did, so Pillow it is (the sizes and times:
    docs/benchmarks.md, bench_viewer.py).
    """
    if indices.ndim != 2 or indices.dtype != np.uint8:
        raise ValueError(f"expected an (H, W) uint8 index image, got {indices.shape} "
                         f"{indices.dtype}")
    image = Image.fromarray(np.ascontiguousarray(indices), mode="P")
    image.putpalette(PALETTE.tobytes())
    out = io.BytesIO()
    image.save(out, format="PNG")
    return out.getvalue()


def png_uri(m: SweepMap, quantity: str,
            codes: tuple[list[str], np.ndarray] | None = None) -> str:
    """The map's cells as a PNG data URI."""
    return "data:image/png;base64," + base64.b64encode(
        png_bytes(map_indices(m, quantity, codes))).decode()


def cell_fraction(values: np.ndarray, value: float) -> float | None:
    """Where `value` sits across a map axis (0 = left/bottom edge, 1 = right/top), at cell
    centres; None outside the swept range."""
    lo, hi = float(values.min()), float(values.max())
    if not lo - 1e-12 <= value <= hi + 1e-12:
        return None
    n = values.size
    f = 0.5 if hi == lo else (value - values[0]) / (values[-1] - values[0])
    return (0.5 + f * (n - 1)) / n


def fixed_point(values: np.ndarray, decimals: int) -> tuple[np.ndarray, list[int]] | None:
    """What f"{v:.{decimals}f}" prints, as integers, or None if one does not fit an int32.

    Returns (the digits without the point, 43.2 -> 432 for one decimal, little-endian int16
    (N,) if they all fit, else int32; the cells where it prints a negative zero). Vectorised:
    numpy rounds the scaled values, and the few products within a few ulps of a half are
    rounded by Python itself (it rounds the exact binary value, half to even), so every
    entry is exact.
    """
    values = np.asarray(values, dtype=float)
    y = values * 10.0 ** decimals
    if not np.all(np.abs(y) < 2.0 ** 31 - 1):
        return None
    k = np.rint(y).astype(np.int64)
    near_half = np.abs(np.abs(y - np.floor(y)) - 0.5) <= 8 * np.spacing(np.abs(y))
    for i in np.flatnonzero(near_half).tolist():
        k[i] = int(f"{values[i]:.{decimals}f}".replace(".", ""))
    zeros = [i for i in np.flatnonzero(np.signbit(values) & (k == 0)).tolist()
             if f"{values[i]:.{decimals}f}".startswith("-")]
    small = np.all(np.abs(k) <= np.iinfo(np.int16).max)
    return k.astype("<i2" if small else "<i4"), zeros


def hover_data(m: SweepMap, label_of: Callable[[str], str], grid: int, pick: str,
               codes: tuple[list[str], np.ndarray] | None = None) -> dict:
    """What the map's handler needs to read out and pick any cell.

    Cells run row by row from the top row (largest y), as in the image. `q` holds, per
    quantity, [name, unit, values]: for a fixed-point format ("{:.Nf}") values is {"d": N,
    "w": 2 or 4 bytes, "b": base64 of the `fixed_point` integers, "z": negative zeros} (the
    handler puts the point back), else {"s": the cells formatted here, joined by ';'};
    rejected cells' entries are never read. `r` has one character per cell: chr(48 + i) for
    reason `rn[i]` (`rn[0]` = '' = accepted).

    Args:
        codes: `reason_codes(m)`, if already made.
    """
    names, cell_codes = codes or reason_codes(m)
    cell_codes = cell_codes[::-1].ravel()
    cells = []
    for quantity, (name, unit, fmt) in map_quantities(m).items():
        values = np.where(cell_codes == 0, getattr(m, quantity)[::-1].ravel(), 0.0)
        fixed = FIXED_POINT.fullmatch(fmt)
        digits = fixed and fixed_point(values, int(fixed.group(1)))
        if digits:
            text = {"d": int(fixed.group(1)), "w": digits[0].itemsize,
                    "b": base64.b64encode(digits[0].tobytes()).decode(), "z": digits[1]}
        else:
            text = {"s": ";".join(fmt.format(v) for v in values.tolist())}
        cells.append([name, unit, text])
    return {
        "grid": grid, "pick": pick, "nx": int(m.x_values.size), "ny": int(m.y_values.size),
        "xl": label_of(m.x_param), "yl": label_of(m.y_param),
        "x": [f"{v:.4g}" for v in m.x_values], "y": [f"{v:.4g}" for v in m.y_values],
        "q": cells, "rn": names,
        "r": (cell_codes + 48).astype(np.uint8).tobytes().decode("ascii"),
    }


def map_html(m: SweepMap, quantity: str, label_of: Callable[[str], str], grid: int,
             pick: str, uri: str | None = None) -> str:
    """The whole figure (HTML): axes with ticks, the map with its read-out and pick handler,
    the legends. The ring's place comes from `marker_html`.

    Args:
        label_of: `label_of(parameter)` gives an axis title, e.g. 'crank radius (mm)'.
        grid: the number of this map's grid (a pick names it, see `parse_pick`).
        pick: the element id (uuid) of the pick text input.
        uri: `png_uri(m, quantity)`, if already made.
    """
    codes = reason_codes(m)
    uri = uri or png_uri(m, quantity, codes)
    data = json.dumps(hover_data(m, label_of, grid, pick, codes), separators=(",", ":"))
    data = data.replace("</", "<\\/")          # never ends its <script> early
    handler = html.escape(MAP_SCRIPT, quote=True)
    return (
        '<div class="flaplab-map-figure" style="font-size:0.78em;padding:0 0.5em">'
        '<div style="display:flex">'
        f'<div style="writing-mode:vertical-rl;transform:rotate(180deg);text-align:center;'
        f'padding-left:2px">{html.escape(label_of(m.y_param))}</div>'
        f'<div style="position:relative;width:40px">{_y_ticks(m.y_values)}</div>'
        f'<div class="flaplab-map-area" style="position:relative;flex:1;cursor:crosshair" '
        f'onmousemove="{handler}" onmouseleave="{handler}" onclick="{handler}">'
        f'<img class="flaplab-map" alt="sweep map" src="{uri}" style="display:block;width:100%;'
        f'height:{FIGURE_HEIGHT_PX}px;image-rendering:pixelated;outline:1px solid #888">'
        '<div class="flaplab-map-marker" style="position:absolute;display:none;width:12px;'
        'height:12px;transform:translate(-50%,-50%);border:2px solid #fff;border-radius:50%;'
        'box-shadow:0 0 0 1.5px #000;pointer-events:none"></div>'
        '<div class="flaplab-map-tip" style="position:absolute;display:none;z-index:5;'
        'white-space:pre;pointer-events:none;background:rgba(255,255,255,0.95);color:#111;'
        'border:1px solid #888;border-radius:3px;padding:2px 5px;line-height:1.35"></div>'
        f'<script type="application/json" class="flaplab-map-data">{data}</script>'
        "</div></div>"
        f'<div style="position:relative;height:1.3em;margin-left:58px">'
        f"{_x_ticks(m.x_values)}</div>"
        f'<div style="text-align:center;margin-left:58px">{html.escape(label_of(m.x_param))}'
        "</div>"
        f"{_colour_bar(m, quantity)}{_reasons(m, codes)}</div>")


def marker_html(m: SweepMap | None, current: Design, label_of: Callable[[str], str],
                pick: str, live: bool) -> str:
    """The ring on `current` (a style rule placing the figure's marker) and the note on
    where the current design is; before any map, only the rule hiding the pick input."""
    rules = [hide_pick_css(pick)]
    if m is None:
        return f"<style>{''.join(rules)}</style>"
    fx = cell_fraction(m.x_values, float(getattr(current, m.x_param)))
    fy = cell_fraction(m.y_values, float(getattr(current, m.y_param)))
    inside = fx is not None and fy is not None
    if inside:
        rules.append(f".flaplab-map-marker{{display:block !important;left:{100 * fx:.2f}%;"
                     f"top:{100 * (1 - fy):.2f}%}}")
    note = _marker_note(m, current, inside, label_of, live)
    return (f"<style>{''.join(rules)}</style>"
            f'<div style="font-size:0.78em;padding:0 0.5em">{html.escape(note)}</div>')


def parse_pick(text: str) -> tuple[int, int, int] | None:
    """(grid, ix, iy) of a pick written by the map's handler, or None if it is not one."""
    found = PICK_PATTERN.fullmatch(text.strip())
    return None if found is None else tuple(int(g) for g in found.groups())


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


def _marker_note(m: SweepMap, current: Design, inside: bool,
                 label_of: Callable[[str], str], live: bool) -> str:
    others = [n for n, v in current.as_dict().items()
              if n not in (m.x_param, m.y_param) and v != m.base.as_dict()[n]]
    where = ", ".join(f"{label_of(n)} {_fmt(getattr(current, n))}"
                      for n in (m.x_param, m.y_param))
    text = (f"Ring: the current design ({where}). Point at a cell to read it; click it to "
            "make it the design." if inside
            else f"The current design ({where}) is outside this map.")
    if others:
        then = "recomputing (Live)." if live else "compute it again, or tick Live."
        text += f" The design has changed since this map was computed ({', '.join(others)}): "
        text += then
    return text


def _colour_bar(m: SweepMap, quantity: str) -> str:
    name, unit, fmt = QUANTITIES[quantity]
    span = value_range(m, quantity)
    if span is None:
        return f"<div>{html.escape(name)}: every design of this map is rejected.</div>"
    lo, hi = span
    picks = np.round(np.linspace(0, VALUE_LEVELS - 1, COLOUR_BAR_STOPS)).astype(int)
    stops = ", ".join(f"rgb({r},{g},{b})" for r, g, b in VALUE_COLORS[picks].tolist())
    return (f'<div style="margin-top:0.4em">{html.escape(name)} of accepted designs</div>'
            f'<div style="height:10px;border-radius:3px;background:linear-gradient(to right, '
            f'{stops})"></div><div style="display:flex;justify-content:space-between">'
            f"<span>{fmt.format(lo)}{unit}</span><span>{fmt.format((lo + hi) / 2)}</span>"
            f"<span>{fmt.format(hi)}{unit}</span></div>")


def _reasons(m: SweepMap, codes: tuple[list[str], np.ndarray]) -> str:
    names, codes = codes
    counts = np.bincount(codes.ravel(), minlength=len(names))[1:]
    reasons = names[1:]
    if not reasons:
        return "<div>Every design of this map is accepted.</div>"
    items = "".join(
        f'<span style="white-space:nowrap;margin-right:0.8em"><span style="display:inline-block;'
        f'width:0.9em;height:0.9em;vertical-align:-0.1em;outline:1px solid #888;background:'
        f'rgb{REASON_COLORS.get(str(r), UNKNOWN_REASON)}"></span> {html.escape(str(r))} '
        f"{100 * c / m.reason.size:.0f} %</span>" for r, c in zip(reasons, counts))
    return f'<div style="margin-top:0.3em">Rejected: {items}</div>'
