"""Cameras: each browser's own (frame the mechanism, zoom to the tips) and the one a new page
opens with, worked out when a page opens (from the parts' bounds), not on every change."""

from __future__ import annotations

import math

import numpy as np
import viser

from ..kinematics import Cycle, joint_axes
from ..meshes import PartMesh
from .scene import placed_parts

FAR_MM = 5e3
VIEW_DIRECTION = np.array([0.9, -1.0, 0.6])   # from the look-at point towards the camera
VIEW_FOV_DEG = 75.0   # viser's vertical field of view
VIEW_ASPECT = 0.6     # width / height of the 3D area between the two side panels (narrowest)
VIEW_MARGIN = 1.12    # room around what is framed
VIEW_POSES = 12       # crank angles whose poses the framing covers


def mechanism_points(cycle: Cycle, poses: int = VIEW_POSES) -> np.ndarray:
    """Points (M, 3) mm the whole mechanism passes through: every part's vertices posed at
    `poses` crank angles over the cycle, and both tip trails."""
    n = cycle.samples
    ks = np.unique(np.linspace(0, n, poses, endpoint=False).astype(int))
    out = [cycle.wing_tip_mm, cycle.lever_tip_mm]
    for part in placed_parts(cycle.design)[0].values():
        if part.body == "ground":
            out.append(part.vertices)
            continue
        T = cycle.poses[part.body][ks]                        # (K, 4, 4)
        moved = np.einsum("kij,vj->kvi", T[:, :3, :3], part.vertices) + T[:, None, :3, 3]
        out.append(moved.reshape(-1, 3))
    return np.concatenate(out)


def fit_view(points: np.ndarray, direction: np.ndarray, up=(0.0, 0.0, 1.0)
             ) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point), mm: looking along -`direction` at the centre of
    `points` (M, 3) from just far enough that every point is in view (vertical field of view
    `VIEW_FOV_DEG`, width / height `VIEW_ASPECT`, with `VIEW_MARGIN`)."""
    back = direction / np.linalg.norm(direction)          # from the look-at point to the eye
    right = np.cross(np.asarray(up, float), back)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross([0.0, 1.0, 0.0], back)
    right /= np.linalg.norm(right)
    upward = np.cross(back, right)
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    rel = points - centre
    tan_v = math.tan(math.radians(VIEW_FOV_DEG) / 2.0) / VIEW_MARGIN
    tan_h = tan_v * VIEW_ASPECT
    # A point at depth (distance - rel . back) must have |x| <= tan_h depth, |y| <= tan_v depth.
    need = np.maximum(np.abs(rel @ right) / tan_h, np.abs(rel @ upward) / tan_v) + rel @ back
    distance = max(float(need.max()), 1.0)
    return centre + distance * back, centre


def camera_view(cycle: Cycle) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point), mm: the whole mechanism over its cycle, trails
    included, in view from the front, a little above."""
    return fit_view(mechanism_points(cycle), VIEW_DIRECTION)


def tips_view(cycle: Cycle) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point), mm: close to the tip trails, from half-way between
    the usual view and face on (from outside the cylinder about c3 they lie on, where both
    u and w show), so the trails fill the view."""
    points = np.concatenate([cycle.wing_tip_mm, cycle.lever_tip_mm])
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    c3 = joint_axes(cycle.design)["c3"]
    axis = np.asarray(c3.direction, float)
    out = centre - np.asarray(c3.point, float)
    out -= (out @ axis) * axis
    if np.linalg.norm(out) < 1e-9:
        out = np.array([0.0, -1.0, 0.0])
    usual = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    return fit_view(points, out / np.linalg.norm(out) + usual)


def bounds_points(cycle: Cycle, parts: dict[str, PartMesh], poses: int = VIEW_POSES
                  ) -> np.ndarray:
    """Points (M, 3) mm that bound the mechanism over its cycle: the corners of every part's
    box, posed at `poses` crank angles, and both tip trails (a few hundred points, where
    posing every vertex takes tens of thousands)."""
    n = cycle.samples
    ks = np.unique(np.linspace(0, n, poses, endpoint=False).astype(int))
    out = [cycle.wing_tip_mm, cycle.lever_tip_mm]
    for part in parts.values():
        lo, hi = part.vertices.min(axis=0), part.vertices.max(axis=0)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        if part.body == "ground":
            out.append(corners)
            continue
        T = cycle.poses[part.body][ks]
        out.append((np.einsum("kij,vj->kvi", T[:, :3, :3], corners)
                    + T[:, None, :3, 3]).reshape(-1, 3))
    return np.concatenate(out)


def opening_view(cycle: Cycle, parts: dict[str, PartMesh]) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point), mm, of a newly opened page: the whole mechanism."""
    return fit_view(bounds_points(cycle, parts), VIEW_DIRECTION)


class Cameras:
    """The viewer's cameras (a part of `app.viewer.Viewer`)."""

    def frame_view(self, client: viser.ClientHandle) -> None:
        """Point one browser's camera at the whole mechanism, trails included."""
        self._aim(client, *camera_view(self.scene.cycle))

    def zoom_to_tips(self, client: viser.ClientHandle) -> None:
        """Bring one browser's camera close to the tip trails, face on."""
        self._aim(client, *tips_view(self.scene.cycle))

    @staticmethod
    def _aim(client: viser.ClientHandle, position, look_at) -> None:
        with client.atomic():
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = tuple(position)
            client.camera.look_at = tuple(look_at)
        client.flush()

    def _frame_new_page(self) -> None:
        """The camera a page opening now starts with (run as it opens, before it is sent
        anything; only when the parts moved since the last page opened)."""
        scene = self.scene
        key = id(scene.parts)
        if key == self._framed_for:
            return
        self._framed_for = key
        position, look_at = opening_view(scene.cycle, scene.parts)
        cam = self.server.initial_camera
        cam.up, cam.position, cam.look_at, cam.far = (0.0, 0.0, 1.0), position, look_at, FAR_MM
