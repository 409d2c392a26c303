"""Inverse dynamics (docs/model.md, "Forces"): every check recomputed here from the Cycle and the
mass properties alone (spectral derivatives of the poses, the air written out again)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from force_helpers import ON, G, aero_wrench, body_states, kinetic_energy, spectral_rate
from hypothesis import event, given, reject, settings
from hypothesis import strategies as st
from kin_helpers import designs, workable_designs

from app.forces import JOINTS, mass_properties, solve_forces
from app.kinematics import PRESETS, DesignError, joint_axes, solve

PROTOTYPE = PRESETS["paper-prototype"]
SPATIAL = ["paper-prototype", "figure-eight", "quick-return", "paper-14-deg"]


def _joint_axes_now(f) -> dict[str, np.ndarray]:
    """Each joint's axis direction (N, 3) now, carried by the body it belongs to."""
    axes = joint_axes(f.design)
    poses = f.cycle.poses
    return {"crank": np.broadcast_to(axes["crank"].direction, (f.samples, 3)),
            "c1": poses["crank"][:, :3, :3] @ axes["c1"].direction,
            "c2": poses["frame"][:, :3, :3] @ axes["c2"].direction,
            "c3": np.broadcast_to(axes["c3"].direction, (f.samples, 3))}


def _power_balance_error(f, oracle_samples: int | None = None) -> float:
    """max |motor power - (dKE/dt + power against gravity + power into the air)| / peak.

    The right-hand side is differentiated spectrally from the poses, which is exact only for a
    motion well inside the samples' Nyquist limit; with `oracle_samples` (a multiple of the
    cycle's samples) it is computed on that finer turn and read at the cycle's crank angles."""
    fine = f if oracle_samples is None else solve_forces(f.design, oracle_samples)
    step = len(fine.motor_power_w) // len(f.motor_power_w)
    mass = mass_properties(f.design)
    states = body_states(fine.cycle, mass)
    period = 1.0 / f.design.crank_hz
    ke_rate = spectral_rate(kinetic_energy(states, mass), period)
    gravity = sum(mass[b].mass_kg * G * s["v"][:, 2] for b, s in states.items())
    air = aero_wrench(fine.cycle, fine.wing_root_mm)[4]
    expected = (ke_rate + gravity + air)[::step]
    return float(np.abs(f.motor_power_w - expected).max() / np.abs(f.motor_power_w).max())


def _newton_euler_error(f, oracle_samples: int | None = None) -> float:
    """Worst mismatch of sum F = m a and sum M = dH/dt about each centre of mass, relative
    to the largest load on that body, using only the reported wrenches (the motion's rates
    from `oracle_samples` samples, as in `_power_balance_error`, where given)."""
    fine = f if oracle_samples is None else solve_forces(f.design, oracle_samples)
    step = len(fine.motor_power_w) // len(f.motor_power_w)
    mass = mass_properties(f.design)
    states = {b: {k: v[::step] for k, v in s.items()}
              for b, s in body_states(fine.cycle, mass).items()}
    force, moment, point, _, _ = (a[::step] for a in aero_wrench(fine.cycle, fine.wing_root_mm))
    loads = {b: [np.zeros((f.samples, 3)), np.zeros((f.samples, 3))] for b in states}
    scale = {b: 0.0 for b in states}

    def add(body, sign, fv, mv, at):
        com = states[body]["com"]
        loads[body][0] += sign * fv
        loads[body][1] += sign * (mv + np.cross(at - com, fv))
        scale[body] = max(scale[body], np.abs(fv).max())

    for joint in JOINTS:
        r = f.reactions[joint]
        plus, minus = ON[joint]
        for body, sign in ((plus, 1.0), (minus, -1.0)):
            if body is not None:
                add(body, sign, r.force_n, r.moment_n_m, r.point_mm * 1e-3)
    motor = np.zeros((f.samples, 3))
    motor[:, 2] = f.motor_torque_n_m
    loads["crank"][1] += motor
    add("frame", 1.0, force, moment, point)
    worst = 0.0
    for b, s in states.items():
        m = mass[b].mass_kg
        f_err = loads[b][0] - m * G * np.array([0, 0, 1.0]) - m * s["a"]   # weight along -z
        m_err = loads[b][1] - s["h_dot"]
        worst = max(worst, np.abs(f_err).max() / scale[b],
                    np.abs(m_err).max() / (scale[b] * 0.01))
    return worst


# ----------------------------------------------------------------------------- the paper prototype


def test_prototype_lifts_a_few_percent_of_its_weight():
    s = solve_forces(PROTOTYPE).summary
    assert 0.02 < s.lift_to_weight < 0.05                      # the forces model: roughly 3 %
    assert s.weight_mn == pytest.approx(1.6e-3 * 9.81 * 1e3)
    assert s.mean_lift_mn == pytest.approx(2 * s.wing_mean_lift_mn)
    assert s.lift_to_weight == pytest.approx(s.mean_lift_mn / s.weight_mn)
    # Mean motor power is the power into the air (kinetic and potential energy come back).
    assert s.motor_power_mean_mw == pytest.approx(s.aero_power_mean_mw, rel=1e-9)
    assert s.motor_power_peak_mw > s.motor_power_mean_mw > 0
    assert s.motor_torque_peak_mn_m > s.motor_torque_rms_mn_m > 0
    assert 0.5 < s.inertial_share < 1.0        # a rigid wing at 38 Hz: mostly inertia
    assert s.stroke_arc_chords < 1.0           # and outside the coefficients' range...
    assert any(w.code == "quasi-steady-validity" for w in solve_forces(PROTOTYPE).warnings)


def test_prototype_spring_hint_is_the_frame_inertia_about_c3():
    f = solve_forces(PROTOTYPE)
    mp = mass_properties(PROTOTYPE)["frame"]
    axis = joint_axes(PROTOTYPE)["c3"]
    d = (mp.com_mm - axis.point) * 1e-3
    off = d - axis.direction * (d @ axis.direction)
    i_c3 = axis.direction @ mp.inertia_kg_m2 @ axis.direction + mp.mass_kg * off @ off
    assert f.summary.frame_inertia_c3_kg_m2 == pytest.approx(i_c3, rel=1e-12)
    assert f.summary.spring_stiffness_n_m_rad == pytest.approx(
        i_c3 * PROTOTYPE.crank_rad_s**2, rel=1e-12)


@pytest.mark.parametrize("name", SPATIAL)
def test_power_balance_at_every_sample(name):
    assert _power_balance_error(solve_forces(PRESETS[name])) < 1e-6


@pytest.mark.parametrize("name", SPATIAL)
def test_ideal_joints_carry_nothing_along_or_about_their_axes(name):
    f = solve_forces(PRESETS[name])
    axes = _joint_axes_now(f)
    for joint, u in axes.items():
        r = f.reactions[joint]
        scale_f = np.abs(r.force_n).max()
        scale_m = np.abs(r.moment_n_m).max()
        assert np.abs((r.moment_n_m * u).sum(-1)).max() < 1e-12 * max(scale_m, 1e-9), joint
        if joint != "crank":     # the crank bearing takes axial force; C joints do not
            assert np.abs((r.force_n * u).sum(-1)).max() < 1e-12 * scale_f, joint
        # The reported point is on the joint's axis (as carried by its body).
        on_axis = joint_axes(f.design)[joint]
        body = {"crank": "crank", "c1": "crank", "c2": "frame", "c3": "frame"}[joint]
        T = f.cycle.poses[body]
        assert np.allclose(r.point_mm, T[:, :3, :3] @ on_axis.point + T[:, :3, 3],
                           atol=1e-12)


@pytest.mark.parametrize("name", SPATIAL)
def test_newton_euler_of_every_body_with_the_reported_wrenches(name):
    assert _newton_euler_error(solve_forces(PRESETS[name])) < 1e-7


def test_torque_by_power_balance_equals_the_newton_euler_torque():
    f = solve_forces(PRESETS["figure-eight"])
    split = f.torque_inertia_n_m + f.torque_gravity_n_m + f.torque_aero_n_m
    assert np.allclose(split, f.motor_torque_n_m, rtol=0,
                       atol=1e-10 * np.abs(f.motor_torque_n_m).max())
    assert np.allclose(f.motor_power_w, f.motor_torque_n_m * f.design.crank_rad_s)


def test_kinetic_energy_and_lift_agree_with_the_cycle():
    f = solve_forces(PROTOTYPE)
    mass = mass_properties(PROTOTYPE)
    assert np.allclose(f.kinetic_energy_j, kinetic_energy(body_states(f.cycle, mass), mass),
                       rtol=1e-9, atol=0)
    force, moment, point, lift, power = aero_wrench(f.cycle, f.wing_root_mm)
    assert np.allclose(f.lift_n, lift, rtol=1e-12, atol=1e-18)
    assert np.allclose(f.aero_force_n, force, rtol=1e-12, atol=1e-18)
    assert np.allclose(f.aero_moment_n_m, moment, rtol=1e-12, atol=1e-20)
    assert np.allclose(f.aero_point_mm * 1e-3, point, rtol=0, atol=1e-15)
    assert np.allclose(f.aero_moment_n_m @ joint_axes(PROTOTYPE)["c3"].direction,
                       f.aero_moment_c3_n_m, rtol=1e-12, atol=1e-20)
    assert np.allclose(f.aero_power_w, power, rtol=1e-9, atol=1e-12 * np.abs(power).max())


@settings(max_examples=25)
@given(workable_designs().filter(lambda d: d.reading == "spatial"),
       st.sampled_from([48, 90, 360]))
def test_every_check_holds_for_any_working_design(design, samples):
    try:
        f = solve_forces(design, samples)
    except DesignError as err:
        event(f"rejected: {err.reason}")
        reject()
    # the spectral oracle on 720 samples, read at these: a sharp motion on 48 samples aliases
    assert _power_balance_error(f, oracle_samples=720) < 1e-6
    assert _newton_euler_error(f, oracle_samples=720) < 1e-6
    for joint, u in _joint_axes_now(f).items():
        r = f.reactions[joint]
        assert np.abs((r.moment_n_m * u).sum(-1)).max() <= 1e-11 * max(
            np.abs(r.moment_n_m).max(), 1e-12)
        if joint != "crank":
            assert np.abs((r.force_n * u).sum(-1)).max() <= 1e-11 * np.abs(r.force_n).max()


# ----------------------------------------------------------------------------- planar reading


def test_planar_idle_slide_is_solved_in_the_least_squares_sense():
    design = PRESETS["planar-reading"]
    f = solve_forces(design)
    assert any(w.code == "idle-slide-forces" for w in f.warnings)
    mass = mass_properties(design)
    # Nothing holds rod and frame along z: the residual is their weight along the axes.
    weight = (mass["rod"].mass_kg + mass["frame"].mass_kg) * G
    assert f.residual.max() == pytest.approx(weight / 2, rel=1e-6)
    # Everything the planar motion does work against still balances.
    assert _power_balance_error(f) < 1e-6
    for joint in ("c1", "c2", "c3"):
        u = _joint_axes_now(f)[joint]
        r = f.reactions[joint]
        assert np.abs((r.force_n * u).sum(-1)).max() < 1e-9 * np.abs(r.force_n).max()


# ----------------------------------------------------------------------------- rejections


@pytest.mark.parametrize("name", ["table-1-literal"])
def test_rejections_of_presets_are_those_of_solve(name):
    with pytest.raises(DesignError) as kin:
        solve(PRESETS[name])
    with pytest.raises(DesignError) as forces:
        solve_forces(PRESETS[name])
    assert forces.value.as_dict() == kin.value.as_dict()


@settings(max_examples=60)
@given(designs(), st.sampled_from([8, 36, 360]))
def test_rejections_are_identical_to_solve(design, samples):
    try:
        solve(design, samples)
    except DesignError as err:
        with pytest.raises(DesignError) as info:
            solve_forces(design, samples)
        assert info.value.as_dict() == err.as_dict()
        event(f"rejected: {err.reason}")
        return
    event("solved")
    f = solve_forces(design, samples)
    assert np.isfinite(f.motor_torque_n_m).all() and math.isfinite(f.summary.lift_to_weight)


@pytest.mark.parametrize("samples", [7, 100_001, 36.0, True])
def test_bad_sample_counts_are_rejected_like_solve(samples):
    with pytest.raises(DesignError) as kin:
        solve(PROTOTYPE, samples)
    with pytest.raises(DesignError) as forces:
        solve_forces(PROTOTYPE, samples)
    assert forces.value.as_dict() == kin.value.as_dict()


def test_arrays_are_read_only_and_shaped():
    f = solve_forces(PROTOTYPE, 72)
    for name, value in f.arrays().items():
        assert value.shape[0] == 72, name
        assert not value.flags.writeable, name
    for r in f.reactions.values():
        assert r.force_n.shape == r.moment_n_m.shape == r.point_mm.shape == (72, 3)
