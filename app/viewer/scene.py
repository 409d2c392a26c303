"""The 3D scene: every node added once; per frame only the three moving bodies get a pose.

Scene tree (mm, z up = the crank axis):
    /mechanism/<body>/<part>/<shape>  the part's primitives of one unit shape (`app.meshes`),
                                   one batched mesh per (part, shape), one instance per piece,
                                   placed at the reference assembly. A geometry change moves
                                   and scales the instances; the shapes are sent once.
    /mechanism/<body>/axis_<joint> joint axis lines and labels, riding on the body they move with
    /mechanism/frame/<tip>_marker  a ball at each tip (the frame carries it along the trail)
    /trails/<tip>                  tip paths over one cycle, coloured by speed
    /trails/reference_<tip>        the pinned reference's tip paths: faint see-through grey tubes
                                   (a mesh: translucent, so it never hides the current trail)
"""

from __future__ import annotations

import functools
import threading
from typing import NamedTuple

import numpy as np
import viser
import viser.transforms as tf

from .. import compat
from ..export.speed_scale import speed_colors, trail_top_m_s
from ..kinematics import BODIES, Cycle, Design
from ..meshes import PartMesh, UnitShape, axis_segments, part_meshes
from .updates import assign_array, same_array

AXIS_COLORS = {"crank": (30, 30, 30), "c1": (200, 50, 150), "c2": (0, 140, 170),
               "c3": (150, 90, 20)}
AXIS_BODY = {"crank": "ground", "c1": "crank", "c2": "rod", "c3": "ground"}
AXIS_TEXT = {"crank": "crank axis (R)", "c1": "c1 (C)", "c2": "c2 (C)", "c3": "c3 hinge (C)"}
TIPS = {"wing": ("wing_tip_mm", "wing_tip_velocity_m_s", 4.0, 0.8),
        "lever": ("lever_tip_mm", "lever_tip_velocity_m_s", 2.0, 0.55)}
MARKER_COLOR = (214, 30, 40)
GHOST_COLOR = (150, 150, 160)
GHOST_OPACITY = 0.35            # see-through, so the current trail shows inside it
GHOST_RADIUS_MM = {"wing": 0.35, "lever": 0.25}
GHOST_SIDES = 6
TRAIL_SEGMENTS = 180          # at most this many segments per trail (see trail_samples)


def pose_table(cycle: Cycle) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """body -> (wxyz (N, 4), position (N, 3) mm) of every moving body over the cycle."""
    T = np.stack([cycle.poses[body] for body in BODIES])      # one conversion for all bodies
    wxyz = tf.SO3.from_matrix(T[..., :3, :3]).wxyz
    return {body: (wxyz[i], np.ascontiguousarray(T[i, :, :3, 3]))
            for i, body in enumerate(BODIES)}


class Instances(NamedTuple):
    """The pieces of one part that share one unit shape, as batched-mesh instances.

    Attributes:
        shape: the unit shape.
        wxyzs: (N, 4) orientations; positions: (N, 3) mm; scales: (N, 3), per piece.
    """

    shape: UnitShape
    wxyzs: np.ndarray
    positions: np.ndarray
    scales: np.ndarray


PLACED_CACHE = 64           # designs whose placed parts are kept (a drag back and forth)


@functools.lru_cache(maxsize=PLACED_CACHE)
def placed_parts(design: Design) -> tuple[dict[str, PartMesh], dict[tuple[str, str], Instances]]:
    """(part meshes, their instances) of `design`, kept for the last `PLACED_CACHE` designs
    (a dragged slider goes back over the same values; every user of a design's parts in the
    viewer asks here). Treat both as read-only."""
    parts = part_meshes(design)
    return parts, part_instances(parts)


@functools.lru_cache(maxsize=PLACED_CACHE)
def joint_segments(design: Design) -> dict[str, tuple]:
    """The joint axis lines of `design` (`app.meshes.axis_segments`), kept like its parts."""
    return axis_segments(design)


def part_instances(parts: dict[str, PartMesh]) -> dict[tuple[str, str], Instances]:
    """(part name, shape key) -> that part's pieces of that shape, in the part's order."""
    pieces = [(name, piece) for name, part in parts.items() for piece in part.solid.pieces]
    wxyz = tf.SO3.from_matrix(np.stack([p.rotation for _, p in pieces])).wxyz   # one call
    groups: dict[tuple[str, str], list[int]] = {}
    for i, (name, piece) in enumerate(pieces):
        groups.setdefault((name, piece.shape.key), []).append(i)
    return {key: Instances(pieces[idx[0]][1].shape, wxyz[idx],
                           np.array([pieces[i][1].position for i in idx]),
                           np.array([pieces[i][1].scale for i in idx]))
            for key, idx in groups.items()}


def instance_color(color: tuple[int, int, int]) -> np.ndarray:
    """The `batched_colors` (3,) uint8 that shows sRGB `color` like a plain mesh's colour.

    viser's client (1.1.1) reads a batched mesh's colour bytes as linear RGB, but a plain
    mesh's `color` as sRGB; sending the linear value of `color` makes the parts look as they
    did as plain meshes (to within 3 levels in 255 above 30; a byte is coarse in linear light
    near black).
    """
    c = np.asarray(color, dtype=float) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return np.round(255.0 * linear).astype(np.uint8)


def trail_segments(points: np.ndarray) -> np.ndarray:
    """Closed polyline (N, 3) -> its N segments (N, 2, 3)."""
    return np.stack([points, np.roll(points, -1, axis=0)], axis=1)


def trail_samples(samples: int) -> slice:
    """The samples a trail passes through: every one up to TRAIL_SEGMENTS, else every k-th.

    A trail is a drawing (the readouts and plots carry the numbers): 180 segments of a turn
    deviate from the path by far less than a pixel, and each segment is 2 x 3 floats and
    2 x 3 colour bytes on every update.
    """
    return slice(None, None, max(1, samples // TRAIL_SEGMENTS))


def ghost_tube(points: np.ndarray, radius: float, sides: int = GHOST_SIDES
               ) -> tuple[np.ndarray, np.ndarray]:
    """A thin tube along a closed polyline (N, 3) mm: vertices (N * sides, 3), faces.

    Ring k of `sides` vertices is centred on point k, across the local tangent; rings are
    oriented from whichever of the path's two least-varying directions is more across the
    tangent there (a tip path is a thin, near-planar loop), so they barely twist.
    """
    tangent = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    axes = np.linalg.svd(points - points.mean(axis=0))[2][1:]    # the two least-varying
    pick = np.abs(tangent @ axes.T).argmin(axis=1)               # the one across the path
    e1 = np.cross(tangent, axes[pick])
    e1 /= np.maximum(np.linalg.norm(e1, axis=1, keepdims=True), 1e-12)
    e2 = np.cross(tangent, e1)
    angle = 2.0 * np.pi * np.arange(sides) / sides
    rings = points[:, None] + radius * (np.cos(angle)[None, :, None] * e1[:, None]
                                        + np.sin(angle)[None, :, None] * e2[:, None])
    n = len(points)
    i, k = np.arange(n)[:, None], np.arange(sides)[None, :]
    a, b = i * sides + k, i * sides + (k + 1) % sides
    c, d = (i + 1) % n * sides + (k + 1) % sides, (i + 1) % n * sides + k
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)])
    return rings.reshape(-1, 3), faces


def client_visibility(client: viser.ClientHandle, names: tuple[str, ...], visible: bool
                      ) -> None:
    """Show or hide shared scene nodes (and their children) in one browser only.

    viser's `handle.visible` is the same for every browser; its visibility message, sent on
    one browser's connection with the shared scene's owner id (""), changes that browser's
    copy of the node and nothing else.
    """
    for name in names:
        message = compat.SetSceneNodeVisibilityMessage(name, visible)
        message.owner = ""      # the server-wide scene: the node every browser shares
        compat.send_to_client(client, message)
    client.flush()


class MechanismScene:
    """The shared scene of one viewer; thread-safe (design updates and frames may overlap)."""

    def __init__(self, server: viser.ViserServer, cycle: Cycle):
        self._server = server
        self._lock = threading.Lock()
        scene = server.scene
        scene.set_up_direction("+z")
        self.bodies = {b: scene.add_frame(f"/mechanism/{b}", show_axes=False)
                       for b in ("ground", *BODIES)}
        self.parts, instances = placed_parts(cycle.design)
        self.meshes: dict[tuple[str, str], viser.BatchedMeshHandle] = {
            key: self._add_mesh(key, inst) for key, inst in instances.items()}
        self.axes = self._add_axes(cycle.design)
        self.trails = {tip: scene.add_line_segments(
            f"/trails/{tip}", np.zeros((1, 2, 3)), (0, 0, 0), thickness=width,
            thickness_units="screen") for tip, (_, _, width, _) in TIPS.items()}
        self.markers = {tip: scene.add_icosphere(
            f"/mechanism/frame/{tip}_marker", radius=radius, color=MARKER_COLOR)
            for tip, (_, _, _, radius) in TIPS.items()}
        self.ghosts: dict[str, viser.MeshHandle] = {}
        self.reference: Cycle | None = None
        self.cycle = cycle
        self._poses = pose_table(cycle)
        self.speed_top_m_s = 1.0
        self.set_cycle(cycle, rebuild=False)

    def _add_mesh(self, key: tuple[str, str], inst: Instances) -> viser.BatchedMeshHandle:
        name, shape = key
        part = self.parts[name]
        opaque = part.opacity >= 1.0
        return self._server.scene.add_batched_meshes_simple(
            f"/mechanism/{part.body}/{name}/{shape}", inst.shape.vertices, inst.shape.faces,
            inst.wxyzs, inst.positions, batched_scales=inst.scales,
            batched_colors=instance_color(part.color),
            lod="off", opacity=None if opaque else part.opacity, flat_shading=True,
            side="front" if opaque else "double")

    def _add_axes(self, design: Design) -> dict[str, tuple]:
        out = {}
        for joint, (start, end) in joint_segments(design).items():
            base = f"/mechanism/{AXIS_BODY[joint]}/axis_{joint}"
            line = self._server.scene.add_line_segments(
                f"{base}/line", np.array([[start, end]]), AXIS_COLORS[joint], thickness=2.0,
                thickness_units="screen", visible=False)
            label = self._server.scene.add_label(f"{base}/label", AXIS_TEXT[joint],
                                                 position=end, visible=False)
            out[joint] = (line, label)
        return out

    def set_cycle(self, cycle: Cycle, rebuild: bool) -> None:
        """Show a new cycle: trails and poses always; if `rebuild` (the geometry changed),
        move and scale the parts' pieces and the axes."""
        poses = pose_table(cycle)
        with self._lock, self._server.atomic():
            if rebuild:
                self._place(cycle.design)
            self._set_trails(cycle)
            self.cycle, self._poses = cycle, poses

    def _place(self, design: Design) -> None:
        """Move and scale every piece to `design`; shapes are never sent again, except when
        a part gains or loses pieces of a shape (a new node, never arrays out of step)."""
        self.parts, wanted = placed_parts(design)
        for key, inst in wanted.items():
            handle = self.meshes.get(key)
            if handle is None or len(handle.batched_positions) != len(inst.positions):
                if handle is not None:
                    handle.remove()
                self.meshes[key] = self._add_mesh(key, inst)
                continue
            assign_array(handle, "batched_wxyzs", inst.wxyzs)
            assign_array(handle, "batched_positions", inst.positions)
            assign_array(handle, "batched_scales", inst.scales)
        for key in [k for k in self.meshes if k not in wanted]:   # a piece the part lost
            self.meshes.pop(key).remove()
        self._place_axes(design)       # each browser shows or hides them itself

    def _place_axes(self, design: Design) -> None:
        for joint, (start, end) in joint_segments(design).items():
            line, label = self.axes[joint]
            assign_array(line, "points", np.array([[start, end]]))
            assign_array(label, "position", np.asarray(end, float))

    def _set_trails(self, cycle: Cycle) -> None:
        """Trails on one speed scale: 0 to the fastest tip speed of the cycle, drawn through
        `trail_samples` of its samples.

        A changed trail is added again, points and colours in one message: updated one
        property at a time, a page could draw new points with the old colours (or none,
        grey) and, opened meanwhile, start from such a mix.
        """
        self.speed_top_m_s = trail_top_m_s(cycle)
        every = trail_samples(cycle.samples)
        for tip, (points_field, velocity_field, width, _) in TIPS.items():
            points = getattr(cycle, points_field)[every]
            speed = np.linalg.norm(getattr(cycle, velocity_field)[every], axis=1)
            segments = trail_segments(points)
            colors = trail_segments(speed_colors(speed, self.speed_top_m_s))
            handle = self.trails[tip]
            if not (same_array(handle.points, segments) and same_array(handle.colors, colors)):
                self.trails[tip] = self._server.scene.add_line_segments(
                    f"/trails/{tip}", segments, colors, thickness=width,
                    thickness_units="screen")
            assign_array(self.markers[tip], "position", points[0])

    def show_sample(self, sample: int, flush: bool = True) -> None:
        """Pose the three moving bodies at `sample` of the current cycle; send it now unless
        `flush` is False (a caller that flushes a whole update itself)."""
        with self._lock, self._server.atomic():
            for body, (wxyz, position) in self._poses.items():
                frame = self.bodies[body]
                frame.wxyz = wxyz[sample]
                frame.position = position[sample]
        if flush:
            self._server.flush()

    def show_axes(self, visible: bool, client: viser.ClientHandle) -> None:
        """Show or hide the joint axis lines and labels in one browser."""
        names = tuple(h.name for pair in self.axes.values() for h in pair)
        client_visibility(client, names, visible)

    def show_trails(self, visible: bool, client: viser.ClientHandle) -> None:
        """Show or hide the tip trails, the tip balls and a reference's ghost in one browser."""
        names = ("/trails", *(h.name for h in self.markers.values()))
        client_visibility(client, names, visible)

    def set_reference(self, cycle: Cycle | None) -> None:
        """Show `cycle`'s tip paths as a grey ghost (None: no ghost)."""
        with self._lock, self._server.atomic():
            self.reference = cycle
            for ghost in self.ghosts.values():
                ghost.remove()
            self.ghosts = {} if cycle is None else {
                tip: self._add_ghost(tip, getattr(cycle, points_field))
                for tip, (points_field, _, _, _) in TIPS.items()}

    def _add_ghost(self, tip: str, points: np.ndarray) -> viser.MeshHandle:
        vertices, faces = ghost_tube(points, GHOST_RADIUS_MM[tip])
        return self._server.scene.add_mesh_simple(
            f"/trails/reference_{tip}", vertices, faces, color=GHOST_COLOR,
            opacity=GHOST_OPACITY, side="double")

