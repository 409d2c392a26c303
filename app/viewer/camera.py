"""Cameras: each browser's own (frame the mechanism, zoom to the tips) and the one a new page
opens with, worked out when a page opens (from the parts' bounds), not on every change."""

from __future__ import annotations

import numpy as np
import viser

from ..kinematics import Cycle
from ..meshes import PartMesh
from .scene import VIEW_DIRECTION, VIEW_POSES, camera_view, fit_view, tips_view

FAR_MM = 5e3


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
