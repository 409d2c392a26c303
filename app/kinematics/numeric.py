"""An independent numerical solution of the same R-C-C-C loop, to check the closed form.

Unknowns per crank angle: the six joint variables x = (c1 turn, c1 slide, c2 turn, c2 slide,
c3 turn, c3 slide). Constraint: the product of the joint transforms around the loop, built from
the reference axis lines alone, is the identity. Damped least squares (Levenberg-Marquardt) with
a finite-difference Jacobian, with continuation over the crank cycle from the reference (x = 0).
Where the loop has an idle freedom (the planar reading: rod and frame slide together along the
parallel axes) the solution is taken with no component along it, the convention of the closed
form (idle slide held at 0); without that the continuation lets it drift. Rates come from
spectral derivatives of the periodic joint histories.
"""

from __future__ import annotations

import numpy as np

from . import se3
from .errors import DesignError
from .geometry import EZ, ReferenceGeometry
from .loop import LoopState

MAX_ITERATIONS = 60
TOLERANCE = 1e-13
FD_STEP = 1e-7
#: Singular values of the constraint Jacobian below this share of the largest one mark an idle
#: freedom (a finite-difference Jacobian resolves a true zero to about 1e-9).
IDLE_SHARE = 1e-6


def solve_numeric(geom: ReferenceGeometry, omega: float, theta: np.ndarray) -> LoopState:
    """Solve one design's loop at crank angles theta (N,) rad, increasing from 0, by
    continuation; returned as a batch of one, like the closed-form solvers."""
    x = np.zeros(6)
    prev = x.copy()
    out = np.empty((len(theta), 6))
    for k, th in enumerate(theta):
        guess = x + (x - prev) if k > 1 else x
        prev = x
        x = _without_idle(geom, th, _newton(geom, th, guess))
        out[k] = x
    return _state(geom, omega, theta, out)


def loop_residual(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> np.ndarray:
    """(12,) residual of the loop closure: rotation minus identity (9) and translation (3)."""
    t = _loop_transform(geom, theta, x)
    return np.concatenate([(t[:3, :3] - np.eye(3)).ravel(), t[:3, 3]])


def _jacobian(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> np.ndarray:
    """(12, 6) central-difference Jacobian of `loop_residual` in the joint variables."""
    jac = np.empty((12, 6))
    for i in range(6):
        dx = np.zeros(6)
        dx[i] = FD_STEP
        jac[:, i] = (loop_residual(geom, theta, x + dx)
                     - loop_residual(geom, theta, x - dx)) / (2 * FD_STEP)
    return jac


def _without_idle(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> np.ndarray:
    """x with its component along the loop's idle freedoms removed (the minimum-norm solution),
    where there are any and the loop stays closed without it; else x."""
    _, sv, vt = np.linalg.svd(_jacobian(geom, theta, x))
    idle = vt[sv < IDLE_SHARE * sv[0]]
    if idle.size == 0:
        return x
    trial = x - idle.T @ (idle @ x)
    r = loop_residual(geom, theta, trial)
    return trial if r @ r < TOLERANCE**2 else x


def _newton(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> np.ndarray:
    damping = 1e-10
    r = loop_residual(geom, theta, x)
    for _ in range(MAX_ITERATIONS):
        if r @ r < TOLERANCE**2:
            return x
        jac = _jacobian(geom, theta, x)
        step = np.linalg.solve(jac.T @ jac + damping * np.eye(6), -jac.T @ r)
        trial = x + step
        r_trial = loop_residual(geom, theta, trial)
        if r_trial @ r_trial < r @ r:
            x, r, damping = trial, r_trial, max(damping * 0.1, 1e-12)
        else:
            damping *= 100.0
    if r @ r < 1e-16:
        return x
    raise DesignError("jams", f"The numerical solver lost the loop at crank angle "
                      f"{np.degrees(theta):.2f} deg: the mechanism locks or jams there.")


def _motion(u: np.ndarray, p: np.ndarray, angle: float) -> np.ndarray:
    t = np.eye(4)
    rot = se3.rot_axis(u, np.array([angle]))[0]
    t[:3, :3] = rot
    t[:3, 3] = p - rot @ p
    return t


def _shift(u: np.ndarray, distance: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = distance * u
    return t


def _partials(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> dict[str, np.ndarray]:
    """World-from-body transforms of crank, rod and frame for joint variables x."""
    crank = _motion(EZ, np.zeros(3), theta)
    rod = crank @ _motion(geom.u1, geom.pin, x[0]) @ _shift(geom.u1, x[1])
    frame = _motion(geom.u3, geom.p3, x[4]) @ _shift(geom.u3, x[5])
    return {"crank": crank, "rod": rod, "frame": frame}


def _loop_transform(geom: ReferenceGeometry, theta: float, x: np.ndarray) -> np.ndarray:
    """Frame-from-rod through c2 must agree with the chain: F^-1 R = Rot(c2, x2) Shift(c2, x3)."""
    p = _partials(geom, theta, x)
    c2 = _motion(geom.u2, geom.q2, x[2]) @ _shift(geom.u2, x[3])
    return np.linalg.inv(p["frame"] @ c2) @ p["rod"]


def _state(geom: ReferenceGeometry, omega: float, theta: np.ndarray, x: np.ndarray
           ) -> LoopState:
    poses = [_partials(geom, th, xk) for th, xk in zip(theta, x)]
    rot = {b: np.stack([p[b][:3, :3] for p in poses]) for b in ("crank", "rod", "frame")}
    trans = {b: np.stack([p[b][:3, 3] for p in poses]) for b in ("crank", "rod", "frame")}
    psi, s3 = x[:, 4], x[:, 5]
    one = LoopState(
        theta=theta, psi=psi, rot=rot, trans=trans,
        joint_angles=np.column_stack([theta, x[:, 0], x[:, 2], psi]),
        slides=x[:, [1, 3, 5]],
        psi_rate=periodic_derivative(psi, omega, 1), psi_accel=periodic_derivative(psi, omega, 2),
        slide3_rate=periodic_derivative(s3, omega, 1),
        slide3_accel=periodic_derivative(s3, omega, 2))
    return one.batch_of_one()


def periodic_derivative(values: np.ndarray, omega: float, order: int) -> np.ndarray:
    """Spectral time derivative of samples over one period of angular frequency omega."""
    n = len(values)
    spectrum = np.fft.rfft(values)
    k = np.arange(len(spectrum))
    if n % 2 == 0:
        spectrum[-1] = 0.0 if order % 2 else spectrum[-1]
    return np.fft.irfft(spectrum * (1j * k * omega) ** order, n)
