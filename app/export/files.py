"""Files a reviewer can open elsewhere: the mechanism as STL / GLB, one cycle as HTML.

`mesh_files` is the set of part files committed in the repository's meshes/ folder (and
written by `python -m app meshes`): every part alone and the whole, at the reference assembly.

The cycle as CSV and JSON comes from `app.export.report` (the one place that turns a cycle into a
document). These functions are plain `design -> bytes | str`, for the API and for the viewer's
download buttons alike (`client.send_file_download(name, data)`).

Units: STL in millimetres (the convention of slicers and CAD); GLB in metres (glTF's unit), so
both open at the right size elsewhere. Part names are those of `app.meshes.PARTS`.
"""

from __future__ import annotations

import html
import math
import re
import threading

import numpy as np
import trimesh
import viser

from ..guarded_viser import InternalServer, start_server
from ..kinematics import Cycle, Design, solve
from ..meshes import mechanism_scene, part_meshes
from .names import design_label
from .report import format_summary
from .speed_scale import legend_html, speed_colors, trail_top_m_s

#: Resolution of the crank angle of a posed export (deg): the turn is solved at 0.1 deg.
EXPORT_SAMPLES = 3600
MM_TO_M = 1e-3
#: Decimals of a mm the vertices of the mesh files are rounded to (1 nm).
MESH_FILE_DECIMALS = 6
HTML_MAX_FRAMES = 240
TRAIL_SAMPLES = 360             # the recorded tip trails are drawn from this many samples
TRAIL_WIDTH_PX = {"wing": 4.0, "lever": 2.0}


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


class TurnRecorder:
    """A private `ViserServer` (no TCP port, no client: `app.guarded_viser`) that records
    turns as HTML, one at a time.

    Started on first use, reused afterwards: every recording replaces the same named nodes,
    so nothing accumulates. Thread-safe; `close()` stops it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._server: InternalServer | None = None

    def html(self, design: Design, seconds: float = 2.0, fps: int = 30) -> str:
        """One crank turn of `design` slowed to `seconds`, as a self-contained HTML page.

        Raises:
            DesignError: the design is rejected.
            ValueError: more than `HTML_MAX_FRAMES` frames requested.
        """
        frames = max(8, round(seconds * fps))
        if frames > HTML_MAX_FRAMES:
            raise ValueError(f"at most {HTML_MAX_FRAMES} frames, got {frames}")
        cycle = solve(design, frames)
        trail = solve(design, TRAIL_SAMPLES)
        with self._lock:
            if self._server is None:
                self._server = start_server()
            page = _record_turn(self._server.viser, design, cycle, trail, seconds / frames)
        return _dress_page(page, trail)

    def close(self) -> None:
        with self._lock:
            if self._server is not None:
                self._server.stop()
                self._server = None


def cycle_html(design: Design, seconds: float = 2.0, fps: int = 30,
               recorder: TurnRecorder | None = None) -> str:
    """One crank turn as a self-contained HTML page that plays offline (viser's player).

    The turn is slowed to last `seconds` (38 Hz cannot be seen); scene units are metres.
    Without a `recorder`, a temporary one is started and stopped (about 0.1 s).

    Raises:
        DesignError: the design is rejected.
        ValueError: more than `HTML_MAX_FRAMES` frames requested.
    """
    if recorder is not None:
        return recorder.html(design, seconds, fps)
    recorder = TurnRecorder()
    try:
        return recorder.html(design, seconds, fps)
    finally:
        recorder.close()


def _record_turn(server: viser.ViserServer, design: Design, cycle: Cycle, trail: Cycle,
                 dt: float) -> str:
    parts = part_meshes(design)
    _frame_camera(server, parts)
    _add_trails(server, trail)
    bodies = {p.body for p in parts.values()} - {"ground"}
    handles = {b: server.scene.add_frame(f"/mechanism/{b}", show_axes=False) for b in bodies}
    for name, part in parts.items():
        parent = "/mechanism" if part.body == "ground" else f"/mechanism/{part.body}"
        server.scene.add_mesh_simple(
            f"{parent}/{name}", part.mesh.vertices * MM_TO_M, part.mesh.faces,
            color=part.color, opacity=part.opacity if part.opacity < 1.0 else None)
    serializer = server.get_scene_serializer()
    for k in range(cycle.samples):
        for body, handle in handles.items():
            pose = cycle.poses[body][k]
            handle.wxyz = trimesh.transformations.quaternion_from_matrix(pose)
            handle.position = pose[:3, 3] * MM_TO_M
        serializer.insert_sleep(dt)
    return serializer.as_html()


def _add_trails(server: viser.ViserServer, cycle: Cycle) -> None:
    """The tip trails of `cycle`, coloured by speed as in the viewer (metres)."""
    top = trail_top_m_s(cycle)
    for tip, points, velocity in (("wing", cycle.wing_tip_mm, cycle.wing_tip_velocity_m_s),
                                  ("lever", cycle.lever_tip_mm, cycle.lever_tip_velocity_m_s)):
        segments = np.stack([points, np.roll(points, -1, axis=0)], axis=1) * MM_TO_M
        colors = speed_colors(np.linalg.norm(velocity, axis=1), top)
        server.scene.add_line_segments(
            f"/trails/{tip}", segments, np.stack([colors, np.roll(colors, -1, axis=0)], axis=1),
            thickness=TRAIL_WIDTH_PX[tip], thickness_units="screen")


def _dress_page(page: str, cycle: Cycle) -> str:
    """The recorded page titled with the design, with its readouts and the trail legend."""
    name = design_label(cycle.design)
    title = html.escape(f"FlapLab - {name}")
    panel = (
        '<details id="flaplab-readouts" open style="position:fixed;top:8px;left:8px;'
        "z-index:1000;max-width:330px;background:rgba(255,255,255,0.92);border:1px solid #ccc;"
        'border-radius:6px;padding:4px 8px;font:11px system-ui,sans-serif">'
        f"<summary><b>{title}</b></summary>"
        f'<pre style="margin:4px 0;white-space:pre-wrap;font-size:10px">'
        f"{html.escape(format_summary(cycle, title=name))}</pre>"
        f"{legend_html(trail_top_m_s(cycle))}</details>")
    page = re.sub(r"<title>.*?</title>", f"<title>{title}</title>", page, count=1,
                  flags=re.DOTALL)
    head, sep, tail = page.rpartition("</body>")
    return head + panel + sep + tail if sep else page + panel


def _frame_camera(server: viser.ViserServer, parts: dict) -> None:
    """Point the initial camera at the mechanism from the front, a little above, z up."""
    bounds = np.array([p.mesh.bounds for p in parts.values()]) * MM_TO_M
    lo, hi = bounds[:, 0].min(axis=0), bounds[:, 1].max(axis=0)
    centre, size = (lo + hi) / 2.0, float(np.linalg.norm(hi - lo))
    server.scene.set_up_direction("+z")
    server.initial_camera.look_at = tuple(centre)
    server.initial_camera.position = tuple(centre + size * np.array([1.1, -0.5, 0.6]))
    server.initial_camera.near = size / 100.0
    server.initial_camera.far = size * 20.0
    server.initial_camera.fov = math.radians(40.0)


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
