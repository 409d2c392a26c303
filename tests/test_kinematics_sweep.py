"""Sweep maps: every cell is what `solve` gives for that design, rejections included."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from app.kinematics import PRESETS, REASONS, DesignError, solve
from app.kinematics import sweep as sweep_module
from app.kinematics.design import batch_of, numeric_names, parameter_range
from app.kinematics.reasons import reason_of
from app.kinematics.solver import crank_angles, evaluate
from app.kinematics.sweep import MAX_CELLS, axis_values, sweep

PROTOTYPE = PRESETS["paper-prototype"]


def _assert_cells_match_solve(m, cells):
    for i, j in cells:
        design = m.base.replace(**{m.x_param: float(m.x_values[j]),
                                   m.y_param: float(m.y_values[i])}) \
            if _constructible(m, i, j) else None
        if design is None:
            assert m.reason[i, j] == "invalid-parameter"
            continue
        try:
            s = solve(design, m.samples).summary
        except DesignError as err:
            assert m.reason[i, j] == err.reason, (i, j, err)
            assert math.isnan(m.flap_pp_deg[i, j]) and math.isnan(m.wing_tip_speed_max_m_s[i, j])
            continue
        assert m.reason[i, j] == ""
        assert m.flap_pp_deg[i, j] == pytest.approx(s.flap_pp_deg, abs=1e-9)
        assert m.wing_tip_speed_max_m_s[i, j] == pytest.approx(s.wing_tip_speed_max_m_s,
                                                               rel=1e-12)


def _constructible(m, i, j) -> bool:
    try:
        m.base.replace(**{m.x_param: float(m.x_values[j]), m.y_param: float(m.y_values[i])})
        return True
    except DesignError:
        return False


def test_every_cell_of_a_map_with_every_kind_of_rejection_matches_solve():
    m = sweep(PROTOTYPE, "crank_radius_mm", np.linspace(0.5, 5.0, 14),
              "hinge_angle_deg", np.linspace(0.0, 90.0, 13))
    reasons = set(m.reason.ravel())
    assert {"", "output-rotates", "stroke-exceeded"} <= reasons
    _assert_cells_match_solve(m, np.ndindex(m.reason.shape))


def test_a_map_marks_invalid_cells_and_change_points():
    # tilt = 30 deg exactly where L1 = 3 with r = 6: the hinge at 30 deg is a change point.
    m = sweep(PROTOTYPE.replace(rod_length_mm=6.0, stroke_limit_mm=10.0), "crank_radius_mm",
              [3.0, 6.0, 7.0], "hinge_angle_deg", [30.0, 60.0])
    assert m.reason[0, 0] == "jams"
    assert m.reason[0, 1] == m.reason[0, 2] == "invalid-parameter"
    _assert_cells_match_solve(m, np.ndindex(m.reason.shape))


@settings(max_examples=20)
@given(st.sampled_from(numeric_names()), st.sampled_from(numeric_names()),
       st.sampled_from(sorted(PRESETS)), st.integers(2, 6), st.integers(2, 6))
def test_any_two_parameters_of_any_preset(x_param, y_param, preset, nx, ny):
    assume(x_param != y_param)
    m = sweep(PRESETS[preset], x_param, axis_values(x_param, nx),
              y_param, axis_values(y_param, ny), samples=24)
    assert m.flap_pp_deg.shape == m.reason.shape == (ny, nx)
    _assert_cells_match_solve(m, np.ndindex(m.reason.shape))


def test_planar_map_matches_the_swing_law():
    crank, rod = np.array([0.5, 1.0, 1.5, 2.0]), np.array([8.0, 12.0, 16.0])
    m = sweep(PRESETS["planar-reading"], "crank_radius_mm", crank, "rod_length_mm", rod)
    expected = 2 * np.degrees(np.arcsin(crank[None, :] / rod[:, None]))
    assert np.allclose(m.flap_pp_deg, expected, atol=1e-9)


def test_progress_is_reported_up_to_the_whole_map():
    seen = []
    sweep(PROTOTYPE, "crank_radius_mm", axis_values("crank_radius_mm", 40),
          "rod_length_mm", axis_values("rod_length_mm", 40),
          progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (1600, 1600) and len(seen) >= 2
    assert all(a[0] < b[0] for a, b in zip(seen, seen[1:]))


@pytest.mark.parametrize("kwargs", [
    dict(x_param="reading"), dict(x_param="branch"), dict(x_param="nope"),
    dict(y_param="crank_radius_mm"),
    dict(x_values=[]), dict(x_values=[1.0, math.nan]), dict(x_values="abc"),
    dict(x_values=np.linspace(0.2, 5, 1000), y_values=np.linspace(2, 30, 1000)),
    dict(samples=4),
])
def test_bad_sweeps_are_named_errors(kwargs):
    args = dict(x_param="crank_radius_mm", x_values=[1.0, 2.0], y_param="rod_length_mm",
                y_values=[8.0, 9.0])
    args.update(kwargs)
    with pytest.raises(DesignError) as info:
        sweep(PROTOTYPE, **args)
    assert info.value.reason == "invalid-parameter"
    assert MAX_CELLS >= 250_000


def test_axis_values_cover_the_range():
    rng = parameter_range("hinge_angle_deg")
    values = axis_values("hinge_angle_deg", 5)
    assert values[0] == rng.min and values[-1] == rng.max and len(values) == 5


def test_spatial_maps_take_the_compiled_loop():
    assert sweep_module.compiled_available()
    assert sweep_module._figures_function("spatial") is sweep_module.compiled_figures
    assert sweep_module._figures_function("table-1") is sweep_module.compiled_figures


EDGE_MAPS = [
    # Around the change point hinge angle = tilt = 30 deg (L1 = 3, r = 6), both sides.
    (PROTOTYPE.replace(rod_length_mm=6.0, stroke_limit_mm=10.0, c2_offset_mm=0.0,
                       frame_width_mm=0.0), "crank_radius_mm", [2.999, 3.0 - 1e-9, 3.0, 3.001],
     "hinge_angle_deg", [29.5, 30.0 - 1e-7, 30.0, 30.0 + 1e-7, 30.0 + 1e-4, 30.5, 31.0]),
    # Across the stroke limit (c2 strokes 1.2477 mm in the prototype) and the dead point.
    (PROTOTYPE, "stroke_limit_mm", [1.2, 1.2477, 1.2478, 1.3],
     "twist_c2_c3_deg", [45.0, 80.0, 90.0, 100.0, 135.0]),
    # Table 1 (no flapping), assembly limits of the twists and invalid rods.
    (PRESETS["table-1-literal"], "rod_length_mm", [1.0, 5.0, 9.6, 20.0],
     "stroke_limit_mm", [0.5, 3.0, 10.0]),
    (PROTOTYPE, "twist_c1_c2_deg", [45.0, 60.0, 80.0, 90.0, 120.0, 135.0],
     "hinge_angle_deg", [0.0, 8.9, 9.0, 20.0, 45.0, 90.0]),
]


@pytest.mark.parametrize("args", EDGE_MAPS)
def test_the_compiled_loop_matches_solve_at_change_points_and_every_reason(args):
    m = sweep(*args)
    _assert_cells_match_solve(m, np.ndindex(m.reason.shape))


def test_the_edge_maps_show_every_rejection_reason():
    seen = set().union(*(set(sweep(*args).reason.ravel()) for args in EDGE_MAPS))
    assert seen == set(REASONS) | {""}


def test_compiled_loop_is_evaluate_to_the_last_bit():
    rng = np.random.default_rng(7)
    n = 3000
    overrides = {name: rng.uniform(parameter_range(name).min, parameter_range(name).max, n)
                 for name in ("crank_radius_mm", "rod_length_mm", "hinge_angle_deg",
                              "twist_c1_c2_deg", "twist_c2_c3_deg", "c2_offset_mm",
                              "hinge_offset_mm", "rod_offset_mm", "c1_skew_deg",
                              "stroke_limit_mm")}
    batch = batch_of(PROTOTYPE, **overrides)
    theta = crank_angles(36)
    codes, fast = sweep_module.compiled_figures(batch, theta)
    ev = evaluate(batch, theta, accelerations=False, poses=False)
    assert np.array_equal(codes, ev.codes)
    assert len(set(reason_of(codes))) >= 5
    ok = codes == 0
    assert ok.sum() > 100
    for name in ("psi_min", "psi_max", "theta_min", "theta_max", "lever_speed_max",
                 "wing_speed_max", "slide_strokes"):
        assert np.array_equal(getattr(fast, name)[ok], getattr(ev.figures, name)[ok]), name


def test_without_numba_a_map_is_the_same(monkeypatch):
    args = (PROTOTYPE, "crank_radius_mm", np.linspace(0.5, 5.0, 9),
            "hinge_angle_deg", np.linspace(0.0, 90.0, 7))
    fast = sweep(*args)
    monkeypatch.setattr(sweep_module, "compiled_available", lambda: False)
    slow = sweep(*args)
    assert np.array_equal(fast.reason, slow.reason)
    assert np.allclose(fast.flap_pp_deg, slow.flap_pp_deg, atol=1e-12, equal_nan=True)
    assert np.allclose(fast.wing_tip_speed_max_m_s, slow.wing_tip_speed_max_m_s, rtol=1e-13,
                       equal_nan=True)


def test_warm_up_makes_the_compiled_loop_ready():
    assert sweep_module.warm_up() is True
