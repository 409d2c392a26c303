"""The slotted lever's parts: crank, the slide block on its pin, the lever with the wing.

Sized from the solved cycle at crank angle 0 (`app.kinematics.mechanisms.slotted_lever`).
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics.mechanisms import MechanismCycle
from .linkage import COLORS, block, ground_pin, link, wing_parts
from .primitives import PartMesh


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
        "crank_bearing": ground_pin((0, 0), 0.0),
        "hinge_bearing": ground_pin(hinge, 2.0),
    }
