"""The Scotch yoke's parts: crank, the yoke with its slot and pin, the slotted lever with
the wing, the yoke's guide.

Sized from the solved cycle at crank angle 0 (`app.kinematics.mechanisms.scotch_yoke`).
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics.mechanisms import MechanismCycle
from .linkage import COLORS, PIN_R, at_z, block, ground_pin, link, wing_parts
from .primitives import PartMesh, bar, cylinder, join


def scotch_yoke_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    d = cycle.design
    r, arm = d.crank_radius_mm, d.lever_arm_mm
    reach = math.hypot(arm, r) + 0.8
    yoke = join([block((0.0, 0.0), (1.0, 0.0), 1.5, length=2 * r + 1.6, width=0.8),
                 cylinder(PIN_R, at_z((0, 0), 1.0), at_z((0, 0), 3.0))])
    return {
        "crank": PartMesh("crank", link((0, 0), (r, 0), 0.5), COLORS["crank"]),
        "yoke": PartMesh("yoke", yoke, COLORS["slider"]),
        "lever": PartMesh("lever", link((-arm, 0.0), (-arm + reach, 0.0), 2.5),
                          COLORS["output"]),
        **wing_parts(cycle, 2.5),
        "crank_bearing": ground_pin((0, 0), 0.0),
        "hinge_bearing": ground_pin((-arm, 0.0), 2.0),
        "yoke_guide": PartMesh("ground", join([
            bar(0.6, 1.0, at_z((-r - 1.2, -r - 1.5), 1.5), at_z((-r - 1.2, r + 1.5), 1.5),
                np.array([1.0, 0.0, 0.0])),
            bar(0.6, 1.0, at_z((r + 1.2, -r - 1.5), 1.5), at_z((r + 1.2, r + 1.5), 1.5),
                np.array([1.0, 0.0, 0.0]))]), COLORS["ground"]),
    }
