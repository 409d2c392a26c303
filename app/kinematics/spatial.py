"""Closed-form solution of the R-C-C-C loop when its rotations form a spherical four-bar.

Used for the spatial and table-1 readings (KINEMATICS.md section 2). Every quantity is a ratio
of bilinear forms a^T K b in a = (1, cos theta, sin theta) (vectors the crank carries) and
b = (1, cos psi, sin psi) (vectors the frame carries), see `forms`:
1. rotations: the frame's c2 direction v = Rot(u3, psi) u2_0 must keep the rod's angle to c1,
   v . u1(theta) = cos(twist_12): `p cos psi + q sin psi = r` with p, q, r linear in a, solved
   for (cos psi, sin psi) by one square root;
2. slides: the translational closure [u1, -v, -u3] [s1, s2, s3] = b is linear; by Cramer's
   rule s_k = N_k / D, N_k and D bilinear (the rod's offset q2 - pin is carried as
   alpha u1 + beta v + gamma u1 x v, which keeps the numerators bilinear);
3. rates: d psi / d theta = TURN / D (the differentiated rotation equation), and every
   derivative of a bilinear form along the cycle is again made of bilinear forms, so rates and
   accelerations follow exactly by the quotient rule.

Vectorised over M designs x N crank angles: geometry fields are (M, 3), results (M, N, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import forms, se3
from .design import Batch
from .geometry import EZ, ReferenceGeometry
from .loop import LoopState
from .reasons import Codes
from .se3 import cross, dot

#: Margin (rad) from a change point or dead point within which a design counts as jammed.
SINGULAR_MARGIN = 1e-6


def check_spatial(batch: Batch, codes: Codes) -> None:
    """Mark designs whose spherical part spins, locks at a dead point or cannot assemble."""
    for cause, mask in spatial_causes(batch):
        codes.add(mask, cause)


def spatial_causes(batch: Batch) -> list[tuple[str, np.ndarray]]:
    """The spherical part's rejections, in the order they are reported: (cause, mask (M,)).

    Exact over the whole cycle: c1 sweeps a cone of half-angle delta about the crank axis,
    so the c1-c3 angle ranges over [|gamma - delta|, gamma + delta], and c2 can bridge it
    only within [lo, hi] (`c2_bounds`).
    """
    delta, gamma = batch.tilt_rad, np.radians(batch.hinge_angle_deg)
    lo, hi = c2_bounds(batch.twist_c1_c2_deg, batch.twist_c2_c3_deg)
    beta_lo, beta_hi = np.abs(gamma - delta), gamma + delta
    return [
        ("change-point", (delta > 0) & (np.abs(np.sin(delta) - np.sin(gamma)) < SINGULAR_MARGIN)),
        ("output-rotates", np.sin(delta) > np.sin(gamma)),
        ("c2-range", (beta_lo < lo - SINGULAR_MARGIN) | (beta_hi > hi + SINGULAR_MARGIN)),
        ("dead-point", (beta_lo < lo + SINGULAR_MARGIN) | (beta_hi > hi - SINGULAR_MARGIN)),
    ]


def c2_bounds(twist_12_deg, twist_23_deg):
    """The c1-c3 angles (rad) c2 can bridge at the given twists: (lo, hi)."""
    a12, a23 = np.radians(twist_12_deg), np.radians(twist_23_deg)
    return np.abs(a12 - a23), np.minimum(a12 + a23, 2 * np.pi - a12 - a23)


def failure_crank_deg(geom: ReferenceGeometry, cause: str, twists: tuple[float, float]
                      ) -> float | None:
    """Where (crank angle, deg) one design's turn fails for a spherical cause, else None.

    geom: one design (fields (3,)); twists: its c1-c2 and c2-c3 angles (deg). With
    cos(c1, c3) = g0 + g1 cos theta + g2 sin theta, c1 comes closest to c3 at theta = phi.
    """
    g0, g1, g2 = forms._crank_dot(tuple(geom.u1), tuple(geom.u3))
    phi, r = math.atan2(g2, g1), math.hypot(g1, g2)
    if cause == "change-point":
        return math.degrees(phi) % 360.0
    lo, hi = (float(b) for b in c2_bounds(*twists))
    if cause == "dead-point":
        near_lo = math.acos(min(1.0, g0 + r)) < lo + SINGULAR_MARGIN
        return math.degrees(phi if near_lo else phi + math.pi) % 360.0
    if cause == "c2-range":
        crossings = [phi + side * math.acos(v) for bound in (lo, hi)
                     if r > 0 and abs(v := (math.cos(bound) - g0) / r) <= 1.0
                     for side in (-1.0, 1.0)]
        ahead = [c % (2 * math.pi) for c in crossings if c % (2 * math.pi) > 0.0]
        return math.degrees(min(ahead)) if ahead else None
    return None


def flap_angle(loop: SphericalLoop, theta: np.ndarray) -> np.ndarray:
    """Flapping angle psi (M, K) rad at crank angles theta (M, K) rad; psi(0) = 0."""
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    x = forms.linear(*loop.coef[:, :3], cos_t, sin_t)
    cos_p, sin_p = forms.flap_cos_sin(x[1], x[2], -x[0], loop.sign)
    return np.arctan2(sin_p, cos_p)


def solve_spatial(geom: ReferenceGeometry, omega: np.ndarray, theta: np.ndarray,
                  accelerations: bool = True, poses: bool = True,
                  loop: SphericalLoop | None = None) -> LoopState:
    """Solve the loop of M designs at crank angles theta (N,) rad (checks passed).

    Args:
        geom: batch geometry, fields (M, 3).
        omega: (M,) crank speed, rad/s.
        accelerations, poses: skip what a sweep does not need.
        loop: `SphericalLoop.of(geom)`, when the caller has it already.
    """
    loop = loop or SphericalLoop.of(geom)
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    x, xt = loop.columns(cos_t, sin_t)
    cos_p, sin_p, det, d_psi, s1, s2, s3, d_s3 = forms.first_order(x, xt, loop.sign)
    psi = np.arctan2(sin_p, cos_p)
    om = omega[:, None]
    if accelerations:
        dd_psi, dd_s3 = forms.second_order(x, xt, loop.coef[0], cos_p, sin_p, det, d_psi,
                                           s3, d_s3)
    else:
        dd_psi = dd_s3 = np.full_like(psi, np.nan)
    slides = np.stack([s1, s2, s3], axis=-1)
    rot = trans = angles = transforms = None
    if poses:
        rot, trans, angles, transforms = _poses(geom, loop, theta, (cos_t, sin_t),
                                                (cos_p, sin_p), psi, slides)
    return LoopState(
        theta=theta, rot=rot, trans=trans, joint_angles=angles, psi=psi, slides=slides,
        transforms=transforms,
        psi_rate=om * d_psi, psi_accel=om * om * dd_psi, slide3_rate=om * d_s3,
        slide3_accel=om * om * dd_s3, slide_det=det)


@dataclass(frozen=True)
class SphericalLoop:
    """The loop of M designs as bilinear forms a^T K b (module docstring), ready to evaluate.

    Attributes:
        coef: (3, 18, M, 1) the forms' matrices packed by columns: coef[i, 3 f + j] = K_f[i, j]
            for the forms f of `forms` (ROTATION, DET, TURN, SLIDE1..3), i over
            (1, cos theta, sin theta), j over (1, cos psi, sin psi).
        sign: (M, 1) the root of the rotation equation through psi = 0 at the reference.
        u1, u2, pin: (M, 3, 3) c1 and the crank pin as crank forms, c2 as a frame form.
        cos_twist: (M, 1, 1) cosine of the c1-c2 angle.
    """

    coef: np.ndarray
    sign: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    pin: np.ndarray
    cos_twist: np.ndarray

    @classmethod
    def of(cls, geom: ReferenceGeometry) -> SphericalLoop:
        c12 = np.asarray(geom.cos_twist_12, dtype=float)
        one = c12.size == 1
        rows = forms.coefficients(*_axes(geom, one), float(c12[0]) if one else c12)
        coef = np.array(rows).reshape(3, forms.FORM_ROWS, -1)[..., None]
        sign = forms.branch_sign(coef[0], coef[1])
        return cls(coef, sign, _crank_form(geom.u1), _frame_form(geom.u2, geom.u3),
                   _crank_form(geom.pin), c12[:, None, None])

    def extremes(self, theta: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Crank angles and values (rad) of the flapping extremes (M, 2) next to the samples
        theta[idx] (idx (M, 2)), by `forms.flap_newton`: exact to rounding."""
        k = self.coef[:, :9]
        seeds = (theta[idx], np.cos(theta)[idx], np.sin(theta)[idx])
        if len(idx) == 1:      # one design: plain numbers, one extreme after the other
            rows, sign = [tuple(k[i, :, 0, 0].tolist()) for i in range(3)], float(self.sign[0, 0])
            found = [forms.flap_newton(*rows, sign, *(float(a[0, e]) for a in seeds))
                     for e in range(idx.shape[1])]
            centre, cos_p, sin_p = np.array(found, dtype=float).T[:, None, :]
        else:
            centre, cos_p, sin_p = forms.flap_newton(k[0], k[1], k[2], self.sign, *seeds)
        return centre, np.arctan2(sin_p, cos_p)

    def columns(self, cos_t: np.ndarray, sin_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The form columns and their theta-derivatives at crank angles (N,): (18, M, N) each."""
        c = self.coef
        return (forms.linear(c[0], c[1], c[2], cos_t, sin_t),
                forms.linear_rate(c[1], c[2], cos_t, sin_t))


def _axes(geom: ReferenceGeometry, one: bool) -> list[tuple]:
    """The reference axes as 3-tuples of (M,) components for `forms.coefficients`, or of
    plain numbers for one design (`one`: the same arithmetic without numpy's cost per call)."""
    names = ("pin", "u1", "q2", "u2", "p3", "u3")
    if one:
        return [tuple(getattr(geom, name)[0].tolist()) for name in names]
    return [tuple(getattr(geom, name).T) for name in names]


def _crank_form(x: np.ndarray) -> np.ndarray:
    """Rz(theta) x = x_par + cos theta x_perp + sin theta (e_z x x): rows (M, 3, 3)."""
    par = x * EZ
    return np.stack([par, x - par, cross(EZ, x)], axis=-2)


def _frame_form(y: np.ndarray, u3: np.ndarray) -> np.ndarray:
    """Rot(u3, psi) y as rows (const, cos psi, sin psi), (M, 3, 3)."""
    par = dot(y, u3)[..., None] * u3
    return np.stack([par, y - par, cross(u3, y)], axis=-2)


def _poses(geom, loop, theta, crank, frame, psi, slides):
    """Rotations, translations and joint angles (M, N, ...) of the bodies, and the bodies'
    4 x 4 transforms (M, N, 3, 4, 4) they are views of.

    Every entry is linear in the products a_i b_j of a = (1, cos theta, sin theta) and
    b = (1, cos psi, sin psi), the rod's slide along c1 times a_i, and the frame's slide along
    c3 (`_pose_table`), so all of them are one matrix product per design.
    """
    cos_t, sin_t = (np.broadcast_to(x, psi.shape) for x in crank)
    cos_p, sin_p = frame
    a = np.stack([np.ones_like(cos_t), cos_t, sin_t], axis=-1)
    b = np.stack([np.ones_like(cos_p), cos_p, sin_p], axis=-1)
    basis = np.concatenate([(a[..., :, None] * b[..., None, :]).reshape(psi.shape + (9,)),
                            slides[..., :1] * a, slides[..., 2:3]], axis=-1)
    out = basis @ _pose_table(geom, loop)
    transforms = out[..., :48].reshape(psi.shape + (3, 4, 4))
    bodies = dict(zip(("crank", "rod", "frame"), np.moveaxis(transforms, -3, 0)))
    rot = {k: t[..., :3, :3] for k, t in bodies.items()}
    trans = {k: t[..., :3, 3] for k, t in bodies.items()}
    dots = out[..., 48:]
    c1 = _wrap(np.arctan2(dots[..., 0], dots[..., 1]) + theta) - theta
    c2 = np.arctan2(-dots[..., 2], dots[..., 3])
    angles = np.stack([np.broadcast_to(theta, psi.shape), c1, c2, psi], axis=-1)
    return rot, trans, angles, bodies


#: Rows of `_pose_table`: a_i b_j at 3 i + j, then the c1 slide times a_i, then the c3 slide.
_AB, _S1A, _S3 = 0, 9, 12


def _pose_table(geom: ReferenceGeometry, loop: SphericalLoop) -> np.ndarray:
    """(M, 13, 52): the crank's, rod's and frame's 4 x 4 transforms (48 columns) and the four
    dot products of the joint angles (`_joint_dots`) as linear maps of the pose basis.

    Crank: Rz(theta) = sum a_i Z_i. Frame: Rodrigues about the fixed c3, I + sin psi K +
    (1 - cos psi) K^2, translated by its slide along c3 less the turn of p3. Rod: its frame
    (c1, c2 normal to c1, c1 x c2) now against the same frame e0 at the reference,
    u1 e0_1^T + (v - c12 u1) e0_2^T / s12 + (u1 x v) e0_3^T / s12, with u1 = sum a_i U_i and
    v = sum b_j V_j, translated so the crank pin (slid along c1) stays on c1.
    """
    m = loop.u1.shape[0]
    u1f, pinf, vf = loop.u1, loop.pin, loop.u2                 # (M, 3, 3): rows i or j
    c12 = loop.cos_twist[:, 0, 0]
    s12 = np.sqrt(1.0 - c12 * c12)
    e1, e2, e3 = geom.u1, (geom.u2 - c12[:, None] * geom.u1) / s12[:, None], \
        cross(geom.u1, geom.u2) / s12[:, None]
    table = np.zeros((m, 13, 3, 4, 4))
    crank, rod, frame = table[:, :, 0], table[:, :, 1], table[:, :, 2]
    k = se3.hat(geom.u3)
    k2 = k @ k
    k2p3 = (k2 @ geom.p3[..., None])[..., 0]
    # Rows 0:9:3 are a_i (b_0 = 1), rows 0:3 are b_j (a_0 = 1).
    crank[:, 0:9:3, :3, :3] = _ROT_Z
    frame[:, 0:3, :3, :3] = np.stack([np.eye(3) + k2, -k2, k], axis=1)
    frame[:, 0:3, :3, 3] = np.stack([-k2p3, k2p3, -cross(geom.u3, geom.p3)], axis=1)
    frame[:, _S3, :3, 3] = geom.u3
    crank[:, 0, 3, 3] = rod[:, 0, 3, 3] = frame[:, 0, 3, 3] = 1.0
    inv = (1.0 / s12)[:, None]
    u1xv = cross(u1f[:, :, None, :], vf[:, None, :, :]).reshape(m, 9, 3)
    rod[:, 0:9, :3, :3] = _outer(u1xv, e3 * inv)
    rod[:, 0:9:3, :3, :3] += _outer(u1f, e1 - c12[:, None] * inv * e2)
    rod[:, 0:3, :3, :3] += _outer(vf, e2 * inv)
    rod[:, :, :3, 3] = -(rod[:, :, :3, :3] @ geom.pin[:, None, :, None])[..., 0]
    rod[:, 0:9:3, :3, 3] += pinf
    rod[:, _S1A:_S3, :3, 3] = u1f
    dots = _joint_dots(geom, loop, e1, e2, e3, c12, s12)
    return np.concatenate([table.reshape(m, 13, 48), dots], axis=-1)


def _joint_dots(geom, loop, e1, e2, e3, c12, s12) -> np.ndarray:
    """(M, 13, 4): the c1 and c2 turns' sines and cosines (up to a common factor) as linear
    maps of the pose basis.

    c1 turns the rod's reference frame e0 (carried by the crank) into its frame now about
    u1: atan2(v . Rz e0_3, v . Rz e0_2); c2 turns f0 = (u1_0 - c12 u2_0) / s12 (carried by the
    frame) into (u1 - c12 v) / s12 about v: atan2(-u1 . Rf e0_3, u1 . Rf f0) (each the
    dot products with what is normal to the axis dropped). Each is bilinear in a and b. The
    rod only rocks, so its turn on the crank is -theta plus a wobble under half a turn, and its
    turn in the frame stays under half a turn: both continuous without unwrapping.
    """
    f0 = (geom.u1 - c12[:, None] * geom.u2) / s12[:, None]
    crank_rows = _crank_form(np.stack([e3, e2], axis=1))              # (M, 2, 3, 3)
    frame_rows = _frame_form(np.stack([e3, f0], axis=1), geom.u3[:, None])
    out = np.zeros((len(e1), 13, 4))
    out[:, :9, :2] = np.einsum("mcik,mjk->mijc", crank_rows, loop.u2).reshape(-1, 9, 2)
    out[:, :9, 2:] = np.einsum("mik,mcjk->mijc", loop.u1, frame_rows).reshape(-1, 9, 2)
    return out


def _outer(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x y^T for vectors x (M, K, 3) and y (M, 3): (M, K, 3, 3)."""
    return x[..., :, None] * y[:, None, None, :]


_ROT_Z = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                   [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
                   [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi
