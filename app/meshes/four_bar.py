"""The four-bar crank-rocker's parts: crank, coupler and rocker, with the wing on the rocker.

Sized from the solved cycle at crank angle 0 (`app.kinematics.mechanisms.four_bar`).
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics.mechanisms import MechanismCycle
from .linkage import COLORS, ground_pin, link, wing_parts
from .primitives import PartMesh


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
        "crank_bearing": ground_pin((0, 0), 0.0),
        "hinge_bearing": ground_pin(hinge, 2.0),
    }
