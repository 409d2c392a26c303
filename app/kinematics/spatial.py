"""Closed-form solution of the R-C-C-C loop when its rotations form a spherical four-bar.

Used for the spatial and table-1 readings (docs/model.md section 3). Every quantity is a ratio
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
    rot = trans = angles = None
    if poses:
        rot, trans, angles = _poses(geom, loop, theta, (cos_t, sin_t), (cos_p, sin_p), psi,
                                    slides)
    return LoopState(
        theta=theta, rot=rot, trans=trans, joint_angles=angles, psi=psi, slides=slides,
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
    """Rotations, translations and joint angles (M, N, ...) of the bodies.

    Each is linear in the crank's a = (1, cos theta, sin theta), the frame's
    b = (1, cos psi, sin psi), or their products a_i b_j, with coefficients fixed per design
    (`_pose_tables`): a few products over short sums per design, no 3 x 3 algebra per sample.
    """
    cos_t, sin_t = crank
    cos_p, sin_p = frame
    a = np.stack([np.ones_like(cos_t), cos_t, sin_t], axis=-1)                  # (N, 3)
    b = np.stack([np.ones_like(cos_p), cos_p, sin_p], axis=-1)                  # (M, N, 3)
    ab = (a[:, :, None] * b[..., None, :]).reshape(psi.shape + (9,))
    t = _pose_tables(geom, loop)
    shape = psi.shape + (3, 3)
    crank_rot = np.einsum("ni,ic->nc", a, _ROT_Z.reshape(3, 9)).reshape(-1, 3, 3)
    rot = {"crank": np.broadcast_to(crank_rot, shape),
           "rod": np.einsum("mnk,mkc->mnc", ab, t.rod_rot).reshape(shape),
           "frame": np.einsum("mnj,mjc->mnc", b, t.frame_rot).reshape(shape)}
    u1 = np.einsum("ni,mic->mnc", a, loop.u1)
    trans = {"crank": np.zeros(psi.shape + (3,)),
             "rod": np.einsum("mnk,mkc->mnc", ab, t.rod_trans) + slides[..., :1] * u1,
             "frame": np.einsum("mnj,mjc->mnc", b, t.frame_trans)
             + slides[..., 2:3] * geom.u3[:, None]}
    dots = np.einsum("mnk,mkc->mnc", ab, t.dots)
    c1 = _wrap(np.arctan2(dots[..., 0], dots[..., 1]) + theta) - theta
    c2 = np.arctan2(-dots[..., 2], dots[..., 3])
    angles = np.stack([np.broadcast_to(theta, psi.shape), c1, c2, psi], axis=-1)
    return rot, trans, angles


@dataclass(frozen=True)
class _PoseTables:
    """Coefficients of the poses per design: over a_i b_j (row 3 i + j), rod_rot (M, 9, 9),
    rod_trans (M, 9, 3) and dots (M, 9, 4); over b_j, frame_rot (M, 3, 9) and
    frame_trans (M, 3, 3)."""

    rod_rot: np.ndarray
    rod_trans: np.ndarray
    dots: np.ndarray
    frame_rot: np.ndarray
    frame_trans: np.ndarray


def _pose_tables(geom: ReferenceGeometry, loop: SphericalLoop) -> _PoseTables:
    """The poses' coefficients (`_PoseTables`).

    Crank: Rz(theta) = sum a_i Z_i. Frame: Rodrigues about the fixed c3, I + sin psi K +
    (1 - cos psi) K^2, translated by its slide along c3 less the turn of p3. Rod: its frame
    (c1, c2 normal to c1, c1 x c2) now against the same frame e0 at the reference,
    u1 e0_1^T + (v - c12 u1) e0_2^T / s12 + (u1 x v) e0_3^T / s12, with u1 = sum a_i U_i and
    v = sum b_j V_j, translated so the crank pin (then slid along c1) stays on c1.
    """
    m = loop.u1.shape[0]
    u1f, vf = loop.u1, loop.u2                                 # (M, 3, 3): rows i or j
    c12 = loop.cos_twist[:, 0, 0]
    s12 = np.sqrt(1.0 - c12 * c12)
    inv = (1.0 / s12)[:, None]
    e1, e2, e3 = geom.u1, (geom.u2 - c12[:, None] * geom.u1) * inv, \
        cross(geom.u1, geom.u2) * inv
    k = se3.hat(geom.u3)
    k2 = k @ k
    k2p3 = (k2 @ geom.p3[..., None])[..., 0]
    frame_rot = np.stack([np.eye(3) + k2, -k2, k], axis=1).reshape(m, 3, 9)
    frame_trans = np.stack([-k2p3, k2p3, -cross(geom.u3, geom.p3)], axis=1)
    rod = _outer(cross(u1f[:, :, None, :], vf[:, None, :, :]).reshape(m, 9, 3), e3 * inv)
    rod[:, 0:9:3] += _outer(u1f, e1 - c12[:, None] * inv * e2)       # rows a_i b_0
    rod[:, 0:3] += _outer(vf, e2 * inv)                               # rows a_0 b_j
    rod_trans = -np.einsum("mkij,mj->mki", rod, geom.pin)
    rod_trans[:, 0:9:3] += loop.pin
    return _PoseTables(rod.reshape(m, 9, 9), rod_trans, _joint_dots(geom, loop, e2, e3, c12,
                                                                      s12), frame_rot,
                       frame_trans)


def _joint_dots(geom, loop, e2, e3, c12, s12) -> np.ndarray:
    """(M, 9, 4): the c1 and c2 turns' sines and cosines (up to a common factor) over the
    products a_i b_j.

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
    return np.concatenate(
        [np.einsum("mcik,mjk->mijc", crank_rows, loop.u2).reshape(-1, 9, 2),
         np.einsum("mik,mcjk->mijc", loop.u1, frame_rows).reshape(-1, 9, 2)], axis=-1)


def _outer(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x y^T for vectors x (M, K, 3) and y (M, 3): (M, K, 3, 3)."""
    return x[..., :, None] * y[:, None, None, :]


_ROT_Z = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                   [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
                   [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])


def _wrap(a):
    return (a + np.pi) % (2.0 * np.pi) - np.pi
