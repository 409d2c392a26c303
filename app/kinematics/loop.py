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
        return LoopState(theta=self.theta, **{name: apply(getattr(self, name))
                                              for name in _PER_DESIGN})


def frame_point_motion(state: LoopState, points: np.ndarray, p3: np.ndarray,
                       u3: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (mm), velocity (mm/s) and acceleration (mm/s^2) of points fixed to the frame.

    The frame turns about the fixed c3 line (point p3, unit direction u3) by psi and slides
    along it by s. With y = x - p3 split into y_par along u3, y_perp normal to it and
    y_side = u3 x y, a frame point is at p3 + y_par + s u3 + r, r = cos psi y_perp +
    sin psi y_side, and (as u3 x r = t = cos psi y_side - sin psi y_perp, u3 x t = -r)
    it moves at psi' t + s' u3 and accelerates at psi'' t - psi'^2 r + s'' u3.

    Args:
        points: (K, 3) the points at the reference (one design), or (M, K, 3) for a batch.
        p3, u3: (3,) or (M, 3).

    Returns:
        position, velocity, acceleration, each (N, K, 3) (or (M, N, K, 3)).
    """
    # Broadcast shapes: points (..., 1, K, 3) against samples (..., N, 1, 1).
    u3 = u3[..., None, :]
    y = points - p3[..., None, :]
    along = np.sum(y * u3, axis=-1, keepdims=True) * u3
    perp, side = y - along, se3.cross(u3, y)
    perp, side, u3 = perp[..., None, :, :], side[..., None, :, :], u3[..., None, :, :]
    psi = state.psi[..., None, None]
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    r, t = cos_p * perp + sin_p * side, cos_p * side - sin_p * perp
    rate, accel = state.psi_rate[..., None, None], state.psi_accel[..., None, None]
    pos = (p3[..., None, :] + along)[..., None, :, :] + r \
        + state.slides[..., None, 2:3] * u3
    vel = rate * t + state.slide3_rate[..., None, None] * u3
    acc = accel * t - (rate * rate) * r + state.slide3_accel[..., None, None] * u3
    return pos, vel, acc


#: The fields of a `LoopState` with a leading batch axis (all but theta).
_PER_DESIGN = tuple(f.name for f in fields(LoopState) if f.name != "theta")

