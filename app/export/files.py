"""Files a reviewer can open elsewhere: the mechanism as STL / GLB.

`mesh_files` is the set of part files committed in the repository's meshes/ folder (and
written by `python -m app meshes`): every part alone and the whole, at the reference assembly.

The cycle as CSV and JSON comes from `app.export.report` (the one place that turns a cycle into a
document), one turn as offline HTML from `app.turn_recorder` (it owns a viser server, so these
documents do not import viser). These functions are plain `design -> bytes`, for the API and for
the viewer's download buttons alike (`client.send_file_download(name, data)`).

Units: STL in millimetres (the convention of slicers and CAD); GLB in metres (glTF's unit), so
both open at the right size elsewhere. Part names are those of `app.meshes.PARTS`.
"""

from __future__ import annotations

import re

import numpy as np
import trimesh

from ..kinematics import Design, solve
from ..meshes import mechanism_scene

#: Resolution of the crank angle of a posed export (deg): the turn is solved at 0.1 deg.
EXPORT_SAMPLES = 3600
MM_TO_M = 1e-3
#: Decimals of a mm the vertices of the mesh files are rounded to (1 nm).
MESH_FILE_DECIMALS = 6


def sample_at(crank_deg: float, samples: int = EXPORT_SAMPLES) -> int:
    """Index of the sample nearest `crank_deg` in a turn of `samples` (angle taken mod 360)."""
    return round((crank_deg % 360.0) * samples / 360.0) % samples


def posed_scene(design: Design, crank_deg: float) -> tuple[trimesh.Scene, float]:
    """The mechanism at the sample nearest `crank_deg`, and that sample's exact angle (deg).

    Raises:
        DesignError: the design is rejected.
    """
    cycle = solve(design, EXPORT_SAMPLES)
    k = sample_at(crank_deg)
    return mechanism_scene(design, cycle, k), float(cycle.crank_deg[k])


def mechanism_stl(design: Design, crank_deg: float = 0.0) -> bytes:
    """ASCII STL, one `solid <part>` per part (the only way STL names parts), in mm."""
    scene, _ = posed_scene(design, crank_deg)
    return scene_stl(scene)


def scene_stl(scene: trimesh.Scene) -> bytes:
    """Every geometry node of `scene`, in world coordinates, as one named ASCII `solid`."""
    blocks = []
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        mesh = scene.geometry[geom_name].copy()
        mesh.apply_transform(transform)
        blocks.append(_solid(_stl_name(node), mesh))
    return "".join(blocks).encode("ascii")


def mechanism_glb(design: Design, crank_deg: float = 0.0) -> bytes:
    """Binary glTF of the posed mechanism, one named node and mesh per part, in metres."""
    scene, _ = posed_scene(design, crank_deg)
    return scene_glb(scene)


def scene_glb(scene: trimesh.Scene) -> bytes:
    """Binary glTF of a scene in mm, written in metres (glTF's unit)."""
    return scene.scaled(MM_TO_M).export(file_type="glb")


def mesh_files(design: Design) -> dict[str, bytes]:
    """Every part of `design` and the whole mechanism as files, by file name.

    `<part>.stl` (binary STL, mm; the file name names the part) and `<part>.glb` (m, coloured)
    for each part of `app.meshes.PARTS`; `mechanism.stl` (ASCII STL, one named solid per part,
    mm) and `mechanism.glb` (m, one named node per part) for the whole. All at the reference
    assembly (crank angle 0), in the ground frame, so the parts import in place. Vertices are
    rounded to `MESH_FILE_DECIMALS` decimals of a mm, so the bytes are the same on every machine
    even where the last bits of the trigonometry differ.

    Raises:
        DesignError: the design is rejected.
    """
    solve(design)   # a rejected design has no parts to print
    scene = mechanism_scene(design)
    for mesh in scene.geometry.values():
        mesh.vertices = np.round(mesh.vertices, MESH_FILE_DECIMALS)
    files = {}
    for name, mesh in scene.geometry.items():
        alone = trimesh.Scene()
        alone.add_geometry(mesh, node_name=name, geom_name=name)
        files[f"{name}.stl"] = mesh.export(file_type="stl")
        files[f"{name}.glb"] = scene_glb(alone)
    files["mechanism.stl"] = scene_stl(scene)
    files["mechanism.glb"] = scene_glb(scene)
    return files


def _stl_name(name: str) -> str:
    """A part name STL readers keep: ASCII without spaces, and no keyword of the format
    (readers such as trimesh's split the text on them, whatever their case)."""
    clean = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    for word in ("solid", "facet", "vertex", "normal", "loop"):
        clean = re.sub(word, word[0] + "_" + word[1:], clean, flags=re.IGNORECASE)
    return clean or "part"


def _solid(name: str, mesh: trimesh.Trimesh) -> str:
    facets = np.concatenate([mesh.face_normals[:, None, :], mesh.triangles], axis=1)
    lines = [f"solid {name}\n"]
    for n, a, b, c in facets:
        lines.append(
            f"facet normal {n[0]:.7g} {n[1]:.7g} {n[2]:.7g}\nouter loop\n"
            f"vertex {a[0]:.9g} {a[1]:.9g} {a[2]:.9g}\nvertex {b[0]:.9g} {b[1]:.9g} {b[2]:.9g}\n"
            f"vertex {c[0]:.9g} {c[1]:.9g} {c[2]:.9g}\nendloop\nendfacet\n")
    lines.append("endsolid\n")   # bare, as trimesh writes it: a name here is read as a solid
    return "".join(lines)
