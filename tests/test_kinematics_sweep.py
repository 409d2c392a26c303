"""Sweep maps: every cell is what `solve` gives for that design, rejections included."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, solve
from app.kinematics.design import numeric_names, parameter_range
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
    if x_param == y_param:
        return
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
