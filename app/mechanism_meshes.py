"""Trimesh solids of the planar mechanisms' parts, in the ground frame at crank angle 0.

One small builder per mechanism (`four_bar_parts`, `scotch_yoke_parts`, `slider_crank_parts`,
`slotted_lever_parts`), each `cycle -> {part name: PartMesh}` with the body it rides on (a key
of `cycle.poses`, or "ground"): applying that body's pose moves the part, as for the R-C-C-C.
The links lie in layers above the crank plane (crank, then each link 1 mm higher), pins
are cylinders along z, and every output body carries the same wing: a hinge shaft up to the
leading edge's height, a spar to the wing root and the 36 x 20 mm plate (its mass is the
plate's areal density, its thickness drawing only). Sized from the design: a slider changes
only where pieces go and how long they are. (Moves to app/meshes/<mechanism>.py once the
meshes package lands.)
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .kinematics import Design
from .kinematics.mechanisms import MechanismCycle
from .kinematics.mechanisms.common import WING_Z_MM
from .meshes import PartMesh, bar, cylinder, join
from .parts import design_layout, wing_root_mm

LINK_W, LINK_H = 1.0, 0.8        # mm: width and height of a link's bar
PIN_R = 0.35                     # mm
WING_THICKNESS = 0.2
COLORS = {
    "crank": (236, 138, 36), "link": (46, 112, 222), "slider": (142, 68, 173),
    "output": (34, 160, 84), "wing": (150, 196, 232), "ground": (118, 124, 134),
}
EZ = np.array([0.0, 0.0, 1.0])


def _p(xy, z: float) -> np.ndarray:
    return np.array([float(xy[0]), float(xy[1]), z])


def link(a, b, z: float, width: float = LINK_W):
    """A bar in the plane z from a to b (2,), with a pin at each end."""
    start, end = _p(a, z), _p(b, z)
    across = np.cross(EZ, end - start)
    across = across / (np.linalg.norm(across) or 1.0)
    return join([bar(width, LINK_H, start, end, across),
                 cylinder(PIN_R, start - 0.5 * EZ, start + 0.5 * EZ),
                 cylinder(PIN_R, end - 0.5 * EZ, end + 0.5 * EZ)])


def block(centre, direction, z: float, length: float = 2.0, width: float = 1.4):
    """A slide block of `length` along `direction` (2,) at `centre`."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    c = np.asarray(centre, float)
    start, end = _p(c - 0.5 * length * d, z), _p(c + 0.5 * length * d, z)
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
    shaft = join([cylinder(0.5, _p(hinge, z_lever - 0.6), _p(hinge, top)),
                  bar(LINK_W, LINK_H, _p(hinge, top), _p(root, top),
                      np.cross(EZ, _p(along, 0.0)))])
    centre = top - 0.5 * d.wing_chord_mm
    plate = bar(d.wing_chord_mm, WING_THICKNESS, _p(root, centre), _p(tip, centre), EZ)
    return {"wing_mount": PartMesh(cycle.output, shaft, COLORS["output"]),
            "wing": PartMesh(cycle.output, plate, COLORS["wing"], 0.6)}


def _ground_pin(xy, z_top: float) -> PartMesh:
    return PartMesh("ground", cylinder(0.6, _p(xy, -1.0), _p(xy, z_top)), COLORS["ground"])


def four_bar_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    d = cycle.design
    b = np.array([d.crank_mm, 0.0])
    hinge = np.array([d.ground_mm, 0.0])
    c = hinge + d.rocker_mm * np.array([math.cos(cycle.tracks["rocker"].angle[0]),
                                        math.sin(cycle.tracks["rocker"].angle[0])])
    return {
        "crank": PartMesh("crank", link((0, 0), b, 0.5), COLORS["crank"]),
        "coupler": PartMesh("coupler", link(b, c, 1.5), COLORS["link"]),
        "rocker": PartMesh("rocker", link(hinge, c, 2.5), COLORS["output"]),
        **wing_parts(cycle, 2.5),
        "crank_bearing": _ground_pin((0, 0), 0.0),
        "hinge_bearing": _ground_pin(hinge, 2.0),
    }


def scotch_yoke_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    d = cycle.design
    r, arm = d.crank_radius_mm, d.lever_arm_mm
    reach = math.hypot(arm, r) + 0.8
    yoke = join([block((0.0, 0.0), (1.0, 0.0), 1.5, length=2 * r + 1.6, width=0.8),
                 cylinder(PIN_R, _p((0, 0), 1.0), _p((0, 0), 3.0))])
    return {
        "crank": PartMesh("crank", link((0, 0), (r, 0), 0.5), COLORS["crank"]),
        "yoke": PartMesh("yoke", yoke, COLORS["slider"]),
        "lever": PartMesh("lever", link((-arm, 0.0), (-arm + reach, 0.0), 2.5),
                          COLORS["output"]),
        **wing_parts(cycle, 2.5),
        "crank_bearing": _ground_pin((0, 0), 0.0),
        "hinge_bearing": _ground_pin((-arm, 0.0), 2.0),
        "yoke_guide": PartMesh("ground", join([
            bar(0.6, 1.0, _p((-r - 1.2, -r - 1.5), 1.5), _p((-r - 1.2, r + 1.5), 1.5),
                np.array([1.0, 0.0, 0.0])),
            bar(0.6, 1.0, _p((r + 1.2, -r - 1.5), 1.5), _p((r + 1.2, r + 1.5), 1.5),
                np.array([1.0, 0.0, 0.0]))]), COLORS["ground"]),
    }


def slider_crank_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    d = cycle.design
    a, e = d.crank_radius_mm, d.offset_mm
    b = np.array([a, 0.0])
    s = cycle.tracks["slider"].point[0]
    pivot = cycle.hinge_mm[:2]
    lever_end = s + 0.8 * (s - pivot) / np.linalg.norm(s - pivot)
    travel = np.ptp(cycle.tracks["slider"].point[:, 0])
    lo, hi = s[0] - travel - 2.0, s[0] + travel + 2.0
    return {
        "crank": PartMesh("crank", link((0, 0), b, 0.5), COLORS["crank"]),
        "rod": PartMesh("rod", link(b, s, 1.5), COLORS["link"]),
        "slider": PartMesh("slider", block(s, (1.0, 0.0), 1.5), COLORS["slider"]),
        "lever": PartMesh("lever", link(pivot, lever_end, 2.5), COLORS["output"]),
        **wing_parts(cycle, 2.5),
        "crank_bearing": _ground_pin((0, 0), 0.0),
        "hinge_bearing": _ground_pin(pivot, 2.0),
        "slide_guide": PartMesh("ground", bar(0.4, 0.6, _p((lo, e - 0.9), 1.5),
                                              _p((hi, e - 0.9), 1.5), EZ), COLORS["ground"]),
    }


def slotted_lever_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    d = cycle.design
    a, dist = d.crank_radius_mm, d.pivot_distance_mm
    b = np.array([a, 0.0])
    angle = cycle.tracks["lever"].angle[0]
    along = np.array([math.cos(angle), math.sin(angle)])
    hinge = np.array([dist, 0.0])
    end = hinge + (dist + a + 0.8) * along
    return {
        "crank": PartMesh("crank", link((0, 0), b, 0.5), COLORS["crank"]),
        "block": PartMesh("block", block(b, along, 1.5, length=1.6, width=1.0),
                          COLORS["slider"]),
        "lever": PartMesh("lever", link(hinge, end, 2.5), COLORS["output"]),
        **wing_parts(cycle, 2.5),
        "crank_bearing": _ground_pin((0, 0), 0.0),
        "hinge_bearing": _ground_pin(hinge, 2.0),
    }


BUILDERS = {
    "four-bar": four_bar_parts, "scotch-yoke": scotch_yoke_parts,
    "slider-crank": slider_crank_parts, "slotted-lever": slotted_lever_parts,
}


def mechanism_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    """The parts of a solved planar mechanism at crank angle 0."""
    return BUILDERS[cycle.mechanism](cycle)
