"""Closed-form solution of the planar reading: a crank and a slotted lever.

c1 and c3 are parallel to the crank axis, c2 is the slot. The spherical part degenerates (the
slide matrix [u1, -v, -u3] is singular at every angle), so the loop is solved in the plane:
the pin P must lie on the slot line, `n(beta) . (C - P) = eps`, with C the hinge, n the slot's
normal and eps = slot offset + rod offset. Writing `C - P = eps n + lam w` (w along the slot)
and differentiating gives the rates. The idle slide (rod and frame together along the axes)
is held at 0.
"""

from __future__ import annotations

import numpy as np

from . import se3
from .geometry import ReferenceGeometry
from .loop import LoopState


def flap_angle(geom: ReferenceGeometry, eps: float, branch: int, theta: np.ndarray) -> np.ndarray:
    """Flapping angle psi (N,) rad at crank angles theta (N,) rad; psi(0) = 0."""
    return _beta(geom, eps, branch, theta) - _beta(geom, eps, branch, np.zeros(1))


def solve_planar(design, geom: ReferenceGeometry, theta: np.ndarray) -> LoopState:
    """Solve the slotted-lever loop at crank angles theta (N,) rad."""
    omega = design.crank_rad_s
    eps = design.frame_width_mm + design.rod_offset_mm
    hinge = geom.p3[:2]
    rot_c = se3.rot_z(theta)
    pin = (rot_c @ geom.pin)[:, :2]
    beta = _beta(geom, eps, design.branch, theta)
    beta0 = _beta(geom, eps, design.branch, np.zeros(1))[0]
    psi = beta - beta0
    n = np.stack([np.cos(beta), np.sin(beta)], axis=-1)
    w = np.stack([-np.sin(beta), np.cos(beta)], axis=-1)
    lam = ((hinge - pin) * w).sum(-1)
    dpin = omega * np.stack([-pin[:, 1], pin[:, 0]], axis=-1)
    ddpin = -omega**2 * pin
    dbeta = (dpin * n).sum(-1) / lam
    dlam = -(dpin * w).sum(-1) - eps * dbeta
    ddbeta = ((ddpin * n).sum(-1) - eps * dbeta**2 - 2.0 * dbeta * dlam) / lam

    rot = se3.rot_z(psi)
    pin3 = rot_c @ geom.pin
    trans_r = pin3 - rot @ geom.pin
    trans_f = geom.p3 - rot @ geom.p3
    # Slide of c2 (rod relative to frame along the slot) = -(lam - lam at the reference).
    lam0 = (hinge - geom.pin[:2]) @ np.array([-np.sin(beta0), np.cos(beta0)])
    slides = np.column_stack([np.zeros_like(theta), lam0 - lam, np.zeros_like(theta)])
    angles = np.column_stack([theta, psi - theta, np.zeros_like(theta), psi])
    zeros = np.zeros_like(theta)
    return LoopState(
        theta=theta, rot={"crank": rot_c, "rod": rot, "frame": rot},
        trans={"crank": np.zeros_like(pin3), "rod": trans_r, "frame": trans_f},
        joint_angles=angles, slides=slides, psi_rate=dbeta, psi_accel=ddbeta,
        slide3_rate=zeros, slide3_accel=zeros)


def _beta(geom: ReferenceGeometry, eps: float, branch: int, theta: np.ndarray) -> np.ndarray:
    """Angle of the slot normal n that puts the pin on the slot, continuous in theta."""
    d = geom.p3[:2] - (se3.rot_z(theta) @ geom.pin)[:, :2]
    rho = np.hypot(d[:, 0], d[:, 1])
    alpha = np.arctan2(d[:, 1], d[:, 0])
    return alpha + branch * np.arccos(np.clip(eps / rho, -1.0, 1.0))
