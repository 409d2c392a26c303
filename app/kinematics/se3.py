"""Small vectorised rigid-body helpers (rotations and screws), radians throughout."""

from __future__ import annotations

import numpy as np


def unit(v: np.ndarray) -> np.ndarray:
    """Normalise the last axis."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, broadcasting (np.cross costs ~10x more on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    shape = a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape)
    out = np.empty(shape)
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def rot_z(theta: np.ndarray) -> np.ndarray:
    """Rotations about +z, (N,) rad -> (N, 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(theta.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, -s
    out[..., 1, 0], out[..., 1, 1] = s, c
    out[..., 2, 2] = 1.0
    return out


def rot_axis(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations by `angle` (N,) rad about the fixed unit `axis` (3,) -> (N, 3, 3)."""
    k = hat(axis)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def turn(axis: np.ndarray, cos: np.ndarray, sin: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """A fixed vector vec (3,) turned about the fixed unit axis (3,) by angles given by their
    cosines and sines (N,) -> (N, 3) (Rodrigues, without forming matrices)."""
    along = axis * (axis @ vec)
    return (along + (vec - along) * cos[:, None] + cross(axis, vec) * sin[:, None])


def hat(v: np.ndarray) -> np.ndarray:
    """Skew matrix of a vector (..., 3) -> (..., 3, 3), so hat(a) @ b = a x b."""
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def inverse_columns(c0: np.ndarray, c1: np.ndarray, c2: np.ndarray):
    """Inverse and determinant of 3x3 matrices (N, 3, 3) given by their columns (N, 3) each.

    Returns:
        (inverse (N, 3, 3), det (N,)); the inverse is inf/nan where det = 0.
    """
    rows = np.stack([cross(c1, c2), cross(c2, c0), cross(c0, c1)], axis=-2)
    det = np.einsum("ni,ni->n", c0, rows[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        return rows / det[:, None, None], det


def transforms(rot: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """Homogeneous transforms (N, 4, 4) from rotations (N, 3, 3) and translations (N, 3)."""
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = trans
    out[..., 3, 3] = 1.0
    return out
