"""The export scene: the mechanism as one trimesh.Scene, one named node per part (STL/GLB)."""

from __future__ import annotations

import numpy as np
import trimesh

from ..kinematics import Cycle, Design
from .rccc import part_meshes


def mechanism_scene(design: Design, cycle: Cycle | None = None,
                    sample: int = 0) -> trimesh.Scene:
    """The mechanism posed at `cycle` sample `sample`, one named node per part (for STL/GLB);
    without a cycle, as built: the reference assembly (crank angle 0), every transform exactly
    the identity.

    Raises:
        IndexError: `sample` is outside 0..cycle.samples-1.
    """
    if cycle is not None and not -cycle.samples <= sample < cycle.samples:
        raise IndexError(f"sample {sample} outside 0..{cycle.samples - 1}")
    scene = trimesh.Scene()
    for name, part in part_meshes(design).items():
        mesh = part.mesh.copy()
        mesh.visual.face_colors = (*part.color, round(255 * part.opacity))
        moves = cycle is not None and part.body != "ground"
        pose = cycle.poses[part.body][sample] if moves else np.eye(4)
        scene.add_geometry(mesh, node_name=name, geom_name=name, transform=pose)
    return scene
