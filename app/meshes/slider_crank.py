"""The slider-crank's parts: crank, connecting rod, slider, the slotted lever with the
wing, the slide's guide.

Sized from the solved cycle at crank angle 0 (`app.kinematics.mechanisms.slider_crank`).
"""

from __future__ import annotations

import numpy as np

from ..kinematics.mechanisms import MechanismCycle
from .linkage import COLORS, EZ, at_z, block, ground_pin, link, wing_parts
from .primitives import PartMesh, bar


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
        "crank_bearing": ground_pin((0, 0), 0.0),
        "hinge_bearing": ground_pin(pivot, 2.0),
        "slide_guide": PartMesh("ground", bar(0.4, 0.6, at_z((lo, e - 0.9), 1.5),
                                              at_z((hi, e - 0.9), 1.5), EZ), COLORS["ground"]),
    }
