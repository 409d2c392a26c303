"""Closed-form solution of the planar reading: a crank and a slotted lever.

c1 and c3 are parallel to the crank axis, c2 is the slot. The spherical part degenerates (the
slide matrix [u1, -v, -u3] is singular at every angle), so the loop is solved in the plane:
the pin P must lie on the slot line, `n(beta) . (C - P) = eps`, with C the hinge, n the slot's
normal and eps = slot offset + rod offset. Writing `C - P = eps n + lam w` (w along the slot)
and differentiating gives the rates. The idle slide (rod and frame together along the axes)
is held at 0. Vectorised over M designs x N crank angles.
"""

from __future__ import annotations

import numpy as np

from . import se3
from .design import Batch
from .geometry import ReferenceGeometry
from .loop import LoopState


def flap_angle(geom: ReferenceGeometry, eps: np.ndarray, branch: np.ndarray,
               theta: np.ndarray) -> np.ndarray:
    """Flapping angle psi (M, K) rad at crank angles theta (M, K) rad; psi(0) = 0.

    Args:
        eps, branch: (M,) slot offsets and assembly modes.
    """
    eps, branch = eps[:, None], branch[:, None]
    return _beta(geom, eps, branch, theta) - _beta(geom, eps, branch, np.zeros((len(eps), 1)))


def slot_offset(batch: Batch) -> np.ndarray:
    """eps (M,): how far the pin's line runs from the hinge, along the slot's normal."""
    return batch.frame_width_mm + batch.rod_offset_mm


def solve_planar(geom: ReferenceGeometry, batch: Batch, theta: np.ndarray,
                 accelerations: bool = True, poses: bool = True) -> LoopState:
    """Solve the slotted-lever loop of M designs at crank angles theta (N,) rad."""
    omega = batch.crank_rad_s[:, None]
    eps, branch = slot_offset(batch)[:, None], batch.branch[:, None]
    hinge = geom.p3[:, None, :2]
    pin = (se3.turn(np.array([0.0, 0.0, 1.0]), np.cos(theta), np.sin(theta),
                    geom.pin[:, None]))[..., :2]
    beta = _beta(geom, eps, branch, theta[None, :])
    beta0 = _beta(geom, eps, branch, np.zeros((len(eps), 1)))
    psi = beta - beta0
    n = np.stack([np.cos(beta), np.sin(beta)], axis=-1)
    w = np.stack([-np.sin(beta), np.cos(beta)], axis=-1)
    lam = ((hinge - pin) * w).sum(-1)
    dpin = omega[..., None] * np.stack([-pin[..., 1], pin[..., 0]], axis=-1)
    dbeta = (dpin * n).sum(-1) / lam
    dlam = -(dpin * w).sum(-1) - eps * dbeta
    if accelerations:
        ddpin = -(omega**2)[..., None] * pin
        ddbeta = ((ddpin * n).sum(-1) - eps * dbeta**2 - 2.0 * dbeta * dlam) / lam
    else:
        ddbeta = np.full_like(dbeta, np.nan)
    # Slide of c2 (rod relative to frame along the slot) = -(lam - lam at the reference).
    w0 = np.concatenate([-np.sin(beta0), np.cos(beta0)], axis=-1)
    lam0 = ((geom.p3[:, :2] - geom.pin[:, :2]) * w0).sum(-1)[:, None]
    zeros = np.zeros_like(psi)
    slides = np.stack([zeros, lam0 - lam, zeros], axis=-1)
    rot = trans = angles = None
    if poses:
        rot_z = se3.rot_z(psi)
        crank = np.broadcast_to(se3.rot_z(theta), psi.shape + (3, 3))
        pin3 = np.concatenate([pin, np.zeros_like(pin[..., :1])], axis=-1)
        rot = {"crank": crank, "rod": rot_z, "frame": rot_z}
        trans = {"crank": np.zeros_like(pin3),
                 "rod": pin3 - (rot_z @ geom.pin[:, None, :, None])[..., 0],
                 "frame": geom.p3[:, None] - (rot_z @ geom.p3[:, None, :, None])[..., 0]}
        angles = np.stack([np.broadcast_to(theta, psi.shape), psi - theta, zeros, psi], -1)
    return LoopState(
        theta=theta, psi=psi, slides=slides, psi_rate=dbeta, psi_accel=ddbeta,
        slide3_rate=zeros, slide3_accel=zeros, joint_angles=angles, rot=rot, trans=trans)


def _beta(geom: ReferenceGeometry, eps, branch, theta: np.ndarray) -> np.ndarray:
    """Angle (M, K) of the slot normal n that puts the pin on the slot, continuous in theta."""
    pin = geom.pin[:, None, :]
    c, s = np.cos(theta), np.sin(theta)
    dx = geom.p3[:, None, 0] - (c * pin[..., 0] - s * pin[..., 1])
    dy = geom.p3[:, None, 1] - (s * pin[..., 0] + c * pin[..., 1])
    rho = np.hypot(dx, dy)
    return np.arctan2(dy, dx) + branch * np.arccos(np.clip(eps / rho, -1.0, 1.0))
