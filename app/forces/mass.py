"""Mass properties of the crank, rod and frame (docs/model.md, "Forces"), batched over designs.

Every moving part is a few primitives placed by `app.parts` (prisms on regular polygons,
tubes, square bars, icospheres): the same primitives `app.meshes` draws. Their mass, centre of
mass and inertia have closed forms that are exact for the faceted solids (a regular K-gon's
area and polar moment, the icosphere's volume and moment once), so they equal trimesh's
integration of the part meshes to rounding (`tests/mass_oracle.py` checks it) while a
force map of 10^4 designs needs no mesh at all. The wing membrane is a plate of
`wing_areal_density_g_m2` times its area (its mesh thickness is drawing only). Overlapping
primitives each count in full, as they do for trimesh on the joined solid.

Everything is in the ground frame at the reference assembly (crank angle 0): centres of mass
in mm, inertia about the centre of mass in kg m^2, masses in kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import BODIES, Design
from ..kinematics.se3 import cross, dot
from ..parts import MOVING_PARTS, Layout, Shape, design_layout, wing_edge, wing_root_mm

G_CM3 = 1e-6        # kg/mm^3 per g/cm^3
G_M2 = 1e-9         # kg/mm^2 per g/m^2
KG_MM2 = 1e-6       # kg m^2 per kg mm^2


@dataclass(frozen=True)
class BodyMass:
    """One body: mass (kg), centre of mass (3,) mm and inertia about it (3, 3) kg m^2, in the
    ground frame at the reference assembly."""

    mass_kg: float
    com_mm: np.ndarray
    inertia_kg_m2: np.ndarray

    def as_dict(self) -> dict:
        return {"mass_kg": self.mass_kg, "com_mm": self.com_mm.tolist(),
                "inertia_kg_m2": self.inertia_kg_m2.tolist()}


@dataclass(frozen=True)
class MassBatch:
    """Mass properties of the three moving bodies of M designs.

    Attributes:
        mass_kg: body -> (M,) kg.
        com_mm: body -> (M, 3) mm.
        inertia_kg_m2: body -> (M, 3, 3) about the centre of mass.
        wing_mass_kg: (M,) the wing plate alone (part of the frame).
        wing_root_mm: (M,) distance r0 of the wing root from the c3 axis.
    """

    mass_kg: dict[str, np.ndarray]
    com_mm: dict[str, np.ndarray]
    inertia_kg_m2: dict[str, np.ndarray]
    wing_mass_kg: np.ndarray
    wing_root_mm: np.ndarray

    def at(self, i: int) -> dict[str, BodyMass]:
        """Design i as {"crank", "rod", "frame"} -> `BodyMass`."""
        return {b: BodyMass(float(self.mass_kg[b][i]), self.com_mm[b][i].copy(),
                            self.inertia_kg_m2[b][i].copy()) for b in BODIES}


def mass_properties(design: Design) -> dict[str, BodyMass]:
    """{"crank", "rod", "frame"} -> `BodyMass` of `design` (what `solve_forces` uses).

    Raises:
        DesignError: the reference assembly does not exist.
    """
    return batch_mass(design_layout(design), np.array([design.part_density_g_cm3]),
                      np.array([design.wing_areal_density_g_m2])).at(0)


def batch_mass(lay: Layout, density_g_cm3: np.ndarray, areal_g_m2: np.ndarray) -> MassBatch:
    """Mass properties of M designs from their layout (`app.parts.layout_of`).

    Primitives of one kind are integrated together (stacked on a leading axis).

    Args:
        density_g_cm3: (M,) density of the solid parts.
        areal_g_m2: (M,) mass per area of the wing.
    """
    rho = density_g_cm3 * G_CM3
    entries = [(body, shape) for name, (body, shapes) in MOVING_PARTS.items() if name != "wing"
               for shape in shapes(lay)]
    groups: dict[tuple[str, int], list[int]] = {}
    for i, (_, shape) in enumerate(entries):
        groups.setdefault((shape.kind, shape.sections), []).append(i)
    figures: list = [None] * len(entries)
    for members in groups.values():
        stacked = _primitive(_stack([entries[i][1] for i in members]), rho)
        for k, i in enumerate(members):
            figures[i] = tuple(f[k] for f in stacked)
    pieces = {b: [f for (body, _), f in zip(entries, figures) if body == b] for b in BODIES}
    wing = _plate(lay, areal_g_m2 * G_M2)
    pieces["frame"].append(wing)
    masses, coms, inertias = {}, {}, {}
    for body, parts in pieces.items():
        masses[body], coms[body], inertia_mm = _combine(parts)
        inertias[body] = inertia_mm * KG_MM2
    return MassBatch(masses, coms, inertias, wing[0], wing_root_mm(lay))


# ----------------------------------------------------------------------------- closed forms


def _stack(shapes: list[Shape]) -> Shape:
    """Primitives of one kind as one, with a leading axis P over them: (P, M, ...)."""
    m = len(shapes[0].start)
    present = [np.ones(m, bool) if s.present is None else s.present for s in shapes]
    across = None if shapes[0].across is None else np.stack([s.across for s in shapes])
    return Shape(shapes[0].kind, np.stack([s.start for s in shapes]),
                 np.stack([s.end for s in shapes]), np.stack([s.size for s in shapes]),
                 across, shapes[0].sections, np.stack(present))


def _primitive(shape: Shape, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mass (..., M) kg, centre (..., M, 3) mm, inertia about it (..., M, 3, 3) kg mm^2) of
    primitives whose arrays lead with (..., M)."""
    centre = 0.5 * (shape.start + shape.end)
    if shape.kind == "ball":
        volume, moment = _unit_ball()
        r = shape.size[..., 0]
        mass = rho * volume * r**3
        inertia = (rho * moment * r**5)[..., None, None] * np.eye(3)
    else:
        delta = shape.end - shape.start
        length = np.sqrt(dot(delta, delta))
        axis = delta / np.maximum(length, 1e-300)[..., None]
        if shape.kind == "box":
            mass, inertia = _box(shape, rho, length, axis)
        else:
            mass, inertia = _polygon_prism(shape, rho, length, axis)
    if shape.present is not None:
        mass = np.where(shape.present, mass, 0.0)
        inertia = np.where(shape.present[..., None, None], inertia, 0.0)
    return mass, centre, inertia


def _polygon_prism(shape: Shape, rho, length, axis) -> tuple[np.ndarray, np.ndarray]:
    """A round bar (or a tube: outer minus inner) on a regular polygon of `sections` sides.

    Per unit length, a K-gon of circumradius r has area K r^2 sin(2 pi/K) / 2 and polar moment
    K r^4 sin(2 pi/K) (2 + cos(2 pi/K)) / 12, the same about every axis in its plane (half).
    """
    k = shape.sections
    s, c = math.sin(2 * math.pi / k), math.cos(2 * math.pi / k)
    outer = shape.size[..., -1]
    inner = shape.size[..., 0] if shape.kind == "tube" else 0.0
    area = 0.5 * k * s * (outer**2 - inner**2)
    polar = k * s * (2 + c) / 12.0 * (outer**4 - inner**4)
    mass = rho * area * length
    along = rho * length * polar
    across = 0.5 * along + mass * length**2 / 12.0
    return mass, _axisymmetric(across, along, axis)


def _box(shape: Shape, rho, length, axis) -> tuple[np.ndarray, np.ndarray]:
    """A bar `width` along `across` (made normal to its axis), `height` across both."""
    w, h = shape.size[..., 0], shape.size[..., 1]
    mass = rho * w * h * length
    e1 = shape.across - axis * dot(shape.across, axis)[..., None]
    e1 = e1 / np.maximum(np.sqrt(dot(e1, e1)), 1e-300)[..., None]
    e2 = cross(axis, e1)
    inertia = (mass / 12.0)[..., None, None] * (
        ((h**2 + length**2)[..., None, None] * _outer(e1))
        + ((w**2 + length**2)[..., None, None] * _outer(e2))
        + ((w**2 + h**2)[..., None, None] * _outer(axis)))
    return mass, inertia


def _plate(lay: Layout, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wing: a thin plate span x chord from its leading edge along -c3 (kg, mm, kg mm^2)."""
    g = lay.geom
    root, tip = wing_edge(lay)
    span = dot(tip - root, g.lever_dir)
    chord = lay.wing_chord
    return _plate_figures(sigma, span, chord, 0.5 * (root + tip) - 0.5 * chord[:, None] * g.u3,
                          g.lever_dir, g.u3)


def _plate_figures(sigma, span, chord, centre, along, across):
    """Mass, centre, inertia of a thin rectangular plate, `span` along `along`, `chord` along
    `across` (unit vectors (M, 3) at right angles)."""
    mass = sigma * span * chord
    normal = cross(along, across)
    inertia = (mass / 12.0)[:, None, None] * (
        (chord**2)[:, None, None] * _outer(along) + (span**2)[:, None, None] * _outer(across)
        + (span**2 + chord**2)[:, None, None] * _outer(normal))
    return mass, centre, inertia


def _axisymmetric(across: np.ndarray, along: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Inertia (..., 3, 3) with moment `along` about the unit axis (..., 3), `across` normal
    to it."""
    aa = _outer(axis)
    return across[..., None, None] * (np.eye(3) - aa) + along[..., None, None] * aa


def _outer(v: np.ndarray) -> np.ndarray:
    return v[..., :, None] * v[..., None, :]


def _combine(parts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One body from pieces (mass (M,), centre (M, 3), inertia about it (M, 3, 3)): total
    mass, centre of mass, inertia about it (parallel axes)."""
    m = np.stack([p[0] for p in parts])
    c = np.stack([p[1] for p in parts])
    mass = m.sum(axis=0)
    com = (m[..., None] * c).sum(axis=0) / np.where(mass > 0, mass, 1.0)[:, None]
    d = c - com
    shift = dot(d, d)[..., None, None] * np.eye(3) - _outer(d)
    inertia = (np.stack([p[2] for p in parts]) + m[..., None, None] * shift).sum(axis=0)
    return mass, com, inertia


#: Volume and moment of inertia (about any axis through its centre, unit density) of the
#: icosphere of radius 1 that `app.meshes` draws balls with (trimesh's icosphere, subdivisions
#: 2): kept as numbers so solving forces does not load trimesh; tests/test_forces_mass.py
#: checks them against trimesh's integration of `app.meshes.unit_sphere()`.
UNIT_BALL_VOLUME = 4.047044679978849
UNIT_BALL_MOMENT = 1.5821694678278224


def _unit_ball() -> tuple[float, float]:
    return UNIT_BALL_VOLUME, UNIT_BALL_MOMENT
