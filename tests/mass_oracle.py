"""A test oracle (not product code): the mass properties of the three bodies by trimesh's
integration of the part meshes, the check of the closed forms in `app.forces.mass`."""

from __future__ import annotations

import numpy as np

from app.forces.mass import G_CM3, G_M2, KG_MM2, BodyMass, _combine, _plate_figures
from app.kinematics import BODIES, Design
from app.kinematics.geometry import reference_geometry
from app.meshes import part_meshes


def mesh_mass_properties(design: Design) -> dict[str, BodyMass]:
    """The same figures by trimesh's integration of the part meshes (`app.meshes`) and the
    wing as a plate measured off its mesh: the check of the closed forms (slower)."""
    rho = design.part_density_g_cm3 * G_CM3
    pieces: dict[str, list] = {b: [] for b in BODIES}
    for name, part in part_meshes(design).items():
        if part.body == "ground":
            continue
        if name == "wing":
            pieces["frame"].append(_plate_of_mesh(design, part.mesh.vertices))
            continue
        mesh = part.mesh
        mesh.density = rho
        props = mesh.mass_properties
        pieces[part.body].append((np.array([props.mass]), np.asarray(props.center_mass)[None],
                                  np.asarray(props.inertia)[None]))
    out = {}
    for body, parts in pieces.items():
        m, c, inertia = _combine(parts)
        out[body] = BodyMass(float(m[0]), c[0], inertia[0] * KG_MM2)
    return out


def _plate_of_mesh(design: Design, vertices: np.ndarray):
    """The wing plate measured off the wing mesh (V, 3): its extent along the span and c3."""
    g = reference_geometry(design)
    span, chord = np.ptp(vertices @ g.lever_dir), np.ptp(vertices @ g.u3)
    return _plate_figures(np.array([design.wing_areal_density_g_m2 * G_M2]), np.array([span]),
                          np.array([chord]), vertices.mean(axis=0)[None], g.lever_dir[None],
                          g.u3[None])
