"""Small vectorised rigid-body helpers, radians throughout.

Every function broadcasts over leading axes, so the same code serves one design (N samples)
and a batch of designs (M designs x N samples).
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a . b over the last axis, broadcasting."""
    return np.einsum("...i,...i->...", a, b)


def unit(v: np.ndarray) -> np.ndarray:
    """Normalise the last axis."""
    return v / np.sqrt(dot(v, v))[..., None]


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
    """Rotations about +z, (...) rad -> (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, -s
    out[..., 1, 0], out[..., 1, 1] = s, c
    out[..., 2, 2] = 1.0
    return out


def rot_axis(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations by `angle` (...) about unit axes (..., 3) -> (..., 3, 3)."""
    k = hat(axis)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def turn(axis: np.ndarray, cos: np.ndarray, sin: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) turned about unit axes (..., 3) by angles given by their cosines and
    sines (...) (Rodrigues, without forming matrices); everything broadcasts."""
    along = axis * dot(axis, vec)[..., None]
    return along + (vec - along) * cos[..., None] + cross(axis, vec) * sin[..., None]


def hat(v: np.ndarray) -> np.ndarray:
    """Skew matrix of a vector (..., 3) -> (..., 3, 3), so hat(a) @ b = a x b."""
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def solve_rows(r0: np.ndarray, r1: np.ndarray, r2: np.ndarray, rhs: np.ndarray):
    """Solve [r0; r1; r2] x = rhs for 3x3 matrices given by their rows (..., 3).

    Returns:
        (x (..., 3), det (...)); x is inf/nan where det = 0.
    """
    det = dot(r0, cross(r1, r2))
    num = (rhs[..., :1] * cross(r1, r2) + rhs[..., 1:2] * cross(r2, r0)
           + rhs[..., 2:3] * cross(r0, r1))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return num / det[..., None], det


def transforms(rot: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """Homogeneous transforms (..., 4, 4) from rotations (..., 3, 3), translations (..., 3)."""
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = trans
    out[..., 3, 3] = 1.0
    return out
