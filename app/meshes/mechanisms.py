"""The planar mechanisms' parts by registry name: `mechanism_parts(cycle)` -> {part: PartMesh}."""

from __future__ import annotations

from ..kinematics.mechanisms import MechanismCycle
from .four_bar import four_bar_parts
from .linkage import prototype_wing_root_mm
from .primitives import PartMesh
from .scotch_yoke import scotch_yoke_parts
from .slider_crank import slider_crank_parts
from .slotted_lever import slotted_lever_parts

BUILDERS = {
    "four-bar": four_bar_parts, "scotch-yoke": scotch_yoke_parts,
    "slider-crank": slider_crank_parts, "slotted-lever": slotted_lever_parts,
}


def mechanism_parts(cycle: MechanismCycle) -> dict[str, PartMesh]:
    """The parts of a solved planar mechanism at crank angle 0."""
    return BUILDERS[cycle.mechanism](cycle)


__all__ = ["BUILDERS", "mechanism_parts", "prototype_wing_root_mm"]
