"""Lift synthesis: what frequency or amplitude gives a target lift-to-weight."""

from __future__ import annotations

import math

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from app.forces import solve_forces
from app.forces.synthesis import synthesize_lift
from app.kinematics import PRESETS, DesignError, solve

PROTOTYPE = PRESETS["paper-prototype"]


def test_hover_needs_about_220_hz_at_the_prototypes_amplitude():
    p = synthesize_lift(PROTOTYPE, 1.0, "crank_hz")
    now = solve_forces(PROTOTYPE).summary.lift_to_weight
    assert p.value == pytest.approx(38.0 * math.sqrt(1.0 / now), rel=1e-12)
    assert 200 < p.value < 240 and p.method == "exact"
    assert not p.in_range and p.design is None and "0.1 to 100 Hz" in p.note
    assert p.flap_pp_deg == pytest.approx(solve(PROTOTYPE).summary.flap_pp_deg)


def test_hover_needs_about_100_deg_at_38_hz():
    for parameter in ("rod_length_mm", "crank_radius_mm"):
        p = synthesize_lift(PROTOTYPE, 1.0, parameter)
        assert 85 < p.flap_pp_deg < 110, parameter          # the forces model: about 100 deg
        assert p.crank_hz == 38.0 and p.method == "root"
    rod = synthesize_lift(PROTOTYPE, 1.0, "rod_length_mm")
    # Tilt of c1 delta = asin(L1 / r); peak-to-peak 2 delta for a hinge at 90 deg.
    assert rod.flap_pp_deg == pytest.approx(2 * math.degrees(math.asin(1.5 / rod.value)),
                                            rel=1e-6)
    # In the rod's range, but the joints would slide far beyond their 2 mm: said so.
    assert rod.in_range and rod.design is None and "slide" in rod.note


@settings(max_examples=12)
@given(st.floats(0.01, 0.2), st.sampled_from(["crank_hz", "rod_length_mm", "crank_radius_mm"]))
def test_a_proposal_that_runs_lifts_the_target(target, parameter):
    design = PROTOTYPE.replace(stroke_limit_mm=10.0)
    p = synthesize_lift(design, target, parameter)
    if p.design is None:
        assert p.note and (not p.in_range or "but then" in p.note)
        event("no design: " + ("out of range" if not p.in_range else "slides too far"))
        return
    event("proposed")
    assert getattr(p.design, parameter) == pytest.approx(p.value)
    assert p.lift_to_weight == pytest.approx(target, rel=1e-8)
    assert solve_forces(p.design).summary.lift_to_weight == pytest.approx(target, rel=1e-8)


def test_bad_requests_and_rejected_bases():
    with pytest.raises(DesignError) as info:
        synthesize_lift(PROTOTYPE, 1.0, "wing_span_mm")
    assert info.value.reason == "invalid-parameter"
    for target in (0.0, -1.0, math.nan, math.inf, True):
        with pytest.raises(DesignError) as info:
            synthesize_lift(PROTOTYPE, target)
        assert info.value.parameter == "target_lift_to_weight"
    with pytest.raises(DesignError) as info:
        synthesize_lift(PRESETS["table-1-literal"], 1.0)
    assert info.value.reason == "no-flapping"


def test_unreachable_target_is_a_named_rejection():
    """A hinge inclined at 20 deg: the tilt of c1 may not pass it (the output would spin), so
    the amplitude, and the lift through the rod length, are bounded."""
    design = PROTOTYPE.replace(hinge_angle_deg=20.0, c2_offset_mm=0.0, frame_width_mm=2.0,
                               stroke_limit_mm=10.0)
    with pytest.raises(DesignError) as info:
        synthesize_lift(design, 500.0, "rod_length_mm")
    assert info.value.reason == "not-assemblable" and "No rod length makes" in info.value.message
