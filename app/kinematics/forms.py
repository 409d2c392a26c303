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


def coefficients(pin, u1, q2, u2, p3, u3, c12):
    """The forms' matrices of one design (or of arrays of designs) from its reference axes.

    Args:
        pin, u1, q2, u2, p3, u3: 3-tuples (x, y, z) of the reference geometry (numbers or
            arrays); c12: cosine of the c1-c2 angle.

    Returns:
        (k0, k1, k2): 18-tuples, k_i[3 f + j] = K_f[i, j] for the forms f = ROTATION, DET,
        TURN, SLIDE1..3 (i over 1, cos theta, sin theta; j over 1, cos psi, sin psi).

    The slides solve [u1, -v, -u3] s = p3 + R_f (q2 - p3) - pin - R_rod (q2 - pin) by
    Cramer's rule (rows v x u3, u1 x u3, v x u1 over D = u1 . (v x u3)); the rod carries
    q2 - pin as alpha u1 + beta v + gamma (u1 x v), which keeps every numerator bilinear.
    """
    arm, w = _sub(q2, p3), _sub(q2, pin)
    c23, s12sq = _dot(u2, u3), 1.0 - c12 * c12
    w1, w2 = _dot(w, u1), _dot(w, u2)
    alpha, beta = (w1 - c12 * w2) / s12sq, (w2 - c12 * w1) / s12sq
    gamma = _dot(w, _cross(u1, u2)) / s12sq
    v_rows, n_rows = _frame_rows(u2, u3), _frame_rows(_cross(u2, u3), u3)
    k_rot = _shift(_pair(u1, v_rows), -c12)
    k_det = _pair(u1, n_rows)
    k_turn = _pair((-u1[1], u1[0], 0.0 * u1[2]), v_rows)        # e_z x u1
    k_u13 = _pair_fixed(u1, u3)                                   # u1 . u3
    h3 = _cross(u3, p3)
    n1 = _kadd(_kadd(_ground_pair(h3, v_rows), _kscale(-1.0, _pair(pin, n_rows))),
               _kadd(_kscale(-alpha, k_det), _kscale(gamma, k_u13)))
    n1 = _shift(n1, _dot(arm, _cross(u2, u3)) - gamma * c12 * c23)
    n2 = _kadd(_kadd(_pair_fixed(u1, h3), _pair(u1, _frame_rows(_cross(u3, arm), u3))),
               _kadd(_kscale(-1.0, _pair_fixed(_cross(pin, u1), u3)),
                     _kadd(_kscale(beta, k_det), _kscale(gamma * c12, k_u13))))
    n2 = _shift(n2, -gamma * c23)
    p3_v = (_cross(p3, v_rows[0]), _cross(p3, v_rows[1]), _cross(p3, v_rows[2]))
    n3 = _kadd(_kadd(_pair(u1, p3_v), _pair(u1, _frame_rows(_cross(arm, u2), u3))),
               _kscale(-1.0, _pair(_cross(u1, pin), v_rows)))
    n3 = _shift(n3, gamma * s12sq)
    return (k_rot[0] + k_det[0] + k_turn[0] + n1[0] + n2[0] + n3[0],
            k_rot[1] + k_det[1] + k_turn[1] + n1[1] + n2[1] + n3[1],
            k_rot[2] + k_det[2] + k_turn[2] + n1[2] + n2[2] + n3[2])


def branch_sign(k0, k1):
    """+1 or -1: the root of the rotation equation that is psi = 0 at the reference."""
    x0 = k0[ROTATION] + k1[ROTATION]
    x1, x2 = k0[ROTATION + 1] + k1[ROTATION + 1], k0[ROTATION + 2] + k1[ROTATION + 2]
    plus = flap_cos_sin(x1, x2, -x0, 1.0)[0]
    minus = flap_cos_sin(x1, x2, -x0, -1.0)[0]
    return np.copysign(1.0, plus - minus)


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _frame_rows(y, u):
    """Rot(u, psi) y = par + cos psi (y - par) + sin psi (u x y), par = (y . u) u."""
    d = _dot(y, u)
    par = (d * u[0], d * u[1], d * u[2])
    return par, _sub(y, par), _cross(u, y)


def _crank_dot(x, y):
    """Rz(theta) x . y as (constant, cos theta, sin theta) parts."""
    return x[2] * y[2], x[0] * y[0] + x[1] * y[1], x[0] * y[1] - x[1] * y[0]


def _pair(x, rows):
    """K[i][j] = (crank part i of x) . rows[j]: a crank-carried x against frame rows."""
    a, b, c = _crank_dot(x, rows[0]), _crank_dot(x, rows[1]), _crank_dot(x, rows[2])
    return (a[0], b[0], c[0]), (a[1], b[1], c[1]), (a[2], b[2], c[2])


def _pair_fixed(x, y):
    """A crank-carried x against a fixed vector y."""
    d = _crank_dot(x, y)
    z = 0.0 * d[0]
    return (d[0], z, z), (d[1], z, z), (d[2], z, z)


def _ground_pair(x, rows):
    """A fixed vector x against frame rows."""
    r = (_dot(x, rows[0]), _dot(x, rows[1]), _dot(x, rows[2]))
    z = (0.0 * r[0], 0.0 * r[0], 0.0 * r[0])
    return r, z, z


def _kadd(a, b):
    return ((a[0][0] + b[0][0], a[0][1] + b[0][1], a[0][2] + b[0][2]),
            (a[1][0] + b[1][0], a[1][1] + b[1][1], a[1][2] + b[1][2]),
            (a[2][0] + b[2][0], a[2][1] + b[2][1], a[2][2] + b[2][2]))


def _kscale(k, a):
    return ((k * a[0][0], k * a[0][1], k * a[0][2]), (k * a[1][0], k * a[1][1], k * a[1][2]),
            (k * a[2][0], k * a[2][1], k * a[2][2]))


def _shift(a, d):
    """The matrix with d added to its constant entry K[0][0]."""
    return (a[0][0] + d, a[0][1], a[0][2]), a[1], a[2]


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
    det = form(x, DET, cos_p, sin_p)
    inv = 1.0 / det
    psi_rate = form(x, TURN, cos_p, sin_p) * inv
    s1 = form(x, SLIDE1, cos_p, sin_p) * inv
    s2 = form(x, SLIDE2, cos_p, sin_p) * inv
    s3 = form(x, SLIDE3, cos_p, sin_p) * inv
    det_rate = along(x, xt, DET, cos_p, sin_p, psi_rate)
    s3_rate = (along(x, xt, SLIDE3, cos_p, sin_p, psi_rate) - s3 * det_rate) * inv
    return cos_p, sin_p, det, psi_rate, s1, s2, s3, s3_rate


def flap_curvature(x, xt, sign):
    """cos psi, sin psi, d psi/d theta and d2 psi/d theta2 from the ROTATION, DET and TURN
    columns (x, xt as for `first_order`)."""
    cos_p, sin_p = flap_cos_sin(x[ROTATION + 1], x[ROTATION + 2], -x[ROTATION], sign)
    inv = 1.0 / form(x, DET, cos_p, sin_p)
    psi_rate = form(x, TURN, cos_p, sin_p) * inv
    return cos_p, sin_p, psi_rate, _psi_accel(x, xt, cos_p, sin_p, inv, psi_rate)


def second_order(x, xt, k0, cos_p, sin_p, det, psi_rate, s3, s3_rate):
    """Second theta-derivatives of the frame turn and the c3 slide (rad/rad^2, mm/rad^2).

    Args:
        x, xt: as for `first_order`; k0: the forms' constant coefficients K[0, j].
        cos_p, ..., s3_rate: what `first_order` returned.

    Along the cycle a form B(theta, psi(theta)) has B' = B_t + psi' B_p and
    B'' = B_tt + 2 psi' B_tp + psi'^2 B_pp + psi'' B_p, with B_tt = (k0 part) - B and
    B_pp = x0 - B; psi' = TURN / DET and s3 = SLIDE3 / DET follow by the quotient rule.
    """
    inv = 1.0 / det
    psi_accel = _psi_accel(x, xt, cos_p, sin_p, inv, psi_rate)
    det_1 = along(x, xt, DET, cos_p, sin_p, psi_rate)
    det_2 = _second(x, xt, k0, DET, cos_p, sin_p, psi_rate, psi_accel)
    n3_2 = _second(x, xt, k0, SLIDE3, cos_p, sin_p, psi_rate, psi_accel)
    s3_accel = (n3_2 - 2.0 * s3_rate * det_1 - s3 * det_2) * inv
    return psi_accel, s3_accel


def form(x, f, cos_p, sin_p):
    """Bilinear form f (its columns x[f], x[f + 1], x[f + 2]) at psi."""
    return bilinear(x[f], x[f + 1], x[f + 2], cos_p, sin_p)


def along(x, xt, f, cos_p, sin_p, psi_rate):
    """d/d theta of form f along the cycle: B_t + psi' B_p."""
    return (bilinear(xt[f], xt[f + 1], xt[f + 2], cos_p, sin_p)
            + psi_rate * bilinear_dpsi(x[f + 1], x[f + 2], cos_p, sin_p))


def _second(x, xt, k0, f, cos_p, sin_p, psi_rate, psi_accel):
    value = form(x, f, cos_p, sin_p)
    d_tt = bilinear(k0[f], k0[f + 1], k0[f + 2], cos_p, sin_p) - value
    d_tp = bilinear_dpsi(xt[f + 1], xt[f + 2], cos_p, sin_p)
    d_p = bilinear_dpsi(x[f + 1], x[f + 2], cos_p, sin_p)
    return d_tt + 2.0 * psi_rate * d_tp + psi_rate * psi_rate * (x[f] - value) + psi_accel * d_p


def _psi_accel(x, xt, cos_p, sin_p, inv, psi_rate):
    return (along(x, xt, TURN, cos_p, sin_p, psi_rate)
            - psi_rate * along(x, xt, DET, cos_p, sin_p, psi_rate)) * inv


#: Newton steps on d psi/d theta = 0 from the extreme sample (from half a sample spacing away
#: the extreme value is then exact to rounding for 36 samples or more and within 1e-12 deg for
#: 8; its crank angle within 1e-7 rad), and the largest step (rad): the series in `turn_by` is
#: exact to 3e-17 up to it, and the samples are at most 45 deg apart.
NEWTON_STEPS = 3
MAX_STEP = 0.4


def flap_newton(k0, k1, k2, sign, theta, cos_t, sin_t):
    """Crank angle (rad) and (cos psi, sin psi) of the flapping extreme next to theta.

    Newton on d psi/d theta = 0 (psi'' from `flap_curvature`), the crank direction
    (cos theta, sin theta) turned by each step with `turn_by`, so no trigonometry is needed.
    """
    for _ in range(NEWTON_STEPS):
        x, xt = rotation_columns(k0, k1, k2, cos_t, sin_t)
        rate, accel = flap_curvature(x, xt, sign)[2:]
        step = np.minimum(np.maximum(-rate * accel / (accel * accel + 1e-300), -MAX_STEP),
                          MAX_STEP)
        cos_t, sin_t = turn_by(cos_t, sin_t, step)
        theta = theta + step
    x = rotation_columns(k0, k1, k2, cos_t, sin_t)[0]
    cos_p, sin_p = flap_cos_sin(x[ROTATION + 1], x[ROTATION + 2], -x[ROTATION], sign)
    return theta, cos_p, sin_p


def turn_by(cos_t, sin_t, d):
    """(cos, sin) of theta + d from those of theta, |d| <= MAX_STEP, by the Taylor series."""
    d2 = d * d
    cd, sd = 1.0, 1.0
    for k in range(6):      # Horner, from the d^12 and d^13 terms down
        cd = 1.0 - d2 * _COS_SERIES[k] * cd
        sd = 1.0 - d2 * _SIN_SERIES[k] * sd
    sd = d * sd
    return cos_t * cd - sin_t * sd, sin_t * cd + cos_t * sd


#: 1 / ((2k + 1)(2k + 2)) and 1 / ((2k + 2)(2k + 3)) for k = 5..0: the ratios of successive
#: terms of the cosine and sine series.
_COS_SERIES = (1 / 132, 1 / 90, 1 / 56, 1 / 30, 1 / 12, 1 / 2)
_SIN_SERIES = (1 / 156, 1 / 110, 1 / 72, 1 / 42, 1 / 20, 1 / 6)


def pseudo_angle(cos_p, sin_p):
    """A number that grows with psi over (-pi, pi] (for finding the extreme samples)."""
    return sin_p + (cos_p < 0.0) * (np.copysign(2.0, sin_p) - 2.0 * sin_p)


def rotation_columns(k0, k1, k2, c, s):
    """The ROTATION, DET and TURN columns and their theta-rates, as 9-tuples."""
    return ((linear(k0[0], k1[0], k2[0], c, s), linear(k0[1], k1[1], k2[1], c, s),
             linear(k0[2], k1[2], k2[2], c, s), linear(k0[3], k1[3], k2[3], c, s),
             linear(k0[4], k1[4], k2[4], c, s), linear(k0[5], k1[5], k2[5], c, s),
             linear(k0[6], k1[6], k2[6], c, s), linear(k0[7], k1[7], k2[7], c, s),
             linear(k0[8], k1[8], k2[8], c, s)),
            (0.0 * c, 0.0 * c, 0.0 * c, linear_rate(k1[3], k2[3], c, s),
             linear_rate(k1[4], k2[4], c, s), linear_rate(k1[5], k2[5], c, s),
             linear_rate(k1[6], k2[6], c, s), linear_rate(k1[7], k2[7], c, s),
             linear_rate(k1[8], k2[8], c, s)))


def columns(k0, k1, k2, c, s):
    """All 18 columns and the theta-rates `first_order` reads, as 18-tuples (one design)."""
    rot, rot_t = rotation_columns(k0, k1, k2, c, s)
    z = 0.0 * c
    return (rot + (linear(k0[9], k1[9], k2[9], c, s), linear(k0[10], k1[10], k2[10], c, s),
                   linear(k0[11], k1[11], k2[11], c, s), linear(k0[12], k1[12], k2[12], c, s),
                   linear(k0[13], k1[13], k2[13], c, s), linear(k0[14], k1[14], k2[14], c, s),
                   linear(k0[15], k1[15], k2[15], c, s), linear(k0[16], k1[16], k2[16], c, s),
                   linear(k0[17], k1[17], k2[17], c, s)),
            rot_t + (z, z, z, z, z, z, linear_rate(k1[15], k2[15], c, s),
                     linear_rate(k1[16], k2[16], c, s), linear_rate(k1[17], k2[17], c, s)))


def speed_squared(radius, psi_rate, slide_rate):
    """Squared speed of a frame point at `radius` from c3: (R psi')^2 + (c3 slide')^2."""
    turn = radius * psi_rate
    return turn * turn + slide_rate * slide_rate
