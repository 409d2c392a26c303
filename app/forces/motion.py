"""How each body moves: angular velocity and acceleration, centre-of-mass motion, joint lines.

Read from a solved turn, never solved again: the poses give where each body is, the flapping
rate and acceleration give the frame's turn about c3, the c3 slide rate and acceleration its
slide (a point of the frame moves along c3 only by that slide, so the tips' velocity and
acceleration along c3 are exactly those). The crank turns at the constant Omega about z.
The rod is between: its angular velocity is the crank's plus a turn about c1, and equally the
frame's plus a turn about c2, which fixes both turn rates; its velocity and acceleration
follow from the same two ways of reaching it (relative motion in the crank's and the frame's
moving frames, Coriolis terms included). Each step is a 3-vector equation in two unknowns
along c1 and c2, which are never parallel; the component the two cannot absorb is zero by
the loop closure the kinematics solved.

Batched over M designs and N samples; SI units inside (m, m/s, m/s^2, rad/s, rad/s^2).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..kinematics import Cycle
from ..kinematics.geometry import EZ, ReferenceGeometry, design_geometry
from ..kinematics.se3 import cross, dot

MM = 1e-3


@dataclass(frozen=True)
class Kinematics:
    """A solved turn of M designs, as the dynamics reads it.

    Attributes:
        omega: (M,) crank rate, rad/s.
        rot: body -> (M, N, 3, 3) world-from-body rotation relative to the reference.
        trans: body -> (M, N, 3) translation, m.
        psi_rate, psi_accel: (M, N) rad/s, rad/s^2.
        slide3_rate, slide3_accel: (M, N) the frame's slide along c3, m/s and m/s^2.
        geom: the reference axes (fields (M, 3), mm).
    """

    omega: np.ndarray
    rot: dict[str, np.ndarray]
    trans: dict[str, np.ndarray]
    psi_rate: np.ndarray
    psi_accel: np.ndarray
    slide3_rate: np.ndarray
    slide3_accel: np.ndarray
    geom: ReferenceGeometry


def cycle_kinematics(cycle: Cycle, geom: ReferenceGeometry | None = None) -> Kinematics:
    """The `Kinematics` (batch of one) of a solved `Cycle`.

    Args:
        geom: the design's reference geometry as a batch of one (`build_geometry`), when the
            caller has it.
    """
    if geom is None:
        geom, _ = design_geometry(cycle.design)
    u3 = geom.u3[0]
    poses = {b: T[None] for b, T in cycle.poses.items()}
    return Kinematics(
        omega=np.array([cycle.design.crank_rad_s]),
        rot={b: T[..., :3, :3] for b, T in poses.items()},
        trans={b: T[..., :3, 3] * MM for b, T in poses.items()},
        psi_rate=cycle.flap_rate_rad_s[None], psi_accel=cycle.flap_accel_rad_s2[None],
        slide3_rate=(cycle.lever_tip_velocity_m_s @ u3)[None],
        slide3_accel=(cycle.lever_tip_accel_m_s2 @ u3)[None], geom=geom)


@dataclass(frozen=True)
class BodyMotion:
    """One body over the turn, (M, N, 3) each, ground frame, SI.

    Attributes:
        omega, alpha: angular velocity and acceleration.
        com, com_velocity, com_accel: centre of mass, its velocity and acceleration.
    """

    omega: np.ndarray
    alpha: np.ndarray
    com: np.ndarray
    com_velocity: np.ndarray
    com_accel: np.ndarray


@dataclass(frozen=True)
class Motion:
    """Every body's motion and where the joint lines are now, (M, N, 3) each, SI.

    Attributes:
        bodies: "crank", "rod", "frame" -> `BodyMotion`.
        u1, v, u3: directions of c1, c2, c3 (the crank axis is z).
        pin, q2, p3: points on c1 (carried by the crank), c2 and c3 (carried by the frame).
        frame_rot: (M, N, 3, 3) the frame's rotation; lever_dir: (M, 3) the span direction
            at the reference.
    """

    bodies: dict[str, BodyMotion]
    u1: np.ndarray
    v: np.ndarray
    u3: np.ndarray
    pin: np.ndarray
    q2: np.ndarray
    p3: np.ndarray
    frame_rot: np.ndarray
    lever_dir: np.ndarray

    @functools.cached_property
    def span(self) -> np.ndarray:
        """The wing's span direction now (M, N, 3) (made on first use: a map needs none)."""
        return _apply(self.frame_rot, self.lever_dir)


def body_motion(kin: Kinematics, com0_mm: dict[str, np.ndarray]) -> Motion:
    """The motion of every body of M designs, their centres of mass at the reference given
    (body -> (M, 3) mm)."""
    g = kin.geom
    rot, trans = kin.rot, kin.trans

    def carried(body: str, point_mm: np.ndarray) -> np.ndarray:
        return _apply(rot[body], point_mm * MM) + trans[body]

    u1 = _apply(rot["crank"], g.u1)
    v = _apply(rot["frame"], g.u2)
    u3 = np.broadcast_to(g.u3[:, None, :], u1.shape)
    pin, q2, p3 = carried("crank", g.pin), carried("frame", g.q2), carried("frame", g.p3)
    coms = {b: carried(b, com0_mm[b]) for b in ("crank", "rod", "frame")}

    om = kin.omega[:, None, None]
    rate, accel = kin.psi_rate[..., None], kin.psi_accel[..., None]
    w_crank = np.broadcast_to(om * EZ, u1.shape)
    w_frame, a_frame = rate * u3, accel * u3

    def frame_at(x):       # velocity and acceleration of the frame's points x (m)
        return hinge_point_motion(x, p3, u3, kin.psi_rate, kin.psi_accel, kin.slide3_rate,
                                  kin.slide3_accel)

    v_frame_pin, a_frame_pin = frame_at(pin)
    along = _Pair(u1, -v)      # every unknown pair below: x along c1, y along -c2
    # Rod turn: w_rod = w_crank + a1 u1 = w_frame + b2 v.
    a1, b2 = along.solve(w_frame - w_crank)
    w_rod = w_crank + a1 * u1
    ez_u1 = _ez_cross(u1)
    da1, db2 = along.solve(a_frame + b2 * rate * cross(u3, v) - a1 * om * ez_u1)
    a_rod = da1 * u1 + a1 * om * ez_u1
    # Rod velocity at the pin: over the crank (slide s1 along c1) = over the frame (s2, c2).
    v_pin_crank = om * _ez_cross(pin)
    v_arm = cross(v, pin - q2)
    turn2 = b2 * v_arm
    ds1, ds2 = along.solve(v_frame_pin + turn2 - v_pin_crank)
    v_pin = v_pin_crank + ds1 * u1
    # Acceleration of the rod's point at the pin, both ways (relative + Coriolis).
    rel2 = turn2 + ds2 * v
    centripetal = -om**2 * _flat(pin)
    coriolis1 = 2.0 * ds1 * om * ez_u1
    rhs = (a_frame_pin + 2.0 * rate * cross(u3, rel2) + db2 * v_arm + b2 * cross(v, rel2)
           - centripetal - coriolis1)
    dds1, _ = along.solve(rhs)
    a_pin = centripetal + coriolis1 + dds1 * u1

    r = coms["rod"] - pin
    w_r = dot(w_rod, r)[..., None]
    rod_v = v_pin + cross(w_rod, r)
    rod_a = a_pin + cross(a_rod, r) + w_rod * w_r - r * dot(w_rod, w_rod)[..., None]
    crank_c = coms["crank"]
    bodies = {
        "crank": BodyMotion(w_crank, np.zeros_like(u1), crank_c, om * _ez_cross(crank_c),
                            -om**2 * _flat(crank_c)),
        "rod": BodyMotion(w_rod, a_rod, coms["rod"], rod_v, rod_a),
        "frame": BodyMotion(w_frame, a_frame, coms["frame"], *frame_at(coms["frame"])),
    }
    return Motion(bodies, u1, v, u3, pin, q2, p3, rot["frame"], g.lever_dir)


def hinge_point_motion(x, point, axis, rate, accel, slide_rate, slide_accel):
    """Velocity and acceleration (M, N, 3) of the points x (M, N, 3) of a body that turns
    about a fixed line (a point on it, unit axis (M, N, 3)) at rate and acceleration (M, N)
    and slides along it (m/s, m/s^2)."""
    turn = cross(axis, x - point)                    # axis x r
    rate, accel = rate[..., None], accel[..., None]
    velocity = rate * turn + slide_rate[..., None] * axis
    acc = accel * turn + rate**2 * cross(axis, turn) + slide_accel[..., None] * axis
    return velocity, acc


def _ez_cross(x: np.ndarray) -> np.ndarray:
    """e_z x x for vectors (..., 3)."""
    out = np.empty_like(x)
    out[..., 0], out[..., 1], out[..., 2] = -x[..., 1], x[..., 0], 0.0
    return out


def _flat(x: np.ndarray) -> np.ndarray:
    """x without its z component: -e_z x (e_z x x)."""
    out = x.copy()
    out[..., 2] = 0.0
    return out


class _Pair:
    """Solves x a + y b = r in the least-squares sense for unit a, b (M, N, 3) that are never
    parallel (x, y (M, N, 1)); the part of r normal to both is what the loop closure zeroes."""

    def __init__(self, a: np.ndarray, b: np.ndarray):
        self.a, self.b = a, b
        self.ab = dot(a, b)
        self.det = 1.0 - self.ab * self.ab

    def solve(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ar, br = dot(self.a, r), dot(self.b, r)
        return (((ar - self.ab * br) / self.det)[..., None],
                ((br - self.ab * ar) / self.det)[..., None])


def _apply(rot: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Rotations (M, N, 3, 3) applied to one vector per design (M, 3) -> (M, N, 3)."""
    return np.einsum("mnij,mj->mni", rot, vec)
