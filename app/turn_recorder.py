"""One crank turn as a self-contained HTML page that plays offline (viser's player).

`TurnRecorder` owns a private `ViserServer` (no TCP port, no client: `app.guarded_viser`) and
records turns on it one at a time; `cycle_html` is the one-off form. This module sits below
both faces (the viewer's download button and the API's cycle.html use it) and is the one
document maker that imports viser, so `app.export` and the CLI's solve do not.

Scene units are metres, like the GLB export.
"""

from __future__ import annotations

import html
import math
import re
import threading

import numpy as np
import trimesh
import viser

from .export.files import MM_TO_M
from .export.names import design_label
from .export.report import format_summary
from .export.speed_scale import legend_html, speed_colors, trail_top_m_s
from .guarded_viser import InternalServer, start_server
from .kinematics import Cycle, Design, solve
from .meshes import part_meshes

HTML_MAX_FRAMES = 240
TRAIL_SAMPLES = 360             # the recorded tip trails are drawn from this many samples
TRAIL_WIDTH_PX = {"wing": 4.0, "lever": 2.0}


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
    Without a `recorder`, a temporary one is started and stopped.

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
