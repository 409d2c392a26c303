"""Bilinear forms of the crank turn and the frame turn: the arithmetic of the spherical loop.

The crank turns by theta about the crank axis, the frame by psi about c3. A vector the crank
carries is linear in a = (1, cos theta, sin theta), one the frame carries is linear in
b = (1, cos psi, sin psi), so a dot or triple product of the two is a bilinear form a^T K b with
a 3 x 3 matrix K per design. `spatial` writes every quantity of the loop this way.

Each function here is plain arithmetic on its arguments, which may be numbers or arrays that
broadcast: the single-design solver calls them on arrays (N,) or (M, N), the sweep's compiled
loop (`sweep_kernel`) on numbers, so both run the same operations in the same order and agree
to the last bit. Angles in rad; derivatives are with respect to the crank angle theta.
"""

from __future__ import annotations

import numpy as np

#: Rows of the packed form table (`spatial.SphericalLoop.coef`): three columns per bilinear form.
ROTATION, DET, TURN, SLIDE1, SLIDE2, SLIDE3 = 0, 3, 6, 9, 12, 15
FORM_ROWS = 18


def linear(k0, k1, k2, cos_t, sin_t):
    """k0 + k1 cos theta + k2 sin theta: one column of a bilinear form at the crank angle."""
    return k0 + k1 * cos_t + k2 * sin_t


def linear_rate(k1, k2, cos_t, sin_t):
    """d/d theta of `linear(k0, k1, k2, ...)`."""
    return k2 * cos_t - k1 * sin_t


def flap_cos_sin(p, q, r, sign):
    """cos psi and sin psi of the root of p cos psi + q sin psi = r on the branch `sign` (+-1).

    psi = atan2(q, p) + sign * acos(r / rho), rho = hypot(p, q), written without trigonometry.
    """
    rho2 = p * p + q * q
    h = sign * np.sqrt(np.maximum(rho2 - r * r, 0.0))
    inv = 1.0 / rho2
    return (p * r - q * h) * inv, (q * r + p * h) * inv


def bilinear(x0, x1, x2, cos_p, sin_p):
    """The form x0 + x1 cos psi + x2 sin psi, its columns x taken at the crank angle."""
    return x0 + x1 * cos_p + x2 * sin_p


def bilinear_dpsi(x1, x2, cos_p, sin_p):
    """d/d psi of `bilinear(x0, x1, x2, ...)`."""
    return x2 * cos_p - x1 * sin_p


def first_order(x, xt, sign):
    """Frame turn, slides and their first derivatives from the form columns at one crank angle.

    Args:
        x: the 18 form columns `linear(...)` (indexable: x[k] a number or an array).
        xt: their theta-derivatives `linear_rate(...)` (only those of DET and SLIDE3 are read).
        sign: the assembly branch of the rotation equation (+-1).

    Returns:
        cos psi, sin psi, det [u1, -v, -u3], d psi/d theta, slides c1, c2, c3 (mm) and
        d(c3 slide)/d theta (mm/rad).
    """
    cos_p, sin_p = flap_cos_sin(x[ROTATION + 1], x[ROTATION + 2], -x[ROTATION], sign)
    det = bilinear(x[DET], x[DET + 1], x[DET + 2], cos_p, sin_p)
    inv = 1.0 / det
    psi_rate = bilinear(x[TURN], x[TURN + 1], x[TURN + 2], cos_p, sin_p) * inv
    s1 = bilinear(x[SLIDE1], x[SLIDE1 + 1], x[SLIDE1 + 2], cos_p, sin_p) * inv
    s2 = bilinear(x[SLIDE2], x[SLIDE2 + 1], x[SLIDE2 + 2], cos_p, sin_p) * inv
    s3 = bilinear(x[SLIDE3], x[SLIDE3 + 1], x[SLIDE3 + 2], cos_p, sin_p) * inv
    det_rate = (bilinear(xt[DET], xt[DET + 1], xt[DET + 2], cos_p, sin_p)
                + psi_rate * bilinear_dpsi(x[DET + 1], x[DET + 2], cos_p, sin_p))
    n3_rate = (bilinear(xt[SLIDE3], xt[SLIDE3 + 1], xt[SLIDE3 + 2], cos_p, sin_p)
               + psi_rate * bilinear_dpsi(x[SLIDE3 + 1], x[SLIDE3 + 2], cos_p, sin_p))
    s3_rate = (n3_rate - s3 * det_rate) * inv
    return cos_p, sin_p, det, psi_rate, s1, s2, s3, s3_rate


def second_order(x, xt, k0, cos_p, sin_p, det, psi_rate, s3, s3_rate):
    """Second theta-derivatives of the frame turn and the c3 slide (rad/rad^2, mm/rad^2).

    Args:
        x, xt: as for `first_order`; k0: the forms' constant columns (their values where
            cos theta = sin theta = 0 less the sine and cosine parts: K[0, j]).
        cos_p, ..., s3_rate: what `first_order` returned.

    Along the cycle a form B(theta, psi(theta)) has B' = B_t + psi' B_p and
    B'' = B_tt + 2 psi' B_tp + psi'^2 B_pp + psi'' B_p, with B_tt = (k0 part) - B and
    B_pp = x0 - B; psi' = TURN / DET and s3 = SLIDE3 / DET follow by the quotient rule.
    """
    def parts(f):
        value = bilinear(x[f], x[f + 1], x[f + 2], cos_p, sin_p)
        d_t = bilinear(xt[f], xt[f + 1], xt[f + 2], cos_p, sin_p)
        d_p = bilinear_dpsi(x[f + 1], x[f + 2], cos_p, sin_p)
        d_tp = bilinear_dpsi(xt[f + 1], xt[f + 2], cos_p, sin_p)
        d_tt = bilinear(k0[f], k0[f + 1], k0[f + 2], cos_p, sin_p) - value
        return d_t + psi_rate * d_p, d_tt + 2.0 * psi_rate * d_tp + psi_rate * psi_rate * (
            x[f] - value), d_p

    inv = 1.0 / det
    det_1, det_2, det_p = parts(DET)
    turn_1 = parts(TURN)[0]
    psi_accel = (turn_1 - psi_rate * det_1) * inv
    det_2 = det_2 + psi_accel * det_p
    n3_1, n3_2, n3_p = parts(SLIDE3)
    n3_2 = n3_2 + psi_accel * n3_p
    s3_accel = (n3_2 - 2.0 * s3_rate * det_1 - s3 * det_2) * inv
    return psi_accel, s3_accel


def speed_squared(radius, psi_rate, slide_rate):
    """Squared speed of a frame point at `radius` from c3: (R psi')^2 + (c3 slide')^2."""
    turn = radius * psi_rate
    return turn * turn + slide_rate * slide_rate
