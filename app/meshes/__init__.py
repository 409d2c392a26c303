"""Trimesh solids of every part, in the ground frame at the reference assembly (crank angle 0).

    primitives  generic builders: unit shapes, pieces, solids (`cylinder`, `tube`, `bar`, ...)
                and `PartMesh`, one part of any mechanism
    rccc        the paper mechanism's parts (`PARTS`, `part_meshes`, `axis_segments`)
    scene       the export scene (`mechanism_scene`)

`from app.meshes import X` works for every public name of the three; a new mechanism gets a
module of its own beside `rccc`.
"""

from .primitives import (
    EZ,
    PartMesh,
    Piece,
    Solid,
    UnitShape,
    bar,
    cylinder,
    join,
    prism,
    solid_of,
    sphere,
    tube,
    unit_sphere,
)
from .rccc import (
    BODY_COLORS,
    PART_COLORS,
    PARTS,
    axis_segments,
    base_solid,
    layout,
    motor_solid,
    moving_shapes,
    moving_solid,
    part_meshes,
)
from .scene import mechanism_scene

__all__ = [
    "BODY_COLORS", "EZ", "PARTS", "PART_COLORS", "PartMesh", "Piece", "Solid", "UnitShape",
    "axis_segments", "bar", "base_solid", "cylinder", "join", "layout", "mechanism_scene",
    "motor_solid", "moving_shapes", "moving_solid", "part_meshes", "prism", "solid_of",
    "sphere", "tube", "unit_sphere",
]
