"""The closed form closes the loop, agrees with Newton, and its rates are the derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, event, given, reject, settings
from hypothesis import strategies as st
from kin_helpers import closure_residuals, designs, periodic_rate, workable_designs

from app.kinematics import PRESETS, REASONS, Cycle, DesignError, solve

MOVING = [n for n in PRESETS if n != "table-1-literal"]


def _solved(design, samples=360) -> Cycle:
    """The cycle of a drawn design; a rejected one is not an example (hypothesis counts
    the rejections by reason, and fails the test if too few designs were solved)."""
    try:
        cycle = solve(design, samples)
    except DesignError as err:
        event(f"rejected: {err.reason}")
        reject()
    event("solved")
    return cycle


@pytest.mark.parametrize("name", MOVING)
def test_presets_close_the_loop_at_every_sample(name):
    residuals = closure_residuals(solve(PRESETS[name]))
    assert max(residuals.values()) < 1e-9, residuals


@pytest.mark.parametrize("name", MOVING)
def test_every_pose_is_the_identity_at_the_reference(name):
    cycle = solve(PRESETS[name])
    for body, pose in cycle.poses.items():
        assert np.allclose(pose[0], np.eye(4), atol=1e-12), body
    assert np.allclose(cycle.slides_mm[0], 0, atol=1e-12)
    assert np.allclose(cycle.joint_angles_deg[0], 0, atol=1e-12)


@settings(max_examples=200, deadline=5000)   # deadline: a hang guard, not a speed test
@given(designs())
def test_any_design_is_solved_or_rejected_with_a_reason(design):
    """The whole parameter space: a finite cycle that closes, or a named rejection, each
    within a bounded time (closed form: no iteration that could hang)."""
    try:
        cycle = solve(design, 120)
    except DesignError as err:
        event(f"rejected: {err.reason}")
        assert err.reason in REASONS and err.message.endswith(".")
        return
    event("solved")
    _assert_finite_and_closed(cycle)


@settings(max_examples=100)
@given(workable_designs())
def test_workable_designs_close_and_are_finite(design):
    _assert_finite_and_closed(_solved(design, 120))


def _assert_finite_and_closed(cycle: Cycle) -> None:
    for name, value in list(cycle.arrays().items()) + list(cycle.poses.items()):
        assert np.isfinite(value).all(), name
    residuals = closure_residuals(cycle)
    assert max(residuals.values()) < 1e-9, residuals


@pytest.mark.parametrize("name", MOVING)
def test_closed_form_matches_newton_at_every_sample(name):
    closed = solve(PRESETS[name], 90)
    newton = solve(PRESETS[name], 90, method="numeric")
    assert np.abs(closed.joint_angles_deg - newton.joint_angles_deg).max() < 1e-8
    assert np.abs(closed.slides_mm - newton.slides_mm).max() < 1e-8
    for body in closed.poses:
        assert np.abs(closed.poses[body] - newton.poses[body]).max() < 1e-8, body
    assert np.abs(closed.wing_tip_mm - newton.wing_tip_mm).max() < 1e-8


@pytest.mark.slow
@settings(max_examples=15)
@given(workable_designs())
def test_closed_form_matches_newton_for_any_design(design):
    closed = _solved(design, 48)
    newton = solve(design, 48, method="numeric")
    assert np.abs(closed.flap_deg - newton.flap_deg).max() < 1e-7
    assert np.abs(closed.slides_mm - newton.slides_mm).max() < 1e-7


@pytest.mark.slow
@settings(max_examples=10)
@given(designs(reading="planar", stroke_limit_mm=10.0, crank_radius_mm=st.floats(0.5, 3.0),
               rod_length_mm=st.floats(6.0, 20.0), frame_width_mm=st.floats(0.0, 2.0),
               rod_offset_mm=st.floats(0.0, 1.0)))
def test_numeric_solver_holds_the_idle_slide_at_zero(design):
    """The planar reading's rod and frame can slide together along the parallel axes; both
    methods hold that idle freedom at 0, so their c1 and c3 slides agree, not only their
    difference (the continuation used to drift along it by ~1e-6 mm)."""
    closed = _solved(design, 48)
    newton = solve(design, 48, method="numeric")
    assert np.abs(newton.slides_mm[:, [0, 2]]).max() < 1e-10
    assert np.abs(closed.slides_mm - newton.slides_mm).max() < 1e-9


def _assert_rates_match(cycle: Cycle, rtol: float) -> None:
    dt = cycle.time_s[1] - cycle.time_s[0]
    pairs = [
        (np.radians(cycle.flap_deg), cycle.flap_rate_rad_s),
        (cycle.flap_rate_rad_s, cycle.flap_accel_rad_s2),
        (cycle.lever_tip_mm / 1e3, cycle.lever_tip_velocity_m_s),
        (cycle.wing_tip_mm / 1e3, cycle.wing_tip_velocity_m_s),
        (cycle.lever_tip_velocity_m_s, cycle.lever_tip_accel_m_s2),
        (cycle.wing_tip_velocity_m_s, cycle.wing_tip_accel_m_s2),
    ]
    for values, rate in pairs:
        fd = periodic_rate(values, dt)
        scale = np.abs(rate).max()
        assert scale > 0
        assert np.abs(fd - rate).max() < rtol * scale


@pytest.mark.parametrize("name", MOVING)
def test_rates_are_the_derivatives_of_the_positions(name):
    _assert_rates_match(solve(PRESETS[name], 3600), 1e-4)


@settings(max_examples=25)
@given(workable_designs())
def test_rates_match_finite_differences_for_any_design(design):
    cycle = _solved(design, 4000)
    assume(cycle.summary.flap_pp_deg >= 1.0)      # too small a swing for finite differences
    _assert_rates_match(cycle, 2e-3)


def test_time_runs_at_the_crank_speed():
    d = PRESETS["paper-prototype"]
    cycle = solve(d, 360)
    assert cycle.time_s[-1] == pytest.approx(359 / 360 / d.crank_hz)
    assert np.allclose(np.diff(cycle.crank_deg), 1.0)
    assert math.isclose(cycle.crank_deg[0], 0.0)
