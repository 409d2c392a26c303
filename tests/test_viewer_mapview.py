"""The sweep-map picture and the compare overlay: pure functions checked against the core."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from PIL import Image

from app.kinematics import PRESETS, solve
from app.kinematics.sweep import sweep
from app.viewer.compare import chart_data, chart_series, differences, overlay
from app.viewer.gui import label
from app.viewer.mapview import (
    REASON_COLORS,
    VALUE_ANCHORS,
    cell_fraction,
    map_html,
    map_rgb,
    png_bytes,
    png_uri,
    value_range,
)
from app.viewer.plots import PLOTS
from app.viewer.text import ramp

BASE = PRESETS["paper-prototype"]


@pytest.fixture(scope="module")
def sweep_map():
    return sweep(BASE, "crank_radius_mm", np.linspace(0.5, 5.0, 19),
                 "rod_length_mm", np.linspace(2.0, 14.0, 13))


def test_png_decodes_to_the_same_pixels():
    rgb = np.random.default_rng(0).integers(0, 256, (7, 11, 3), dtype=np.uint8)
    back = np.asarray(Image.open(io.BytesIO(png_bytes(rgb))).convert("RGB"))
    assert np.array_equal(back, rgb)


def test_png_refuses_other_shapes():
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        png_bytes(np.zeros((4, 4), np.uint8))


def test_map_cells_are_coloured_by_value_and_by_reason(sweep_map):
    rgb = map_rgb(sweep_map, "flap_pp_deg")[::-1]        # back to row 0 = lowest y
    assert rgb.shape == (13, 19, 3)
    lo, hi = value_range(sweep_map, "flap_pp_deg")
    ok = sweep_map.reason == ""
    assert ok.any() and (~ok).any()                      # both kinds are on this map
    want = ramp((sweep_map.flap_pp_deg[ok] - lo) / (hi - lo), VALUE_ANCHORS)
    assert np.array_equal(rgb[ok], want)
    for reason in set(sweep_map.reason[~ok]):
        assert (rgb[sweep_map.reason == reason] == REASON_COLORS[reason]).all()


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
    assert tuple(rgb[iy, ix]) == tuple(VALUE_ANCHORS[-1].astype(np.uint8))


def test_cell_fraction_is_at_cell_centres():
    values = np.linspace(1.0, 2.0, 5)
    assert cell_fraction(values, 1.0) == pytest.approx(0.1)
    assert cell_fraction(values, 2.0) == pytest.approx(0.9)
    assert cell_fraction(values, 1.5) == pytest.approx(0.5)
    assert cell_fraction(values, 2.5) is None


def test_figure_has_the_image_ticks_legend_and_the_ring(sweep_map):
    page = map_html(sweep_map, "flap_pp_deg", BASE, label)
    assert png_uri(sweep_map, "flap_pp_deg") in page
    assert "crank radius (mm)" in page and "rod length (mm)" in page
    assert ">0.5<" in page and ">5<" in page and ">14<" in page       # axis end ticks
    ring = re.search(r'flaplab-map-marker.*?left:([\d.]+)%;top:([\d.]+)%', page)
    fx = cell_fraction(sweep_map.x_values, BASE.crank_radius_mm)
    fy = cell_fraction(sweep_map.y_values, BASE.rod_length_mm)
    assert float(ring.group(1)) == pytest.approx(100 * fx, abs=0.01)
    assert float(ring.group(2)) == pytest.approx(100 * (1 - fy), abs=0.01)
    for reason in set(sweep_map.reason[sweep_map.reason != ""]):
        assert reason in page


def test_figure_says_when_the_design_is_off_the_map_or_changed(sweep_map):
    off = map_html(sweep_map, "flap_pp_deg", BASE.replace(rod_length_mm=20.0), label)
    assert "flaplab-map-marker" not in off and "outside this map" in off
    changed = map_html(sweep_map, "flap_pp_deg", BASE.replace(hinge_offset_mm=1.0), label)
    assert "changed since this map was computed (hinge_offset_mm)" in changed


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
