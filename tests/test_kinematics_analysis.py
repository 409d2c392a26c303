"""Synthesis of a flapping amplitude and the serial-chain Jacobian on the closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st

from app.kinematics import PRESETS, DesignError, joint_axes, solve
from app.kinematics.analysis import jacobian_at, synthesize

PROTOTYPE = PRESETS["paper-prototype"]


@given(st.floats(4.0, 24.0), st.sampled_from(["rod_length_mm", "crank_radius_mm"]))
def test_synthesis_hits_the_target_on_the_prototype(target, parameter):
    try:
        p = synthesize(PROTOTYPE, target, parameter)
    except DesignError as err:
        assert err.reason in {"stroke-exceeded", "invalid-parameter"}
        event(f"rejected: {err.reason}")
        return
    event("synthesized")
    assert p.method == "exact"
    assert solve(p.design).summary.flap_pp_deg == pytest.approx(target, abs=1e-9)
    assert getattr(p.design, parameter) == p.value


@pytest.mark.parametrize("design, target", [
    (PROTOTYPE.replace(twist_c1_c2_deg=80.0, stroke_limit_mm=10.0), 20.0),
    (PRESETS["planar-reading"].replace(frame_width_mm=0.5), 20.0),
])
def test_synthesis_by_bisection_where_no_law_holds(design, target):
    p = synthesize(design, target)
    assert p.method == "bisection"
    assert solve(p.design).summary.flap_pp_deg == pytest.approx(target, abs=1e-8)


def test_synthesis_with_a_hinge_angle_uses_the_sine_law():
    p = synthesize(PROTOTYPE.replace(stroke_limit_mm=10.0), 30.0, hinge_angle_deg=60.0)
    assert p.design.hinge_angle_deg == 60.0
    delta = math.asin(p.design.crank_radius_mm / p.design.rod_length_mm)
    assert math.sin(math.radians(15.0)) == pytest.approx(math.sin(delta) / math.sin(
        math.radians(60.0)))
    assert p.flap_pp_deg == pytest.approx(30.0, abs=1e-9)


@pytest.mark.parametrize("target, parameter, reason", [
    (0.0, "rod_length_mm", "invalid-parameter"), (200.0, "rod_length_mm", "invalid-parameter"),
    (10.0, "hinge_angle_deg", "invalid-parameter"),
    (0.5, "rod_length_mm", "invalid-parameter"),      # needs a rod beyond its range
    (60.0, "rod_length_mm", "stroke-exceeded"),
])
def test_unreachable_targets_say_why(target, parameter, reason):
    with pytest.raises(DesignError) as info:
        synthesize(PROTOTYPE, target, parameter)
    assert info.value.reason == reason and info.value.message.endswith(".")


def test_velocity_ratio_is_the_flapping_rate_over_the_crank_rate():
    cycle = solve(PROTOTYPE)
    for k in (0, 45, 90, 200):
        report = jacobian_at(PROTOTYPE, float(cycle.crank_deg[k]))
        expected = cycle.flap_rate_rad_s[k] / PROTOTYPE.crank_rad_s
        assert report.velocity_ratio == pytest.approx(expected, abs=1e-12)
    assert jacobian_at(PROTOTYPE, 0.0).velocity_ratio == pytest.approx(
        math.tan(math.radians(PROTOTYPE.tilt_deg)))


def test_jacobian_columns_are_the_current_joint_axes():
    report = jacobian_at(PROTOTYPE, 37.0)
    jac = report.jacobian
    assert jac.shape == (6, 4)
    assert np.allclose(np.linalg.norm(jac[3:], axis=0), 1.0)
    # Closed loop: the rotation rates (1, c1, -c2, -c3 turn rates) make the angular parts sum
    # to zero; the c3 column is the fixed hinge.
    assert np.allclose(jac[3:, 3], joint_axes(PROTOTYPE)["c3"].direction)
    assert report.manipulability > 0 and report.slide_condition >= 1.0


def test_planar_slide_matrix_is_singular():
    report = jacobian_at(PRESETS["planar-reading"], 30.0)
    assert math.isinf(report.slide_condition) and abs(report.slide_det) < 1e-12


def test_rejected_design_has_no_jacobian():
    with pytest.raises(DesignError) as info:
        jacobian_at(PRESETS["table-1-literal"], 10.0)
    assert info.value.reason == "no-flapping"
