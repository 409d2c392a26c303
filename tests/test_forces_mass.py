"""Mass properties (docs/model.md, "Forces"): the closed forms against trimesh on the part
meshes."""

from __future__ import annotations

import numpy as np
import pytest
from force_helpers import trimesh_bodies
from hypothesis import event, given, settings
from kin_helpers import designs
from mass_oracle import mesh_mass_properties

from app.forces import mass_properties
from app.forces.mass import UNIT_BALL_MOMENT, UNIT_BALL_VOLUME, batch_mass
from app.kinematics import PRESETS, DesignError
from app.kinematics.design import batch_of
from app.kinematics.geometry import build_geometry
from app.parts import layout_of

PROTOTYPE = PRESETS["paper-prototype"]


def _assert_close(mp, reference, rel=1e-9):
    for body, (mass, com, inertia) in reference.items():
        got = mp[body]
        assert got.mass_kg == pytest.approx(mass, rel=rel), body
        assert np.allclose(got.com_mm, com, rtol=0, atol=rel * 10.0), body
        scale = np.abs(inertia).max()
        assert np.allclose(got.inertia_kg_m2, inertia, rtol=0, atol=rel * scale), body


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_closed_forms_equal_trimesh_on_the_meshes(name):
    """Exact for the faceted solids, far inside the 1 % the contract allows."""
    design = PRESETS[name]
    _assert_close(mass_properties(design), trimesh_bodies(design))


@settings(max_examples=40)
@given(designs())
def test_closed_forms_equal_trimesh_for_any_design(design):
    try:
        reference = trimesh_bodies(design)
    except DesignError as err:
        with pytest.raises(DesignError) as info:
            mass_properties(design)
        assert info.value.reason == err.reason
        event(f"rejected: {err.reason}")
        return
    event("built")
    _assert_close(mass_properties(design), reference)
    _assert_close(mesh_mass_properties(design),
                  {b: (m.mass_kg, m.com_mm, m.inertia_kg_m2)
                   for b, m in mass_properties(design).items()})


def test_prototype_masses_are_those_of_printed_parts():
    mp = mass_properties(PROTOTYPE)
    # The wing alone: 30 g/m^2 over its 31.8 x 20 mm (root 4.2 mm from c3): 19.1 mg.
    assert mp["frame"].mass_kg > 19.08e-6
    assert 10e-6 < mp["crank"].mass_kg < 30e-6 and 1e-6 < mp["rod"].mass_kg < 15e-6
    for body in mp.values():
        eig = np.linalg.eigvalsh(body.inertia_kg_m2)
        assert (eig > 0).all()
        assert eig[2] <= eig[0] + eig[1] + 1e-18    # triangle inequality of a real body


def test_densities_scale_what_they_should():
    base = mass_properties(PROTOTYPE)
    dense = mass_properties(PROTOTYPE.replace(part_density_g_cm3=2 * 1.24))
    heavy_wing = mass_properties(PROTOTYPE.replace(wing_areal_density_g_m2=60.0))
    for b in ("crank", "rod"):
        assert dense[b].mass_kg == pytest.approx(2 * base[b].mass_kg)
        assert np.allclose(dense[b].com_mm, base[b].com_mm)
        assert heavy_wing[b].mass_kg == base[b].mass_kg
    wing = 30e-3 * 31.8 * 20.0 * 1e-6      # kg: 30 g/m^2 = 30e-3 kg/m^2 over 636 mm^2
    assert heavy_wing["frame"].mass_kg - base["frame"].mass_kg == pytest.approx(wing)
    assert dense["frame"].mass_kg - base["frame"].mass_kg == pytest.approx(
        base["frame"].mass_kg - wing)


def test_a_batch_equals_each_design():
    values = np.linspace(1.0, 3.0, 7)
    batch = batch_of(PROTOTYPE, crank_radius_mm=values,
                     frame_width_mm=np.linspace(0.5, 4.0, 7))
    geom, codes = build_geometry(batch)
    assert not codes.any()
    mb = batch_mass(layout_of(batch, geom), batch.part_density_g_cm3,
                    batch.wing_areal_density_g_m2)
    for i in range(7):
        one = mass_properties(PROTOTYPE.replace(crank_radius_mm=values[i],
                                                frame_width_mm=float(batch.frame_width_mm[i])))
        for b, m in mb.at(i).items():
            assert m.mass_kg == pytest.approx(one[b].mass_kg, rel=1e-12)
            assert np.allclose(m.inertia_kg_m2, one[b].inertia_kg_m2, rtol=1e-12, atol=0)


def test_no_reference_assembly_is_the_kinematic_rejection():
    bad = PROTOTYPE.replace(twist_c1_c2_deg=45.0, twist_c2_c3_deg=45.0)
    with pytest.raises(DesignError) as info:
        mass_properties(bad)
    assert info.value.reason in ("not-assemblable", "jams")


def test_the_ball_figures_are_those_of_the_drawn_icosphere():
    """The unit ball's volume and moment the masses use are trimesh's integration of the
    icosphere `app.meshes` draws balls with (so solving forces need not load trimesh)."""
    import trimesh

    from app.meshes import unit_sphere

    ball = trimesh.Trimesh(*unit_sphere(), process=False)
    assert ball.is_volume
    assert ball.volume == pytest.approx(UNIT_BALL_VOLUME, rel=1e-12)
    assert np.trace(ball.moment_inertia) / 3.0 == pytest.approx(UNIT_BALL_MOMENT, rel=1e-12)
    assert ball.volume < 4.0 / 3.0 * np.pi          # inscribed in the true unit sphere
