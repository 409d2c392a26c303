"""What the planar mechanisms' parts share: links with their pins, slide blocks, ground pins
and the one wing every output body carries, in the ground frame at crank angle 0.

A part is a `PartMesh` on the body it rides on (a key of `cycle.poses`, or "ground"): applying
that body's pose moves it, as for the R-C-C-C. Links lie in layers above the crank plane
(crank, then each link 1 mm higher), pins are cylinders along z, and every output body carries
the same wing: a hinge shaft up to the leading edge's height, a spar to the wing root and the
36 x 20 mm plate (its mass is the plate's areal density, its thickness drawing only).
"""

from __future__ import annotations

import functools

import numpy as np

from ..kinematics import Design
from ..kinematics.mechanisms import MechanismCycle
from ..kinematics.mechanisms.common import WING_Z_MM
from ..parts import design_layout, wing_root_mm
from .primitives import PartMesh, bar, cylinder, join

LINK_W, LINK_H = 1.0, 0.8        # mm: width and height of a link's bar
PIN_R = 0.35                     # mm
WING_THICKNESS = 0.2
COLORS = {
    "crank": (236, 138, 36), "link": (46, 112, 222), "slider": (142, 68, 173),
    "output": (34, 160, 84), "wing": (150, 196, 232), "ground": (118, 124, 134),
}
EZ = np.array([0.0, 0.0, 1.0])



def at_z(xy, z: float) -> np.ndarray:
    return np.array([float(xy[0]), float(xy[1]), z])


def link(a, b, z: float, width: float = LINK_W):
    """A bar in the plane z from a to b (2,), with a pin at each end."""
    start, end = at_z(a, z), at_z(b, z)
    across = np.cross(EZ, end - start)
    across = across / (np.linalg.norm(across) or 1.0)
    return join([bar(width, LINK_H, start, end, across),
                 cylinder(PIN_R, start - 0.5 * EZ, start + 0.5 * EZ),
                 cylinder(PIN_R, end - 0.5 * EZ, end + 0.5 * EZ)])


def block(centre, direction, z: float, length: float = 2.0, width: float = 1.4):
    """A slide block of `length` along `direction` (2,) at `centre`."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    c = np.asarray(centre, float)
    start, end = at_z(c - 0.5 * length * d, z), at_z(c + 0.5 * length * d, z)
    return bar(width, 1.0, start, end, np.cross(EZ, end - start) / length)


@functools.cache
def prototype_wing_root_mm() -> float:
    """The R-C-C-C prototype's wing root radius: every mechanism carries that same wing."""
    return float(wing_root_mm(design_layout(Design()))[0])


def wing_parts(cycle: MechanismCycle, z_lever: float) -> dict[str, PartMesh]:
    """The output body's hinge shaft and spar, and the wing plate, all on `cycle.output`."""
    d = cycle.design
    hinge, along = cycle.hinge_mm[:2], cycle.wing_dir0[:2]
    root, tip = hinge + prototype_wing_root_mm() * along, hinge + d.wing_span_mm * along
    top = WING_Z_MM
    shaft = join([cylinder(0.5, at_z(hinge, z_lever - 0.6), at_z(hinge, top)),
                  bar(LINK_W, LINK_H, at_z(hinge, top), at_z(root, top),
                      np.cross(EZ, at_z(along, 0.0)))])
    centre = top - 0.5 * d.wing_chord_mm
    plate = bar(d.wing_chord_mm, WING_THICKNESS, at_z(root, centre), at_z(tip, centre), EZ)
    return {"wing_mount": PartMesh(cycle.output, shaft, COLORS["output"]),
            "wing": PartMesh(cycle.output, plate, COLORS["wing"], 0.6)}


def ground_pin(xy, z_top: float) -> PartMesh:
    return PartMesh("ground", cylinder(0.6, at_z(xy, -1.0), at_z(xy, z_top)), COLORS["ground"])
