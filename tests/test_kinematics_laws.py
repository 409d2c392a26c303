"""Exact laws of the mechanism (docs/model.md sections 4, 7, 8) and every rejection."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, event, given
from hypothesis import strategies as st
from kin_helpers import closure_residuals

from app.kinematics import PRESETS, DesignError, solve

PROTOTYPE = PRESETS["paper-prototype"]


def test_paper_prototype_flaps_17_945_deg():
    s = solve(PROTOTYPE).summary
    assert round(s.flap_pp_deg, 3) == 17.945
    assert s.flap_max_deg == pytest.approx(-s.flap_min_deg, abs=1e-9)
    assert s.upstroke_fraction == pytest.approx(0.5, abs=1e-6)


@given(st.floats(0.3, 4.0), st.floats(1.05, 6.0), st.floats(-1.0, 2.0), st.floats(0.0, 3.0))
def test_perpendicular_hinge_flaps_twice_the_tilt(crank, ratio, c2_offset, width):
    assume(crank * ratio >= 2.0)
    d = PROTOTYPE.replace(crank_radius_mm=crank, rod_length_mm=crank * ratio,
                          c2_offset_mm=c2_offset, frame_width_mm=width, stroke_limit_mm=10.0)
    try:
        s = solve(d).summary
    except DesignError as err:
        event(f"rejected: {err.reason}")
        assert err.reason == "stroke-exceeded"
        return
    event("solved")
    assert s.flap_pp_deg == pytest.approx(2 * math.degrees(math.asin(1 / ratio)), abs=1e-9)


@given(st.floats(0.5, 2.5), st.floats(6.0, 15.0), st.floats(20.0, 89.0))
def test_inclined_hinge_rocks_by_the_sine_law(crank, rod, hinge):
    delta = math.asin(crank / rod)
    assume(math.radians(hinge) >= delta + 0.05)     # the hinge inclined beyond the tilt
    d = PROTOTYPE.replace(crank_radius_mm=crank, rod_length_mm=rod, hinge_angle_deg=hinge,
                          stroke_limit_mm=10.0)
    try:
        s = solve(d).summary
    except DesignError as err:
        event(f"rejected: {err.reason}")
        assert err.reason == "stroke-exceeded"
        return
    event("solved")
    expected = math.degrees(math.asin(math.sin(delta) / math.sin(math.radians(hinge))))
    assert s.flap_max_deg == pytest.approx(expected, abs=1e-8)
    assert s.flap_min_deg == pytest.approx(-expected, abs=1e-8)


@given(st.floats(0.5, 3.0), st.floats(6.0, 20.0), st.floats(0.0, 2.0))
def test_planar_swing_with_slot_offset(crank, hinge_distance, offset):
    assume(crank + offset < hinge_distance - 0.1)    # the pin stays inside the hinge
    d = PRESETS["planar-reading"].replace(crank_radius_mm=crank, rod_length_mm=hinge_distance,
                                          frame_width_mm=offset, stroke_limit_mm=10.0)
    s = solve(d).summary
    expected = math.asin((crank + offset) / hinge_distance) + math.asin(
        (crank - offset) / hinge_distance)
    assert s.flap_pp_deg == pytest.approx(math.degrees(expected), abs=1e-8)


def test_planar_reading_has_the_spatial_swing_but_warns():
    planar = solve(PRESETS["planar-reading"])
    assert planar.summary.flap_pp_deg == pytest.approx(solve(PROTOTYPE).summary.flap_pp_deg,
                                                       abs=1e-9)
    codes = {w.code for w in planar.warnings}
    assert {"idle-dof", "structurally-unstable", "quick-return"} <= codes
    assert planar.summary.upstroke_fraction != pytest.approx(0.5, abs=0.01)


@given(st.floats(0.5, 3.0), st.floats(6.0, 20.0), st.floats(5.0, 60.0))
def test_concurrent_axes_lever_tip_speed_peak(crank, rod, lever):
    d = PROTOTYPE.replace(crank_radius_mm=crank, rod_length_mm=rod, c2_offset_mm=0.0,
                          frame_width_mm=0.0, hinge_offset_mm=0.0, lever_length_mm=lever)
    cycle = solve(d)
    tan_delta = math.tan(math.asin(crank / rod))
    expected = lever * 1e-3 * d.crank_rad_s * tan_delta
    assert cycle.summary.lever_tip_speed_max_m_s == pytest.approx(expected, rel=1e-9)
    assert np.abs(cycle.slides_mm).max() < 1e-9
    assert cycle.summary.trail_shape == "arc"


def test_quick_return_preset_has_unequal_strokes():
    cycle = solve(PRESETS["quick-return"])
    assert abs(cycle.summary.upstroke_fraction - 0.5) > 0.05
    assert "quick-return" in {w.code for w in cycle.warnings}


def test_paper_14_deg_preset():
    assert solve(PRESETS["paper-14-deg"]).summary.flap_pp_deg == pytest.approx(14.0, abs=1e-9)


@pytest.mark.parametrize("name, shape", [("paper-prototype", "leaf"),
                                         ("figure-eight", "figure-eight"),
                                         ("planar-reading", "arc")])
def test_trail_shapes_of_the_presets(name, shape):
    assert solve(PRESETS[name]).summary.trail_shape == shape


def test_trail_shape_follows_the_leading_order_rule():
    """Figure-of-eight when |Delta| < b tan(delta), otherwise a leaf (docs/model.md section 7)."""
    tan_delta = math.tan(math.radians(PROTOTYPE.tilt_deg))
    b = 2.0
    for c2_offset, shape in [(0.3 * b * tan_delta, "figure-eight"),
                             (3.0 * b * tan_delta, "leaf")]:
        d = PROTOTYPE.replace(hinge_offset_mm=b, c2_offset_mm=c2_offset, stroke_limit_mm=5.0)
        assert solve(d).summary.trail_shape == shape


REJECTIONS = [
    ("invalid-parameter", dict(rod_length_mm=1.4)),
    ("not-assemblable", dict(twist_c1_c2_deg=45.0, twist_c2_c3_deg=45.0)),
    ("output-rotates", dict(hinge_angle_deg=5.0)),
    ("no-flapping", dict(reading="table-1")),
    ("jams", dict(crank_radius_mm=3.0, rod_length_mm=6.0, hinge_angle_deg=30.0)),
    ("stroke-exceeded", dict(stroke_limit_mm=0.5)),
]


@pytest.mark.parametrize("reason, changes", REJECTIONS)
def test_every_rejection_reason(reason, changes):
    with pytest.raises(DesignError) as info:
        solve(PROTOTYPE.replace(**changes))
    assert info.value.reason == reason
    assert len(info.value.message) > 40 and info.value.message.endswith(".")


def test_planar_slot_beyond_the_hinge_cannot_assemble():
    with pytest.raises(DesignError) as info:
        solve(PRESETS["planar-reading"].replace(crank_radius_mm=4.0, rod_length_mm=6.0,
                                                frame_width_mm=2.5))
    assert info.value.reason == "not-assemblable"


def test_table_1_explains_the_lesson():
    with pytest.raises(DesignError) as info:
        solve(PRESETS["table-1-literal"])
    assert "Table 1" in info.value.message and "shuttles" in info.value.message


def test_hinge_just_beyond_the_tilt_is_accepted_but_warned():
    d = PROTOTYPE.replace(crank_radius_mm=3.0, rod_length_mm=6.0, hinge_angle_deg=31.0,
                          stroke_limit_mm=10.0, c2_offset_mm=0.0, frame_width_mm=0.0)
    cycle = solve(d)
    assert max(closure_residuals(cycle).values()) < 1e-9
    assert "near-singular" in {w.code for w in cycle.warnings}


@pytest.mark.parametrize("samples", [0, 7, 100_001, 3.5, True])
def test_samples_are_bounded(samples):
    with pytest.raises(DesignError) as info:
        solve(PROTOTYPE, samples)
    assert info.value.reason == "invalid-parameter" and info.value.parameter == "samples"


def test_the_closure_check_detects_a_broken_pose():
    """The closure test can fail: move the frame by 1 micrometre and it must notice."""
    cycle = solve(PROTOTYPE, 36)
    frame = cycle.poses["frame"].copy()
    frame[5, 0, 3] += 1e-3
    broken = dataclasses.replace(cycle, poses={**cycle.poses, "frame": frame})
    assert max(closure_residuals(broken).values()) > 1e-4
