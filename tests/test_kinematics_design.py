"""The Design contract: public names, defaults, ranges, docstrings, validation, presets."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from app.kinematics import DESCRIPTIONS, GROUPS, PRESETS, Design, DesignError, joint_axes, solve
from app.kinematics.design import (
    parameter_choices,
    parameter_doc,
    parameter_group,
    parameter_names,
    parameter_range,
    parameter_words,
)

CONTRACT = {  # docs/model.md section 5: name -> paper prototype value
    "reading": "spatial", "crank_radius_mm": 1.5, "rod_length_mm": math.hypot(1.5, 9.5),
    "c1_skew_deg": 0.0, "c2_offset_mm": 1.0, "rod_offset_mm": 0.0, "frame_width_mm": 3.0,
    "hinge_offset_mm": 0.0, "hinge_angle_deg": 90.0, "twist_c1_c2_deg": 90.0,
    "twist_c2_c3_deg": 90.0, "branch": 1, "lever_length_mm": 22.0, "wing_span_mm": 36.0,
    "wing_chord_mm": 20.0, "stroke_limit_mm": 2.0, "crank_hz": 38.0,
    # docs/model.md, "Forces": mass and aerodynamics.
    "part_density_g_cm3": 1.24, "wing_areal_density_g_m2": 30.0, "vehicle_mass_g": 1.6,
    "wing_pitch_deg": 45.0,
}


def test_public_names_and_defaults_are_the_contract():
    d = Design()
    assert set(parameter_names()) == set(CONTRACT)
    for name, value in CONTRACT.items():
        assert getattr(d, name) == pytest.approx(value) if isinstance(value, float) \
            else getattr(d, name) == value
    assert d.axial_length_mm == pytest.approx(9.5)


def test_design_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Design().crank_radius_mm = 2.0  # type: ignore[misc]


@pytest.mark.parametrize("name", parameter_names())
def test_every_field_has_a_docstring_a_group_and_a_range(name):
    assert len(parameter_doc(name)) > 20
    assert parameter_group(name) in GROUPS
    default = getattr(Design(), name)
    rng, choices = parameter_range(name), parameter_choices(name)
    assert (rng is None) != (choices is None)
    if rng is not None:
        assert rng.min <= default <= rng.max and 0 < rng.step <= rng.max - rng.min
        assert rng.unit
    else:
        assert default in choices


NUMERIC = [n for n in parameter_names() if parameter_range(n) is not None]


@pytest.mark.parametrize("name", NUMERIC)
def test_out_of_range_values_are_rejected_by_name(name):
    rng = parameter_range(name)
    for value in (rng.min - 1.0, rng.max + 1.0, math.nan, math.inf, "2"):
        with pytest.raises(DesignError) as info:
            Design(**{name: value})
        assert info.value.reason == "invalid-parameter"
        assert info.value.parameter == name
        assert parameter_words(name) in info.value.message and name not in info.value.message


@given(st.sampled_from(NUMERIC), st.one_of(st.floats(), st.floats(-1.0, 100.0), st.integers(),
                                           st.text(max_size=3), st.none()))
def test_any_value_is_a_design_or_a_named_rejection(name, value):
    try:
        d = Design(**{name: value})
    except DesignError as err:
        assert err.reason == "invalid-parameter" and err.parameter == name
        event("rejected")
        return
    event("accepted")
    rng = parameter_range(name)
    assert rng.min <= getattr(d, name) <= rng.max


@pytest.mark.parametrize("name, bad", [("reading", "curved"), ("branch", 0)])
def test_choices_are_checked(name, bad):
    with pytest.raises(DesignError) as info:
        Design(**{name: bad})
    assert info.value.parameter == name


def test_rod_must_outreach_the_crank():
    with pytest.raises(DesignError) as info:
        Design(crank_radius_mm=3.0, rod_length_mm=3.0)
    assert info.value.reason == "invalid-parameter" and info.value.parameter == "rod_length_mm"


def test_presets_and_descriptions():
    required = {"paper-prototype", "planar-reading", "table-1-literal", "figure-eight",
                "quick-return", "paper-14-deg"}
    assert required <= set(PRESETS) and set(PRESETS) == set(DESCRIPTIONS)
    assert PRESETS["paper-prototype"] == Design()
    for text in DESCRIPTIONS.values():
        assert "\n" not in text and 30 < len(text) < 160


def test_joint_axes_at_the_reference():
    axes = joint_axes(Design())
    assert set(axes) == {"crank", "c1", "c2", "c3"}
    assert axes["crank"].bodies == ("ground", "crank") and axes["c3"].bodies == ("frame", "ground")
    for axis in axes.values():
        assert axis.point.shape == (3,) and axis.direction.shape == (3,)
        assert math.isclose(float(axis.direction @ axis.direction), 1.0)
    # The paper prototype: c1 reaches the crank axis at L7 = 9.5 mm, c3 crosses it at 13.5 mm.
    c1 = axes["c1"]
    hit = c1.point + (9.5 / c1.direction[2]) * c1.direction
    assert hit == pytest.approx([0, 0, 9.5], abs=1e-12)
    assert axes["c3"].point == pytest.approx([0, 0, 13.5])
    assert abs(axes["c1"].direction @ axes["c2"].direction) < 1e-12
    assert abs(axes["c2"].direction @ axes["c3"].direction) < 1e-12


def test_active_parameters_drop_what_the_planar_reading_ignores():
    planar = PRESETS["planar-reading"]
    assert "hinge_angle_deg" not in planar.active_parameters()
    changed = solve(planar.replace(hinge_angle_deg=45.0)).summary
    assert changed == solve(planar).summary
