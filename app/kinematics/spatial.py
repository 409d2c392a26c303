"""Closed-form solution of the R-C-C-C loop when its rotations form a spherical four-bar.

Used for the spatial and table-1 readings (KINEMATICS.md section 2):
1. rotations: the frame's c2 direction v = Rot(u3, psi) u2_0 must keep the rod's angle to c1,
   v . u1(theta) = cos(twist_12): `P cos psi + Q sin psi = R`, solved in closed form;
2. slides: the translational closure is linear, [u1, -v, -u3] [s1, s2, s3] = b;
3. rates: the differentiated loop equations (screw closure) share that same matrix, at the
   velocity and at the acceleration level (Lie brackets give the acceleration bias).

Vectorised over M designs x N crank angles: geometry fields are (M, 3), results (M, N, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import se3
from .design import Batch
from .geometry import EZ, ReferenceGeometry
from .loop import LoopState
from .reasons import Codes
from .se3 import cross, dot

#: Margin (rad) from a change point or dead point within which a design counts as jammed.
SINGULAR_MARGIN = 1e-6


def check_spatial(batch: Batch, codes: Codes) -> None:
    """Mark designs whose spherical part spins, locks at a dead point or cannot assemble.

    Exact over the whole cycle: c1 sweeps a cone of half-angle delta about the crank axis,
    so the c1-c3 angle ranges over [|gamma - delta|, gamma + delta].
    """
    delta, gamma = batch.tilt_rad, np.radians(batch.hinge_angle_deg)
    codes.add((delta > 0) & (np.abs(np.sin(delta) - np.sin(gamma)) < SINGULAR_MARGIN),
              "change-point")
    codes.add(np.sin(delta) > np.sin(gamma), "output-rotates")
    a12, a23 = np.radians(batch.twist_c1_c2_deg), np.radians(batch.twist_c2_c3_deg)
    lo, hi = np.abs(a12 - a23), np.minimum(a12 + a23, 2 * np.pi - a12 - a23)
    beta_lo, beta_hi = np.abs(gamma - delta), gamma + delta
    codes.add((beta_lo < lo - SINGULAR_MARGIN) | (beta_hi > hi + SINGULAR_MARGIN), "c2-range")
    codes.add((beta_lo < lo + SINGULAR_MARGIN) | (beta_hi > hi - SINGULAR_MARGIN), "dead-point")


def flap_angle(sph: Spherical, theta: np.ndarray) -> np.ndarray:
    """Flapping angle psi (M, K) rad at crank angles theta (M, K) rad; psi(0) = 0."""
    return sph.psi(se3.turn(EZ, np.cos(theta), np.sin(theta), sph.u1))


def solve_spatial(geom: ReferenceGeometry, omega: np.ndarray, theta: np.ndarray,
                  accelerations: bool = True, poses: bool = True,
                  sph: Spherical | None = None) -> LoopState:
    """Solve the loop of M designs at crank angles theta (N,) rad (checks passed).

    Args:
        geom: batch geometry, fields (M, 3).
        omega: (M,) crank speed, rad/s.
        accelerations, poses: skip what a sweep does not need.
        sph: `Spherical.of(geom)`, when the caller has it already.
    """
    g = _Fixed(geom)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    u1 = se3.turn(EZ, cos_t, sin_t, g.u1)
    pin = se3.turn(EZ, cos_t, sin_t, g.pin)
    psi = (sph or Spherical.of(geom)).psi(u1)
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    v = se3.turn(g.u3, cos_p, sin_p, g.u2)
    # Rod: the orthonormal frame of (c1, c2) now, against the same frame at the reference.
    e0 = _frame_of(g.u1, g.u2)
    e2 = se3.unit(v - dot(v, u1)[..., None] * u1)
    e3 = cross(u1, e2)

    def rod(vec):    # the rod's rotation applied to fixed vectors (M, 1, 3)
        k = [dot(e, vec)[..., None] for e in e0]
        return u1 * k[0] + e2 * k[1] + e3 * k[2]

    def frame(vec):  # the frame's rotation applied to fixed vectors (M, 1, 3)
        return se3.turn(g.u3, cos_p, sin_p, vec)

    mat = se3.ColumnSolver(u1, -v, -np.broadcast_to(g.u3, u1.shape))
    c2_arm = frame(g.q2 - g.p3)
    slides = mat.solve(g.p3 + c2_arm - rod(g.q2 - g.pin) - pin)
    q2 = c2_arm + g.p3 + slides[..., 2:3] * g.u3
    moments = (cross(pin, u1), cross(q2, v), cross(g.p3, g.u3))
    # Velocity closure: the turns balance the crank's turn -Omega e_z (no moment: the crank
    # axis passes through the origin), so M^-1 applied to it is just -Omega times z-components.
    omega_ = omega[:, None, None]
    turn = -omega_ * np.stack([r[..., 2] for r in mat.rows], axis=-1) / mat.det[..., None]
    slide = _slides(mat, np.zeros_like(u1), turn, moments, full=accelerations or poses)
    if accelerations:
        bias_w, bias_v = _acceleration_bias(omega_ * EZ, turn, slide, moments, u1, v, g.u3)
        turn2 = mat.solve(bias_w)
        slide2 = _slides(mat, bias_v, turn2, moments)
    else:
        turn2 = slide2 = np.full_like(turn, np.nan)
    angles = _joint_angles(theta, cos_t, sin_t, u1, v, e0, e2, frame, g, psi) if poses else None
    rot = trans = None
    if poses:
        rot = {"crank": np.broadcast_to(se3.rot_z(theta), psi.shape + (3, 3)),
               "rod": np.stack([u1, e2, e3], axis=-1) @ np.swapaxes(np.stack(e0, -1), -1, -2),
               "frame": se3.rot_axis(g.u3, psi)}
        trans = {"crank": np.zeros_like(u1), "rod": pin - rod(g.pin) + slides[..., :1] * u1,
                 "frame": g.p3 - frame(g.p3) + slides[..., 2:3] * g.u3}
    return LoopState(
        theta=theta, rot=rot, trans=trans, joint_angles=angles, psi=psi, slides=slides,
        psi_rate=turn[..., 2], psi_accel=turn2[..., 2],
        slide3_rate=slide[..., 2], slide3_accel=slide2[..., 2], slide_det=mat.det)


class _Fixed:
    """Reference vectors (M, 3) as (M, 1, 3), to broadcast against (M, N, 3)."""

    def __init__(self, geom: ReferenceGeometry):
        for name in ("pin", "u1", "q2", "u2", "p3", "u3"):
            setattr(self, name, getattr(geom, name)[:, None, :])


def _joint_angles(theta, cos_t, sin_t, u1, v, e0, e2, frame, g, psi) -> np.ndarray:
    """(M, N, 4): crank, c1 (rod on crank), c2 (rod in frame), c3 (= psi), rad.

    The rod only rocks, so its turn on the crank is -theta plus a wobble under half a turn,
    and its turn in the frame stays under half a turn: both continuous without unwrapping.
    """
    f0 = se3.unit(g.u1 - dot(g.u1, g.u2)[..., None] * g.u2)
    f_rod = se3.unit(u1 - dot(u1, v)[..., None] * v)
    c1 = _wrap(_angle_between(se3.turn(EZ, cos_t, sin_t, e0[1]), e2, u1) + theta) - theta
    c2 = _angle_between(frame(f0), f_rod, v)
    return np.stack([np.broadcast_to(theta, psi.shape), c1, c2, psi], axis=-1)


def _angle_between(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angle from a to b, both (..., 3) normal to the axis (..., 3)."""
    return np.arctan2(dot(axis, cross(a, b)), dot(a, b))


@dataclass(frozen=True)
class Spherical:
    """The spherical four-bar of M designs, ready to give psi for any c1 direction.

    The frame's c2 direction v(psi) = along + cos(psi) perp + sin(psi) perp_x must keep the
    rod's angle to c1: v . u1 = c12. `sign` picks the root through psi = 0 at the reference
    (the assembly mode); `zero` is that root's offset. Arrays are (M, 1, 3) or (M, 1).
    """

    u1: np.ndarray
    along: np.ndarray
    perp: np.ndarray
    perp_x: np.ndarray
    c12: np.ndarray
    sign: np.ndarray
    zero: np.ndarray

    @classmethod
    def of(cls, geom: ReferenceGeometry) -> Spherical:
        u2, u3 = geom.u2[:, None], geom.u3[:, None]
        along = dot(u2, u3)[..., None] * u3
        perp = u2 - along
        c12 = np.asarray(geom.cos_twist_12)[:, None]
        half = cls(geom.u1[:, None], along, perp, cross(u3, perp), c12, c12 * 0, c12 * 0)
        mid0, half0 = half.roots(geom.u1[:, None])
        plus = np.abs(_wrap(mid0 + half0)) <= np.abs(_wrap(mid0 - half0))
        sign = np.where(plus, 1.0, -1.0)
        return cls(half.u1, along, perp, half.perp_x, c12, sign, mid0 + sign * half0)

    def roots(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Middle and half-width of the two roots of P cos psi + Q sin psi = R."""
        p, q = dot(u, self.perp), dot(u, self.perp_x)
        r = self.c12 - dot(u, self.along)
        rho = np.hypot(p, q)
        half = np.arccos(np.clip(r / np.maximum(rho, 1e-300), -1.0, 1.0))
        return np.arctan2(q, p), half

    def psi(self, u1: np.ndarray) -> np.ndarray:
        """psi (M, N) for c1 directions u1 (M, N, 3), on the reference's branch."""
        mid, half = self.roots(u1)
        return _wrap(mid + self.sign * half - self.zero)


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _frame_of(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orthonormal frame (a, b made normal to a, a x b) of vectors (..., 3)."""
    e2 = se3.unit(b - dot(b, a)[..., None] * a)
    return a, e2, cross(a, e2)


def _slides(mat: se3.ColumnSolver, rhs_v, turn, moments, full: bool = True) -> np.ndarray:
    """Slide rates (M, N, 3) of c1, c2, c3 that, with the turn rates (M, N, 3), make the
    translational part of sum_j x_j S_j equal rhs_v: the same matrix M = [u1, -v, -u3] once
    the turns' moments are moved to the right. `full=False` gives only c3's (others NaN)."""
    m1, m2, m3 = moments
    rhs = rhs_v - (m1 * turn[..., :1] - m2 * turn[..., 1:2] - m3 * turn[..., 2:3])
    if full:
        return mat.solve(rhs)
    with np.errstate(divide="ignore", invalid="ignore"):
        c3 = dot(mat.rows[2], rhs) / mat.det
    nan = np.full_like(c3, np.nan)
    return np.stack([nan, nan, c3], axis=-1)


def _acceleration_bias(w_crank, turn, slide, moments, u1, v, u3):
    """Minus the velocity-product part of the acceleration closure, as (w, v) parts.

    Differentiating sum_j qdot_j S_j = 0 gives sum_j qddot_j S_j + sum_(i<j) [T_i, T_j] = 0
    with T_j = qdot_j S_j in loop order. Grouping the terms per joint (A crank, B c1, C c2,
    D c3; brackets inside a cylindrical joint vanish) and using A + B + C + D = 0 leaves
    [A, B] + [C, D]; A has no moment (the crank axis passes through the origin).
    """
    m1, m2, m3 = moments
    b_w, b_v = turn[..., :1] * u1, turn[..., :1] * m1 + slide[..., :1] * u1
    c_w, c_v = -turn[..., 1:2] * v, -(turn[..., 1:2] * m2 + slide[..., 1:2] * v)
    d_w, d_v = -turn[..., 2:3] * u3, -(turn[..., 2:3] * m3 + slide[..., 2:3] * u3)
    bw = cross(w_crank, b_w) + cross(c_w, d_w)
    bv = cross(w_crank, b_v) + cross(c_w, d_v) - cross(d_w, c_v)
    return -bw, -bv
