"""Force maps: every cell is `solve_forces` of its design; the kinematic layers are `sweep`'s."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.forces import solve_forces
from app.forces.sweep import FORCE_QUANTITIES, ForceMap, force_sweep
from app.kinematics import PRESETS, DesignError
from app.kinematics.design import numeric_names, parameter_range
from app.kinematics.sweep import sweep

PROTOTYPE = PRESETS["paper-prototype"]


def _summary_figures(design, samples):
    s = solve_forces(design, samples).summary
    return {"lift_to_weight": s.lift_to_weight,
            "motor_torque_peak_mn_m": s.motor_torque_peak_mn_m,
            "motor_power_mean_mw": s.motor_power_mean_mw}


def _check_every_cell(m: ForceMap):
    for j, y in enumerate(m.y_values):
        for i, x in enumerate(m.x_values):
            design = m.base.replace(**{m.x_param: float(x), m.y_param: float(y)}) \
                if _valid(m, x, y) else None
            try:
                if design is None:
                    raise DesignError("invalid-parameter", "out of range")
                expected = _summary_figures(design, m.samples)
            except DesignError as err:
                assert m.reason[j, i] == err.reason
                for name in FORCE_QUANTITIES:
                    assert np.isnan(getattr(m, name)[j, i])
                continue
            assert m.reason[j, i] == ""
            for name, value in expected.items():
                assert getattr(m, name)[j, i] == pytest.approx(value, rel=1e-9, abs=1e-15), \
                    (name, x, y)


def _valid(m, x, y) -> bool:
    try:
        m.base.replace(**{m.x_param: float(x), m.y_param: float(y)})
    except DesignError:
        return False
    return True


def test_every_cell_of_a_map_is_solve_forces_of_its_design():
    m = force_sweep(PROTOTYPE, "crank_radius_mm", np.linspace(0.5, 4.5, 7), "rod_length_mm",
                    np.linspace(3.0, 20.0, 6), samples=36)
    assert {r for r in m.reason.ravel()} > {""}          # some cells are rejected...
    assert (m.reason == "").sum() >= 10                  # ...and many are not
    _check_every_cell(m)


def test_force_map_of_mass_and_frequency():
    m = force_sweep(PROTOTYPE, "crank_hz", np.linspace(10, 100, 5), "wing_areal_density_g_m2",
                    np.array([5.0, 30.0, 200.0]), samples=24)
    _check_every_cell(m)
    # Lift grows as the square of the frequency, whatever the wing's mass.
    lw = m.lift_to_weight
    assert np.allclose(lw[:, -1] / lw[:, 0], (100 / 10) ** 2)
    # Heavier wing: more inertial torque at the same lift.
    assert (np.diff(m.motor_torque_peak_mn_m, axis=0) > 0).all()


def test_kinematic_layers_are_those_of_sweep():
    args = ("hinge_offset_mm", np.linspace(0, 4, 5), "c2_offset_mm", np.linspace(-2, 4, 4))
    m, k = force_sweep(PROTOTYPE, *args), sweep(PROTOTYPE, *args)
    assert np.array_equal(m.reason, k.reason)
    for name in ("flap_pp_deg", "wing_tip_speed_max_m_s"):
        assert np.allclose(getattr(m, name), getattr(k, name), rtol=1e-12, equal_nan=True)
    body = m.as_dict()
    assert set(FORCE_QUANTITIES) <= set(body) and body["samples"] == m.samples
    assert len(body["lift_to_weight"]) == 4 and len(body["lift_to_weight"][0]) == 5


@settings(max_examples=8)
@given(st.sampled_from(numeric_names()), st.sampled_from(numeric_names()))
def test_any_two_parameters_map_cell_by_cell(x_param, y_param):
    if x_param == y_param:
        with pytest.raises(DesignError):
            force_sweep(PROTOTYPE, x_param, [1.0], y_param, [1.0])
        return
    xr, yr = parameter_range(x_param), parameter_range(y_param)
    m = force_sweep(PROTOTYPE, x_param, np.linspace(xr.min, xr.max, 3), y_param,
                    np.linspace(yr.min, yr.max, 3), samples=16)
    _check_every_cell(m)


def test_grid_bounds_are_those_of_sweep():
    for bad in (dict(x_param="nope"), dict(samples=4), dict(y_values=[np.nan])):
        args = dict(x_param="crank_hz", x_values=[10.0], y_param="crank_radius_mm",
                    y_values=[1.0], samples=36) | bad
        with pytest.raises(DesignError) as forces:
            force_sweep(PROTOTYPE, **args)
        with pytest.raises(DesignError) as kin:
            sweep(PROTOTYPE, **args)
        assert forces.value.as_dict() == kin.value.as_dict()
