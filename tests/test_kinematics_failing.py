"""`solve(design, require=False)`: failing designs that can turn, solved as they really move."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given, settings
from kin_helpers import closure_residuals, designs

from app.kinematics import PRESETS, DesignError, joint_axes, solve
from app.kinematics.design import batch_of
from app.kinematics.solver import crank_angles, evaluate

PROTOTYPE = PRESETS["paper-prototype"]
SPINNING = PROTOTYPE.replace(hinge_angle_deg=5.0, stroke_limit_mm=10.0)


def test_accepted_designs_have_no_failures_either_way():
    for name in ("paper-prototype", "figure-eight", "planar-reading", "quick-return"):
        strict, loose = solve(PRESETS[name]), solve(PRESETS[name], require=False)
        assert strict.failures == () and loose.failures == ()
        assert np.array_equal(strict.slides_mm, loose.slides_mm)
        assert strict.summary == loose.summary and strict.warnings == loose.warnings


def test_table_1_shuttles_along_c3_without_turning():
    cycle = solve(PRESETS["table-1-literal"], require=False)
    assert cycle.failures[0].reason == "no-flapping"
    assert "Table 1" in cycle.failures[0].message
    assert np.abs(cycle.flap_deg).max() < 1e-9 and cycle.summary.flap_pp_deg < 1e-9
    frame = cycle.poses["frame"]
    assert np.abs(frame[:, :3, :3] - np.eye(3)).max() < 1e-12          # never turns
    u3 = joint_axes(cycle.design)["c3"].direction
    shift = frame[:, :3, 3]
    assert np.abs(shift - np.outer(cycle.slides_mm[:, 2], u3)).max() < 1e-12   # along c3 only
    assert np.ptp(cycle.slides_mm[:, 2]) > 1.0                              # and it shuttles
    assert max(closure_residuals(cycle).values()) < 1e-9
    assert "quick-return" not in {w.code for w in cycle.warnings}
    with pytest.raises(DesignError) as info:
        solve(PRESETS["table-1-literal"])
    assert info.value.reason == "no-flapping"


def test_a_spinning_output_turns_through_a_full_turn():
    cycle = solve(SPINNING, require=False)
    reasons = [f.reason for f in cycle.failures]
    assert reasons[0] == "output-rotates" and set(reasons[1:]) <= {"stroke-exceeded"}
    psi = np.radians(cycle.flap_deg)
    step = np.diff(psi)
    assert (np.sign(step) == np.sign(step[0])).all()                    # one way round
    assert abs(psi[-1] - psi[0] + step[0]) == pytest.approx(2 * math.pi, abs=1e-6)
    assert cycle.summary.flap_pp_deg == 360.0
    assert max(closure_residuals(cycle).values()) < 1e-9
    for name, value in list(cycle.arrays().items()) + list(cycle.poses.items()):
        assert np.isfinite(value).all(), name
    # Its rate is still the derivative of its (unwrapped) angle.
    dt = cycle.time_s[1] - cycle.time_s[0]
    fd = (psi[2:] - psi[:-2]) / (2 * dt)
    assert np.abs(fd - cycle.flap_rate_rad_s[1:-1]).max() < 1e-3 * np.abs(fd).max()
    with pytest.raises(DesignError) as info:
        solve(SPINNING)
    assert info.value.reason == "output-rotates"


def test_stroke_exceeded_names_every_overrunning_joint_with_the_real_slides():
    design = PROTOTYPE.replace(stroke_limit_mm=0.2)
    cycle = solve(design, require=False)
    strokes = dict(zip(("c1", "c2", "c3"), np.ptp(cycle.slides_mm, axis=0)))
    over = sorted((j for j, s in strokes.items() if s > 0.2), key=lambda j: -strokes[j])
    assert [f.joint for f in cycle.failures] == over == ["c2", "c3"]
    for failure in cycle.failures:
        assert failure.reason == "stroke-exceeded" and failure.joint in failure.message
        assert f"{strokes[failure.joint]:.2f} mm" in failure.message
    accepted = solve(design.replace(stroke_limit_mm=10.0))
    assert np.array_equal(cycle.slides_mm, accepted.slides_mm)
    with pytest.raises(DesignError) as info:
        solve(design)
    assert info.value.reason == "stroke-exceeded" and info.value.joint == "c2"


@pytest.mark.parametrize("changes, reason, crank_deg", [
    (dict(crank_radius_mm=3.0, rod_length_mm=6.0, hinge_angle_deg=30.0), "jams", 180.0),
    (dict(twist_c1_c2_deg=45.0, twist_c2_c3_deg=45.0), "not-assemblable", 0.0),
])
def test_designs_that_cannot_turn_still_raise_and_say_where(changes, reason, crank_deg):
    for require in (True, False):
        with pytest.raises(DesignError) as info:
            solve(PROTOTYPE.replace(**changes), require=require)
        assert info.value.reason == reason
        assert info.value.crank_deg == pytest.approx(crank_deg, abs=1e-9)


def test_c2_range_failure_is_where_c2_stops_bridging_c1_and_c3():
    """At the reported crank angle the c1-c3 angle reaches the edge of what c2 bridges."""
    design = PROTOTYPE.replace(twist_c1_c2_deg=80.0, twist_c2_c3_deg=90.0,
                               hinge_angle_deg=30.0, crank_radius_mm=4.0, rod_length_mm=10.0)
    with pytest.raises(DesignError) as info:
        solve(design)
    err = info.value
    assert err.reason == "not-assemblable" and 0.0 < err.crank_deg < 360.0
    axes = joint_axes(design)
    u1, u3 = axes["c1"].direction, axes["c3"].direction

    def beta(theta):
        turned = np.array([u1[0] * np.cos(theta) - u1[1] * np.sin(theta),
                           u1[0] * np.sin(theta) + u1[1] * np.cos(theta),
                           np.full_like(theta, u1[2])])
        return np.degrees(np.arccos(u3 @ turned))

    at = beta(np.array([math.radians(err.crank_deg)]))[0]
    assert min(abs(at - 10.0), abs(at - 170.0)) < 1e-6           # the edge, 80 - 90 deg
    before = beta(np.linspace(0.0, math.radians(err.crank_deg), 500)[:-1])
    assert ((before > 10.0) & (before < 170.0)).all()            # and the first time there


def test_invalid_parameters_have_no_crank_angle():
    with pytest.raises(DesignError) as info:
        PROTOTYPE.replace(rod_length_mm=1.4)
    assert info.value.crank_deg is None and info.value.joint is None


@settings(max_examples=60, deadline=None)
@given(designs())
def test_any_design_loose_is_the_strict_one_or_its_reasons(design):
    """require=False never hides a reason: what the strict solve rejects for is among the
    failures (or it still raises, for designs that cannot turn)."""
    try:
        strict = solve(design, 72)
    except DesignError as err:
        try:
            loose = solve(design, 72, require=False)
        except DesignError as again:
            assert again.reason in ("invalid-parameter", "not-assemblable", "jams")
            event(f"cannot turn: {again.reason}")
            return
        assert err.reason in {f.reason for f in loose.failures}
        assert max(closure_residuals(loose).values()) < 1e-8
        event(f"fails: {err.reason}")
        return
    event("works")
    assert solve(design, 72, require=False).summary == strict.summary


def test_evaluate_reports_where_every_sample_is_finite():
    batch = batch_of(PROTOTYPE, crank_radius_mm=np.array([1.5, 3.0]),
                     rod_length_mm=np.array([9.6, 6.0]), hinge_angle_deg=np.array([90.0, 30.0]))
    ev = evaluate(batch, crank_angles(36), accelerations=False, poses=False)
    assert ev.finite[0] and ev.codes[0] == 0 and ev.codes[1] != 0
