"""What a loop solver returns: the joint variables, body poses and output rates over the crank.

The closed-form solvers (spatial and planar, batched over designs) and the numerical one fill
a `LoopState`; the `Cycle` is built from it by one function, so every method is judged by the
same outputs.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from . import se3


@dataclass(frozen=True)
class LoopState:
    """Closed-loop solution at N crank angles, relative to the reference assembly.

    Shapes below are for one design; a batch of M designs has a leading M axis on everything
    but `theta`.

    Attributes:
        theta: (N,) crank angle, rad.
        psi: (N,) flapping angle: the frame's turn about c3, rad.
        slides: (N, 3) slides of c1 (rod on crank), c2 (rod in frame), c3 (frame on ground), mm.
        psi_rate, psi_accel: (N,) flapping rate rad/s and acceleration rad/s^2.
        slide3_rate, slide3_accel: (N,) c3 slide rate mm/s and acceleration mm/s^2.
        joint_angles: (N, 4) turns of crank, c1, c2, c3 in the same senses, rad (or None).
        rot: body -> (N, 3, 3) world-from-body rotation, for "crank", "rod", "frame" (or None).
        trans: body -> (N, 3) world-from-body translation, mm (or None).
        slide_det: (N,) det [u1, v, u3] of the slide matrix (zero at a jam), or None where
            the reading has an idle slide (planar) or the method does not form it.
    """

    theta: np.ndarray
    psi: np.ndarray
    slides: np.ndarray
    psi_rate: np.ndarray
    psi_accel: np.ndarray
    slide3_rate: np.ndarray
    slide3_accel: np.ndarray
    joint_angles: np.ndarray | None = None
    rot: dict[str, np.ndarray] | None = None
    trans: dict[str, np.ndarray] | None = None
    slide_det: np.ndarray | None = None

    def at(self, i: int) -> LoopState:
        """Design i of a batched state."""
        return self._map(lambda v: v[i])

    def batch_of_one(self) -> LoopState:
        """This single-design state with a leading batch axis of length 1."""
        return self._map(lambda v: v[None])

    def _map(self, fn) -> LoopState:
        def apply(value):
            if value is None:
                return None
            if isinstance(value, dict):
                return {k: fn(v) for k, v in value.items()}
            return fn(value)
        return LoopState(theta=self.theta, **{f.name: apply(getattr(self, f.name))
                                              for f in fields(self) if f.name != "theta"})


def frame_point_motion(state: LoopState, points: np.ndarray, p3: np.ndarray,
                       u3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (mm), velocity (mm/s) and acceleration (mm/s^2) of points fixed to the frame.

    The frame turns about the fixed c3 line (point p3, unit direction u3) by psi and slides
    along it, so its spatial twist is psi_rate (u3; p3 x u3) + slide_rate (0; u3).

    Args:
        points: (K, 3) the points at the reference (one design), or (M, K, 3) for a batch.
        p3, u3: (3,) or (M, 3).

    Returns:
        position, velocity, acceleration, each (N, K, 3) (or (M, N, K, 3)).
    """
    # Broadcast shapes: points (..., 1, K, 3) against samples (..., N, 1, 3).
    points = points[..., None, :, :]
    p3, u3 = p3[..., None, None, :], u3[..., None, None, :]
    psi = state.psi[..., None]
    pos = (p3 + se3.turn(u3, np.cos(psi), np.sin(psi), points - p3)
           + state.slides[..., None, 2:3] * u3)
    moment = se3.cross(p3, u3)
    rate, accel = state.psi_rate[..., None, None], state.psi_accel[..., None, None]
    w = rate * u3
    v0 = rate * moment + state.slide3_rate[..., None, None] * u3
    vel = v0 + se3.cross(w, pos)
    acc = (accel * moment + state.slide3_accel[..., None, None] * u3
           + se3.cross(accel * u3, pos) + se3.cross(w, vel))
    return pos, vel, acc
