"""The sweep-map picture and the compare overlay: pure functions checked against the core."""

from __future__ import annotations

import base64
import io
import json
import re

import numpy as np
import pytest
from map_helpers import shown_values
from PIL import Image

from app.kinematics import PRESETS, solve
from app.kinematics.sweep import sweep
from app.viewer.compare import chart_data, chart_series, differences, overlay
from app.viewer.gui import label
from app.viewer.mapview import (
    PALETTE,
    REASON_COLORS,
    VALUE_COLORS,
    VALUE_LEVELS,
    cell_fraction,
    fixed_point,
    hide_pick_css,
    hover_data,
    map_html,
    map_indices,
    map_rgb,
    marker_html,
    parse_pick,
    png_bytes,
    png_uri,
    value_range,
)
from app.viewer.plots import PLOTS

BASE = PRESETS["paper-prototype"]
PICK = "pick-uuid"


@pytest.fixture(scope="module")
def sweep_map():
    return sweep(BASE, "crank_radius_mm", np.linspace(0.5, 5.0, 19),
                 "rod_length_mm", np.linspace(2.0, 14.0, 13))


def test_png_decodes_to_the_palette_colours_of_its_indices():
    idx = np.random.default_rng(0).integers(0, len(PALETTE), (7, 11), dtype=np.uint8)
    back = np.asarray(Image.open(io.BytesIO(png_bytes(idx))).convert("RGB"))
    assert np.array_equal(back, PALETTE[idx])


def test_png_refuses_other_shapes():
    with pytest.raises(ValueError, match=r"\(H, W\) uint8"):
        png_bytes(np.zeros((4, 4, 3), np.uint8))


def test_the_value_colours_are_viridis():
    """The maintained colormap (`cmap`), not a hand-made ramp: its published end points."""
    assert len(VALUE_COLORS) == VALUE_LEVELS and len(PALETTE) <= 256
    assert tuple(VALUE_COLORS[0]) == (68, 1, 84)
    assert tuple(VALUE_COLORS[-1]) == (253, 231, 37)
    assert not {tuple(c) for c in VALUE_COLORS} & set(REASON_COLORS.values())


def test_map_cells_are_coloured_by_value_and_by_reason(sweep_map):
    rgb = map_rgb(sweep_map, "flap_pp_deg")[::-1]        # back to row 0 = lowest y
    assert rgb.shape == (13, 19, 3)
    lo, hi = value_range(sweep_map, "flap_pp_deg")
    ok = sweep_map.reason == ""
    assert ok.any() and (~ok).any()                      # both kinds are on this map
    level = np.round((sweep_map.flap_pp_deg[ok] - lo) / (hi - lo) * (VALUE_LEVELS - 1))
    assert np.array_equal(rgb[ok], VALUE_COLORS[level.astype(int)])
    for reason in set(sweep_map.reason[~ok]):
        assert (rgb[sweep_map.reason == reason] == REASON_COLORS[reason]).all()


def test_the_png_shows_the_map_cells(sweep_map):
    uri = png_uri(sweep_map, "flap_pp_deg")
    png = base64.b64decode(uri.split(",", 1)[1])
    back = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert np.array_equal(back, map_rgb(sweep_map, "flap_pp_deg"))
    assert np.array_equal(PALETTE[map_indices(sweep_map, "flap_pp_deg")], back)


def test_map_values_are_what_solve_gives(sweep_map):
    iy, ix = np.argwhere(sweep_map.reason == "")[len(np.argwhere(sweep_map.reason == "")) // 2]
    design = BASE.replace(crank_radius_mm=float(sweep_map.x_values[ix]),
                          rod_length_mm=float(sweep_map.y_values[iy]))
    pp = solve(design, sweep_map.samples).summary.flap_pp_deg
    assert sweep_map.flap_pp_deg[iy, ix] == pytest.approx(pp, abs=1e-9)


def test_speed_map_uses_its_own_range(sweep_map):
    lo, hi = value_range(sweep_map, "wing_tip_speed_max_m_s")
    speeds = sweep_map.wing_tip_speed_max_m_s
    assert lo == np.nanmin(speeds) and hi == np.nanmax(speeds)
    rgb = map_rgb(sweep_map, "wing_tip_speed_max_m_s")[::-1]
    iy, ix = np.unravel_index(np.nanargmax(speeds), speeds.shape)
    assert tuple(rgb[iy, ix]) == tuple(VALUE_COLORS[-1])


def test_cell_fraction_is_at_cell_centres():
    values = np.linspace(1.0, 2.0, 5)
    assert cell_fraction(values, 1.0) == pytest.approx(0.1)
    assert cell_fraction(values, 2.0) == pytest.approx(0.9)
    assert cell_fraction(values, 1.5) == pytest.approx(0.5)
    assert cell_fraction(values, 2.5) is None


def test_figure_has_the_image_ticks_legend_handler_and_data(sweep_map):
    page = map_html(sweep_map, "flap_pp_deg", label, 3, PICK)
    assert png_uri(sweep_map, "flap_pp_deg") in page
    assert "crank radius (mm)" in page and "rod length (mm)" in page
    assert ">0.5<" in page and ">5<" in page and ">14<" in page       # axis end ticks
    for reason in set(sweep_map.reason[sweep_map.reason != ""]):
        assert reason in page
    for event in ("onmousemove", "onmouseleave", "onclick"):
        assert f'{event}="' in page
    data = re.search(r'class="flaplab-map-data">(.*?)</script>', page).group(1)
    assert json.loads(data) == hover_data(sweep_map, label, 3, PICK)
    assert "<script>" not in page                      # nothing that would (not) run


def test_hover_data_cannot_end_its_script_early(sweep_map):
    page = map_html(sweep_map, "flap_pp_deg", lambda n: f"{n} </script><b>x", 1, PICK)
    data = page.split('class="flaplab-map-data">', 1)[1]
    assert data.index("</script>") > data.index("<\\/script>")
    assert json.loads(data.split("</script>", 1)[0])["xl"].endswith("</script><b>x")


def test_the_ring_sits_on_the_current_design(sweep_map):
    marker = marker_html(sweep_map, BASE, label, PICK, live=True)
    ring = re.search(r"flaplab-map-marker\{display:block !important;left:([\d.]+)%;"
                     r"top:([\d.]+)%", marker)
    fx = cell_fraction(sweep_map.x_values, BASE.crank_radius_mm)
    fy = cell_fraction(sweep_map.y_values, BASE.rod_length_mm)
    assert float(ring.group(1)) == pytest.approx(100 * fx, abs=0.01)
    assert float(ring.group(2)) == pytest.approx(100 * (1 - fy), abs=0.01)
    assert hide_pick_css(PICK) in marker and "click it to make it the design" in marker


def test_the_note_says_when_the_design_is_off_the_map_or_changed(sweep_map):
    off = marker_html(sweep_map, BASE.replace(rod_length_mm=20.0), label, PICK, live=True)
    assert "flaplab-map-marker{" not in off and "outside this map" in off
    changed = marker_html(sweep_map, BASE.replace(hinge_offset_mm=1.0), label, PICK, False)
    assert "changed since this map was computed (hinge_offset_mm)" in changed
    assert "tick Live" in changed
    live = marker_html(sweep_map, BASE.replace(hinge_offset_mm=1.0), label, PICK, True)
    assert "recomputing (Live)" in live
    assert marker_html(None, BASE, label, PICK, True) == f"<style>{hide_pick_css(PICK)}</style>"


@pytest.mark.parametrize("decimals", [0, 1, 2, 3])
def test_fixed_point_read_outs_print_exactly_as_python(decimals):
    """Vectorised rounding, exact: halves, near-halves, negative zeros, large and tiny."""
    rng = np.random.default_rng(decimals)
    tricky = [0.25, 0.35, 1.05, 2.675, 0.125, -0.04, -0.0, 0.0, -0.5, 0.5, 1.5, 2.5, 1e6 + 0.05,
              -3.14159, 179.95, 43.25, np.nextafter(43.25, 0), np.nextafter(43.25, 99)]
    halves = (np.arange(-2000, 2000) + 0.5) / 10.0 ** decimals
    values = np.concatenate([tricky, halves, np.nextafter(halves, 0), np.nextafter(halves, 9),
                             rng.normal(0, 50, 5000), rng.uniform(0, 1e-3, 500)])
    digits, zeros = fixed_point(values, decimals)
    shown = shown_values({"d": decimals, "w": digits.itemsize, "z": zeros,
                          "b": base64.b64encode(digits.tobytes()).decode()})
    assert shown == [f"{v:.{decimals}f}" for v in values.tolist()]
    assert digits.itemsize == 4                               # 1e6 does not fit an int16
    small, _ = fixed_point(np.array([179.95, -0.04, 12.5]), decimals)
    assert small.itemsize == (2 if decimals < 3 else 4)      # 179950 does not either
    assert fixed_point(np.array([3e9]), decimals) is None     # beyond int32: strings


@pytest.mark.parametrize("text, want", [
    ("cell 3 4 5 1700000000000", (3, 4, 5)), (" cell 1 0 0 x ", (1, 0, 0)),
    ("cell 3 4 5", None), ("cell -1 4 5 1", None), ("cell 3 4 5 1 2", None), ("", None),
])
def test_parse_pick(text, want):
    assert parse_pick(text) == want


def test_overlay_on_the_same_grid_appends_the_reference():
    cur, ref = solve(BASE), solve(BASE.replace(crank_radius_mm=2.0))
    spec = PLOTS["slides"]
    data = chart_data(spec, cur, ref)
    assert len(data) == len(spec.series) + 3 == len(chart_series(spec, True))
    for got, want in zip(data, spec.data(cur)):
        assert np.array_equal(got, want)
    for got, col in zip(data[len(spec.series):], spec.compare):
        assert np.array_equal(got, spec.data(ref)[col])
    assert chart_series(spec, True)[-1]["label"] == "ref c3"


def test_overlay_at_another_frequency_repeats_each_curve_with_its_period():
    x = np.arange(8) * 0.5                      # period 4
    rx = np.arange(8) * 1.0                     # period 8
    y, ry = np.sin(2 * np.pi * x / 4), np.cos(2 * np.pi * rx / 8)
    grid, cy, cry = overlay((x, y), (rx, ry), (1,))
    assert grid[0] == 0 and grid[-1] < 8 and grid.size == 8
    assert np.allclose(cy, np.interp(grid % 4, np.r_[x, 4], np.r_[y, y[0]]))
    assert np.allclose(cry, np.interp(grid, rx, ry))


def test_differences_are_those_of_two_solves():
    cur, ref = solve(BASE.replace(crank_radius_mm=2.0)), solve(BASE)
    d = differences(cur, ref)
    assert d["flap peak-to-peak"] == pytest.approx(cur.summary.flap_pp_deg
                                                   - ref.summary.flap_pp_deg)
    assert d["max wing-tip speed"] == pytest.approx(cur.summary.wing_tip_speed_max_m_s
                                                    - ref.summary.wing_tip_speed_max_m_s)
    assert d["c2 slide stroke"] == pytest.approx(cur.summary.slide_stroke_mm[1]
                                                 - ref.summary.slide_stroke_mm[1])
    assert d["flap peak-to-peak"] > 5.0
