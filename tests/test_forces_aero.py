"""Quasi-steady aerodynamics (docs/model.md, "Forces") and the textbook case: a wing alone on a
fixed hinge, driven as psi0 sin(omega t)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from force_helpers import RHO, G, coefficients
from hinge_oracle import driven_hinge
from hypothesis import given, settings
from hypothesis import strategies as st

from app.forces import mass_properties, solve_forces
from app.forces.aero import coefficients as model_coefficients
from app.kinematics import PRESETS, joint_axes

PROTOTYPE = PRESETS["paper-prototype"]


def _k2(design, root_mm: float) -> float:
    r0, big_r = root_mm * 1e-3, design.wing_span_mm * 1e-3
    return design.wing_chord_mm * 1e-3 * (big_r**3 - r0**3) / 3.0


def _inertia_c3(design) -> float:
    mp = mass_properties(design)["frame"]
    axis = joint_axes(design)["c3"]
    d = (mp.com_mm - axis.point) * 1e-3
    off = d - axis.direction * (d @ axis.direction)
    return axis.direction @ mp.inertia_kg_m2 @ axis.direction + mp.mass_kg * off @ off


def test_robofly_coefficients_at_45_deg():
    c_l, c_d = model_coefficients(45.0)
    assert c_l == pytest.approx(0.225 + 1.58 * math.sin(math.radians(2.13 * 45 - 7.2)))
    assert c_d == pytest.approx(1.92 - 1.55 * math.cos(math.radians(2.04 * 45 - 9.82)))
    assert (c_l, c_d) == pytest.approx(coefficients(45.0))
    assert 1.80 < c_l < 1.81 and 1.70 < c_d < 1.71


@pytest.mark.parametrize("psi0_deg, hz", [(9.0, 38.0), (30.0, 12.0), (3.0, 90.0)])
def test_driven_hinge_gives_the_textbook_inertial_torque(psi0_deg, hz):
    """At the reversals (psi_rate = 0) the air is still: the drive torque is I psi0 w^2
    (against the acceleration) plus what gravity asks about the hinge."""
    design = PROTOTYPE.replace(crank_hz=hz)
    n = 360
    h = driven_hinge(design, psi0_deg, n)
    psi0, w = math.radians(psi0_deg), design.crank_rad_s
    i_c3 = _inertia_c3(design)
    assert h.inertia_c3_kg_m2 == pytest.approx(i_c3, rel=1e-12)
    mp = mass_properties(design)["frame"]
    axis = joint_axes(design)["c3"]
    for k, sign in ((n // 4, -1.0), (3 * n // 4, 1.0)):          # psi = +psi0, -psi0
        rot = _rotation(axis.direction, h.psi_rad[k])
        com = axis.point + rot @ (mp.com_mm - axis.point)
        weight_torque = np.cross((com - axis.point) * 1e-3,
                                 [0, 0, -mp.mass_kg * G]) @ axis.direction
        inertial = sign * i_c3 * psi0 * w**2
        assert h.torque_n_m[k] == pytest.approx(inertial - weight_torque, rel=1e-9)
    assert np.abs(h.lift_n[[n // 4, 3 * n // 4]]).max() < 1e-30


@settings(max_examples=30)
@given(st.floats(1.0, 40.0), st.floats(5.0, 100.0), st.floats(0.0, 90.0),
       st.floats(10.0, 100.0), st.floats(5.0, 50.0))
def test_driven_hinge_mean_lift_is_the_closed_form(psi0_deg, hz, pitch, span, chord):
    design = PROTOTYPE.replace(crank_hz=hz, wing_pitch_deg=pitch, wing_span_mm=span,
                               wing_chord_mm=chord)
    h = driven_hinge(design, psi0_deg, 90)
    root = solve_forces(design, 36).wing_root_mm
    c_l, c_d = coefficients(pitch)
    psi0, w = math.radians(psi0_deg), design.crank_rad_s
    k2 = _k2(design, root)
    assert h.lift_n.mean() == pytest.approx(0.5 * RHO * c_l * k2 * psi0**2 * w**2 / 2,
                                                 rel=1e-9)
    # The air takes power from the wing all stroke long (drag against the motion).
    assert (h.aero_power_w >= -1e-18).all()
    assert h.aero_power_w.mean() == pytest.approx(
        0.5 * RHO * c_d * chord * 1e-3 * ((span * 1e-3) ** 4 - (root * 1e-3) ** 4) / 4
        * np.mean(np.abs(h.psi_rate) ** 3), rel=1e-9)


def test_mechanism_lift_is_the_closed_form_of_its_flapping_rate():
    f = solve_forces(PROTOTYPE)
    c_l, _ = coefficients(PROTOTYPE.wing_pitch_deg)
    lift = 0.5 * RHO * c_l * _k2(PROTOTYPE, f.wing_root_mm) * f.cycle.flap_rate_rad_s**2
    assert np.allclose(f.lift_n, lift, rtol=1e-12, atol=0)
    # Nearly sinusoidal flapping: mean lift close to the psi0 sin(wt) closed form.
    psi0 = math.radians(f.cycle.summary.flap_pp_deg / 2)
    sine = 0.5 * RHO * c_l * _k2(PROTOTYPE, f.wing_root_mm) * psi0**2 \
        * PROTOTYPE.crank_rad_s**2 / 2
    assert f.summary.wing_mean_lift_mn * 1e-3 == pytest.approx(sine, rel=0.02)


def test_lift_scales_with_the_square_of_the_frequency_and_pitch_sets_the_coefficients():
    base = solve_forces(PROTOTYPE).summary
    fast = solve_forces(PROTOTYPE.replace(crank_hz=76.0)).summary
    assert fast.lift_to_weight == pytest.approx(4 * base.lift_to_weight, rel=1e-9)
    assert fast.motor_power_mean_mw == pytest.approx(8 * base.motor_power_mean_mw, rel=1e-6)
    heavy = solve_forces(PROTOTYPE.replace(vehicle_mass_g=3.2)).summary
    assert heavy.lift_to_weight == pytest.approx(base.lift_to_weight / 2, rel=1e-12)
    flat = solve_forces(PROTOTYPE.replace(wing_pitch_deg=0.0)).summary
    c_l0, _ = coefficients(0.0)
    assert flat.lift_to_weight == pytest.approx(base.lift_to_weight * c_l0
                                                / coefficients(45.0)[0], rel=1e-12)
    assert flat.lift_to_weight < 0.06 * base.lift_to_weight   # broadside: almost no lift


def test_stroke_arc_in_chords_is_reported_at_the_second_moment_radius():
    f = solve_forces(PROTOTYPE)
    r0, big_r = f.wing_root_mm, PROTOTYPE.wing_span_mm
    r2 = math.sqrt((big_r**3 - r0**3) / (3 * (big_r - r0)))
    arc = math.radians(f.cycle.summary.flap_pp_deg) * r2 / PROTOTYPE.wing_chord_mm
    assert f.summary.stroke_arc_chords == pytest.approx(arc, rel=1e-12)
    narrow = solve_forces(PROTOTYPE.replace(wing_chord_mm=2.0, wing_span_mm=60.0))
    assert narrow.summary.stroke_arc_chords > 1.0
    assert not any(w.code == "quasi-steady-validity" for w in narrow.warnings)


def _rotation(axis, angle):
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
