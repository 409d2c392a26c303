"""Closed-form solution of the R-C-C-C loop when its rotations form a spherical four-bar.

Used for the spatial and table-1 readings (KINEMATICS.md section 2):
1. rotations: the frame's c2 direction v = Rot(u3, psi) u2_0 must keep the rod's angle to c1,
   v . u1(theta) = cos(twist_12): `P cos psi + Q sin psi = R`, solved in closed form;
2. slides: the translational closure is linear, [u1, -v, -u3] [s1, s2, s3] = b;
3. rates: the differentiated loop equations (screw closure) share that same matrix, at the
   velocity and at the acceleration level (Lie brackets give the acceleration bias).
"""

from __future__ import annotations

import math

import numpy as np

from . import se3
from .errors import DesignError
from .geometry import EZ, ReferenceGeometry
from .loop import LoopState

#: Margin (rad) from a change point or dead point within which a design counts as jammed.
SINGULAR_MARGIN = 1e-6


def check_spatial(design, geom: ReferenceGeometry) -> None:
    """Reject designs whose spherical part spins, locks at a dead point or cannot assemble.

    Exact over the whole cycle: c1 sweeps a cone of half-angle delta about the crank axis,
    so the c1-c3 angle ranges over [|gamma - delta|, gamma + delta].
    """
    delta = math.radians(design.tilt_deg)
    gamma = math.radians(design.hinge_angle_deg)
    if delta > 0.0 and abs(math.sin(delta) - math.sin(gamma)) < SINGULAR_MARGIN:
        raise DesignError(
            "jams", f"The hinge angle ({design.hinge_angle_deg:g} deg) equals the tilt of c1 "
            f"({design.tilt_deg:.3f} deg): once per turn c1 lines up with the hinge, the two "
            "assembly modes cross there and the slides run off to infinity.", "hinge_angle_deg")
    if math.sin(delta) > math.sin(gamma):
        raise DesignError(
            "output-rotates", f"The hinge is at {design.hinge_angle_deg:g} deg to the crank "
            f"axis, less than the {design.tilt_deg:.3f} deg tilt of c1, so the frame would spin "
            "round with the crank instead of flapping: tilt the hinge further or shorten the "
            "crank.", "hinge_angle_deg")
    a12, a23 = math.radians(design.twist_c1_c2_deg), math.radians(design.twist_c2_c3_deg)
    lo, hi = abs(a12 - a23), min(a12 + a23, 2 * math.pi - a12 - a23)
    beta_lo, beta_hi = abs(gamma - delta), gamma + delta
    if beta_lo < lo - SINGULAR_MARGIN or beta_hi > hi + SINGULAR_MARGIN:
        raise DesignError(
            "not-assemblable", "Over a crank turn the angle between c1 and the hinge varies "
            f"from {math.degrees(beta_lo):.1f} to {math.degrees(beta_hi):.1f} deg, but the rod "
            f"and frame angles only let c2 bridge {math.degrees(lo):.1f} to "
            f"{math.degrees(hi):.1f} deg: the crank cannot make a full turn.", "twist_c2_c3_deg")
    if beta_lo < lo + SINGULAR_MARGIN or beta_hi > hi - SINGULAR_MARGIN:
        raise DesignError(
            "jams", "Once per turn c2 is stretched to the limit of what the rod and frame "
            "angles allow (a dead point): the mechanism locks there.", "twist_c2_c3_deg")


def flap_angle(geom: ReferenceGeometry, theta: np.ndarray) -> np.ndarray:
    """Flapping angle psi (N,) rad at crank angles theta (N,) rad; psi(0) = 0."""
    return _psi(geom, se3.turn(EZ, np.cos(theta), np.sin(theta), geom.u1))


def solve_spatial(design, geom: ReferenceGeometry, theta: np.ndarray) -> LoopState:
    """Solve the loop at crank angles theta (N,) rad; assumes `check_spatial` passed."""
    omega = design.crank_rad_s
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    u1 = se3.turn(EZ, cos_t, sin_t, geom.u1)
    pin = se3.turn(EZ, cos_t, sin_t, geom.pin)
    psi = _psi(geom, u1)
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    v = se3.turn(geom.u3, cos_p, sin_p, geom.u2)
    # Rod: the orthonormal frame of (c1, c2) now, against the same frame at the reference.
    e0 = _frame_of(geom.u1, geom.u2)
    e2 = se3.unit(v - np.einsum("ni,ni->n", v, u1)[:, None] * u1)
    frame_r = np.stack([u1, e2, se3.cross(u1, e2)], axis=-1)

    def rod(vec):   # rod's rotation applied to a fixed vector
        return frame_r @ (e0.T @ vec)

    def frame(vec):  # frame's rotation applied to a fixed vector
        return se3.turn(geom.u3, cos_p, sin_p, vec)

    u3 = np.broadcast_to(geom.u3, u1.shape)
    mat_inv, det = se3.inverse_columns(u1, -v, -u3)
    rhs = geom.p3 + frame(geom.q2 - geom.p3) - rod(geom.q2 - geom.pin) - pin
    slides = np.einsum("nij,nj->ni", mat_inv, rhs)
    q2 = frame(geom.q2 - geom.p3) + geom.p3 + slides[:, 2:3] * geom.u3

    moments = (se3.cross(pin, u1), se3.cross(q2, v), se3.cross(geom.p3, geom.u3))
    zero = np.zeros_like(u1)
    turn, slide = _rates(mat_inv, -omega * EZ, zero, moments, u1, v)
    turn2, slide2 = _rates(mat_inv, *_acceleration_bias(omega, turn, slide, moments, u1, v, u3),
                           moments, u1, v)
    f0 = se3.unit(geom.u1 - (geom.u1 @ geom.u2) * geom.u2)
    f_rod = se3.unit(u1 - np.einsum("ni,ni->n", u1, v)[:, None] * v)
    # The rod only rocks, so its turn on the crank is -theta plus a wobble under half a turn,
    # and its turn in the frame stays under half a turn: both continuous without unwrapping.
    c1_turn = _wrap(_angle_between(se3.turn(EZ, cos_t, sin_t, e0[:, 1]), e2, u1) + theta) - theta
    angles = np.column_stack([theta, c1_turn, _angle_between(frame(f0), f_rod, v), psi])
    rot_r = (frame_r.reshape(-1, 3) @ e0.T).reshape(-1, 3, 3)
    rot_f = se3.rot_axis(geom.u3, psi)
    return LoopState(
        theta=theta,
        rot={"crank": se3.rot_z(theta), "rod": rot_r, "frame": rot_f},
        trans={"crank": np.zeros_like(u1),
               "rod": pin - rod(geom.pin) + slides[:, :1] * u1,
               "frame": geom.p3 - frame(geom.p3) + slides[:, 2:3] * geom.u3},
        joint_angles=angles, slides=slides,
        psi_rate=turn[:, 2], psi_accel=turn2[:, 2],
        slide3_rate=slide[:, 2], slide3_accel=slide2[:, 2], slide_det=det)


def _angle_between(a: np.ndarray, b: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angle (N,) from a to b, both (N, 3) normal to the axis (N, 3)."""
    return np.arctan2(np.einsum("ni,ni->n", axis, se3.cross(a, b)),
                      np.einsum("ni,ni->n", a, b))


def _psi(geom: ReferenceGeometry, u1: np.ndarray) -> np.ndarray:
    """Root of P cos psi + Q sin psi = R on the branch through psi = 0 at u1 = u1_0."""
    along = (geom.u2 @ geom.u3) * geom.u3
    perp = geom.u2 - along
    perp_x = se3.cross(geom.u3, perp)

    def roots(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, q = u @ perp, u @ perp_x
        r = geom.cos_twist_12 - u @ along
        rho = np.hypot(p, q)
        half = np.arccos(np.clip(r / np.maximum(rho, 1e-300), -1.0, 1.0))
        return np.arctan2(q, p), half

    mid0, half0 = roots(geom.u1[None, :])
    sign = 1.0 if abs(_wrap(mid0[0] + half0[0])) <= abs(_wrap(mid0[0] - half0[0])) else -1.0
    zero = mid0[0] + sign * half0[0]
    mid, half = roots(u1)
    return _wrap(mid + sign * half - zero)


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _frame_of(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3) with columns a, b made normal to a, a x b."""
    e2 = se3.unit(b - (b * a).sum(-1, keepdims=True) * a)
    return np.stack([a, e2, se3.cross(a, e2)], axis=-1)


def _rates(mat_inv, rhs_w, rhs_v, moments, u1, v):
    """Joint rates x that make sum_j x_j S_j equal the twist (rhs_w; rhs_v), senses as in
    `LoopState`: u1 a1 - v a2 - u3 a3 = rhs_w for the turns a (c1, c2, c3) with M = [u1, -v, -u3],
    then the same matrix for the slides once the turns' moments are moved to the right.

    Returns:
        turns (N, 3) and slides (N, 3) of c1, c2, c3 (rad/s, mm/s or their derivatives).
    """
    m1, m2, m3 = moments
    turn = np.einsum("nij,nj->ni", mat_inv, np.broadcast_to(rhs_w, u1.shape))
    moment = m1 * turn[:, :1] - m2 * turn[:, 1:2] - m3 * turn[:, 2:3]
    slide = np.einsum("nij,nj->ni", mat_inv, rhs_v - moment)
    return turn, slide


def _acceleration_bias(omega, turn, slide, moments, u1, v, u3):
    """Minus the velocity-product part of the acceleration closure, as (w, v) parts (N, 3).

    Differentiating sum_j qdot_j S_j = 0 gives sum_j qddot_j S_j + sum_(i<j) [T_i, T_j] = 0
    with T_j = qdot_j S_j in loop order. Grouping the terms per joint (A crank, B c1, C c2,
    D c3; brackets inside a cylindrical joint vanish) and using A + B + C + D = 0 leaves
    [A, B] + [C, D].
    """
    m1, m2, m3 = moments
    a_w, a_v = np.broadcast_to(omega * EZ, u1.shape), np.zeros_like(u1)
    b_w, b_v = turn[:, :1] * u1, turn[:, :1] * m1 + slide[:, :1] * u1
    c_w, c_v = -turn[:, 1:2] * v, -(turn[:, 1:2] * m2 + slide[:, 1:2] * v)
    d_w, d_v = -turn[:, 2:3] * u3, -(turn[:, 2:3] * m3 + slide[:, 2:3] * u3)
    left = np.stack([a_w, c_w]), np.stack([a_v, c_v])
    right = np.stack([b_w, d_w]), np.stack([b_v, d_v])
    bw = se3.cross(left[0], right[0])
    bv = se3.cross(left[0], right[1]) - se3.cross(right[0], left[1])
    return -bw.sum(axis=0), -bv.sum(axis=0)
