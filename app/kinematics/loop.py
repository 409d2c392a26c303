"""What a loop solver returns: the joint variables, body poses and output rates over the crank.

Both closed-form solvers (spatial and planar) and the numerical one fill a `LoopState`; the
`Cycle` is built from it by one function, so every method is judged by the same outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import se3


@dataclass(frozen=True)
class LoopState:
    """Closed-loop solution at N crank angles, relative to the reference assembly.

    Attributes:
        theta: (N,) crank angle, rad.
        rot: body -> (N, 3, 3) world-from-body rotation, for "crank", "rod", "frame".
        trans: body -> (N, 3) world-from-body translation, mm.
        joint_angles: (N, 4) rotations of crank, c1, c2, c3, rad. c1: rod relative to crank
            about c1; c2: rod relative to frame about c2; c3: frame relative to ground (= psi).
        slides: (N, 3) slides of c1, c2, c3 in mm, same senses as the angles.
        psi_rate, psi_accel: (N,) flapping rate rad/s and acceleration rad/s^2.
        slide3_rate, slide3_accel: (N,) c3 slide rate mm/s and acceleration mm/s^2.
        slide_det: (N,) det [u1, v, u3] of the slide matrix (zero at a jam), or None where
            the reading has an idle slide (planar) or the method does not form it.
    """

    theta: np.ndarray
    rot: dict[str, np.ndarray]
    trans: dict[str, np.ndarray]
    joint_angles: np.ndarray
    slides: np.ndarray
    psi_rate: np.ndarray
    psi_accel: np.ndarray
    slide3_rate: np.ndarray
    slide3_accel: np.ndarray
    slide_det: np.ndarray | None = None

    @property
    def psi(self) -> np.ndarray:
        return self.joint_angles[:, 3]


def frame_point_motion(state: LoopState, point_ref: np.ndarray, p3: np.ndarray,
                       u3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (mm), velocity (mm/s) and acceleration (mm/s^2) of points fixed to the frame.

    The frame turns about the fixed c3 line (point p3, unit direction u3) by psi and slides
    along it, so its spatial twist is psi_rate (u3; p3 x u3) + slide_rate (0; u3).

    Args:
        point_ref: (K, 3) the points at the reference, mm.

    Returns:
        position, velocity, acceleration, each (N, K, 3).
    """
    pos = np.einsum("nij,kj->nki", state.rot["frame"], point_ref) + state.trans["frame"][:, None]
    moment = se3.cross(p3, u3)
    w = (state.psi_rate[:, None] * u3)[:, None]
    v0 = (state.psi_rate[:, None] * moment + state.slide3_rate[:, None] * u3)[:, None]
    dw = (state.psi_accel[:, None] * u3)[:, None]
    dv0 = (state.psi_accel[:, None] * moment + state.slide3_accel[:, None] * u3)[:, None]
    vel = v0 + se3.cross(w, pos)
    acc = dv0 + se3.cross(dw, pos) + se3.cross(w, vel)
    return pos, vel, acc
