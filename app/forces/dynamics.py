"""Inverse dynamics of the loop: the motor torque and the four joint reactions
(docs/model.md, "Forces").

Per sample, 3 bodies x 6 Newton-Euler equations (forces, and moments about each body's centre
of mass) in 18 unknowns: the motor torque about +z on the crank, the crank bearing's force (3)
and moment normal to z (2), and for each cylindrical joint a force and a moment normal to its
axis (2 + 2). Ideal joints: no force along a C axis, no moment about any joint axis except the
motor's. The system is square and block triangular (the crank's own unknowns act on the crank
alone): it is solved for all samples at once, the rod and frame's 12 x 12 block, then the
crank's 6 x 6 (`np.linalg.solve` on stacks), unknowns and moment equations scaled by a
length of 10 mm so that its condition number means something. The planar reading's idle
slide (rod and frame can slide together along the parallel axes, nothing holds them there)
makes it singular: it is solved in the least-squares sense, which leaves exactly their weight
along the axes unbalanced.

`power_balance` is the second way to the motor torque, without the system: the motor's power
is the rate of kinetic energy, plus the power against gravity, plus the power the air takes
(ideal joints do no work). The force maps use it; the tests hold the two to each other.

Batched: M designs x N samples, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics import BODIES
from ..kinematics.geometry import EZ
from ..kinematics.se3 import cross, dot
from .aero import AeroLoads
from .mass import MassBatch
from .motion import Motion

G = 9.81                      # m/s^2, along -z
SCALE_M = 0.01                # the length that scales moments in the system
JOINTS = ("crank", "c1", "c2", "c3")
#: joint -> (body that exerts the wrench, body that receives it); ground has no equations.
JOINT_BODIES = {"crank": ("ground", "crank"), "c1": ("crank", "rod"), "c2": ("rod", "frame"),
                "c3": ("ground", "frame")}
UNKNOWNS = 18
#: Above this condition number a sample's reactions are called ill-conditioned.
ILL_CONDITIONED = 1e8
#: The condition number (an SVD per sample, 5x the cost of the solve) is taken at this many
#: evenly spaced crank angles, plus where the joint axes come closest to one plane.
CONDITION_EVEN, CONDITION_NEAR_SINGULAR = 8, 2


@dataclass(frozen=True)
class Reaction:
    """The wrench that a joint's first body exerts on its second, ground frame.

    Attributes:
        force_n: (N, 3) force.
        moment_n_m: (N, 3) moment about `point_mm` (normal to the joint's axis).
        point_mm: (N, 3) a point on the joint axis.
    """

    force_n: np.ndarray
    moment_n_m: np.ndarray
    point_mm: np.ndarray

    def as_dict(self) -> dict:
        return {"force_n": self.force_n.tolist(), "moment_n_m": self.moment_n_m.tolist(),
                "point_mm": self.point_mm.tolist()}


@dataclass(frozen=True)
class Wrenches:
    """Solution of the system for M designs x N samples.

    Attributes:
        motor_torque_n_m: (M, N).
        force_n, moment_n_m, point_m: joint -> (M, N, 3).
        condition: (M,) worst condition number (2-norm) of the scaled system over the
            samples `condition_samples` picks; condition_at: (M,) the sample where it is.
        residual: (M, N) largest equation residual, N or N m (nonzero only where the system
            is singular and solved in the least-squares sense).
        least_squares: True where the system was singular by design (planar reading).
    """

    motor_torque_n_m: np.ndarray
    force_n: dict[str, np.ndarray]
    moment_n_m: dict[str, np.ndarray]
    point_m: dict[str, np.ndarray]
    condition: np.ndarray
    condition_at: np.ndarray
    residual: np.ndarray
    least_squares: bool


def inertial_loads(mass: MassBatch, motion: Motion, rot: dict[str, np.ndarray]
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """body -> (m a - m g, I alpha + omega x I omega) (M, N, 3): what the loads on each body
    must add up to (the moment about its centre of mass)."""
    out = {}
    for b in BODIES:
        m = mass.mass_kg[b][:, None, None]
        bm = motion.bodies[b]
        force = m * (bm.com_accel + G * EZ)
        # In the body's reference orientation, where the inertia is I0: R (I0 R^T v).
        inertia0, r = mass.inertia_kg_m2[b], rot[b]
        spin = (_body(r, bm.alpha) @ inertia0, _body(r, bm.omega) @ inertia0)
        i_alpha, i_omega = (np.einsum("mnij,mnj->mni", r, v) for v in spin)
        out[b] = (force, i_alpha + cross(bm.omega, i_omega))
    return out


def solve_wrenches(mass: MassBatch, motion: Motion, aero: AeroLoads, rot: dict[str, np.ndarray],
                   least_squares: bool) -> Wrenches:
    """The motor torque and the joint reactions at every sample.

    Args:
        least_squares: the system is singular by design (planar reading): solve it in the
            least-squares sense (slower) instead of exactly.
    """
    loads = inertial_loads(mass, motion, rot)
    lhs, axes, points = _system(mass, motion)
    rhs = _right_side(loads, motion, aero)
    if least_squares:
        x = np.einsum("mnij,mnj->mni", np.linalg.pinv(lhs, rcond=1e-10), rhs)
    else:
        x = _block_solve(lhs, rhs)
    residual = np.abs(np.einsum("mnij,mnj->mni", lhs, x) - rhs)
    residual[..., [3, 4, 5, 9, 10, 11, 15, 16, 17]] *= SCALE_M
    forces, moments = _wrenches(x, axes)
    picked = condition_samples(motion)
    rows = np.arange(lhs.shape[0])[:, None]
    cond = np.linalg.cond(lhs[rows, picked])
    worst = np.argmax(cond, axis=-1)
    return Wrenches(motor_torque_n_m=SCALE_M * x[..., 0], force_n=forces, moment_n_m=moments,
                    point_m=points, condition=cond[np.arange(len(worst)), worst],
                    condition_at=picked[np.arange(len(worst)), worst],
                    residual=residual.max(-1), least_squares=least_squares)


def _block_solve(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve the system (M, N, 18, 18) body by body: the crank's unknowns (motor torque and
    bearing, columns 0-5) act on the crank alone, so the rod and frame (rows 6-17) are a
    12 x 12 system in the three C joints' reactions, and the crank's six then follow from its
    own 6 x 6 block. Exact, and about a third of the cost of the whole system."""
    x = np.empty(rhs.shape)
    x[..., 6:] = np.linalg.solve(lhs[..., 6:, 6:], rhs[..., 6:, None])[..., 0]
    crank = rhs[..., :6] - np.einsum("mnij,mnj->mni", lhs[..., :6, 6:], x[..., 6:])
    x[..., :6] = np.linalg.solve(lhs[..., :6, :6], crank[..., None])[..., 0]
    return x


def condition_samples(motion: Motion) -> np.ndarray:
    """Sample indices (M, K) where the condition number is taken: evenly spaced ones and
    those where det [u1, v, u3] is smallest (the system is singular where it vanishes)."""
    n = motion.u1.shape[1]
    det = np.abs(dot(motion.u1, cross(motion.v, motion.u3)))
    even = np.unique(np.linspace(0, n - 1, min(n, CONDITION_EVEN)).round().astype(int))
    near = np.argsort(det, axis=-1)[:, :min(n, CONDITION_NEAR_SINGULAR)]
    return np.concatenate([np.broadcast_to(even, (len(det), even.size)), near], axis=-1)


def power_balance(mass: MassBatch, motion: Motion, air_power_w: np.ndarray,
                  rot: dict[str, np.ndarray], omega: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motor torque (M, N) split by where its power goes: (kinetic energy, gravity, air),
    each the power over the crank rate Omega (M,); their sum is the motor torque.

    d/dt (1/2 m v^2 + 1/2 w . I w) = m v . a + w . I alpha (as w . (w x I w) = 0). The crank
    turns uniformly about z: its kinetic energy is constant and its centre of mass stays
    level, so it takes no power. The frame turns about the fixed c3 line: w and alpha lie
    along c3, about which its rotation leaves the inertia unchanged, so w . I alpha =
    (c3 . I0 c3) w . alpha. The rod's spin term is taken in its reference orientation.

    Args:
        air_power_w: (M, N) the power the air takes from the wing.
    """
    rod, frame = motion.bodies["rod"], motion.bodies["frame"]
    u3 = motion.u3[:, 0]
    spin_frame = np.einsum("mi,mij,mj->m", u3, mass.inertia_kg_m2["frame"], u3)[:, None] \
        * dot(frame.omega, frame.alpha)
    spin_rod = dot(_body(rot["rod"], rod.omega),
                   _body(rot["rod"], rod.alpha) @ mass.inertia_kg_m2["rod"])
    kinetic = spin_frame + spin_rod
    gravity = 0.0
    for b in ("rod", "frame"):
        m, bm = mass.mass_kg[b][:, None], motion.bodies[b]
        kinetic = kinetic + m * dot(bm.com_velocity, bm.com_accel)
        gravity = gravity + m * G * bm.com_velocity[..., 2]
    om = omega[:, None]
    return kinetic / om, gravity / om, air_power_w / om


# ----------------------------------------------------------------------------- the system


def _system(mass: MassBatch, motion: Motion):
    """The scaled matrix (M, N, 18, 18), the unit directions of every unknown and the joint
    points (m).

    Columns: 0 motor torque; 1-3 crank bearing force x, y, z; 4-5 its moment along x, y;
    then for c1, c2, c3 in turn: force along (e_a, e_b), moment along (e_a, e_b), with e_a,
    e_b normal to the joint axis. Rows: crank, rod, frame, each force (3) then moment about
    the centre of mass over SCALE_M (3).
    """
    shape = motion.u1.shape[:-1]
    # Filled as (row, column, N, M), so that every block written is contiguous, and handed
    # over as the (M, N, 18, 18) view the batched solve reads.
    lhs = np.zeros((UNKNOWNS, UNKNOWNS) + shape[::-1])
    ex = np.broadcast_to(np.array([1.0, 0.0, 0.0]), motion.u1.shape)
    ey = np.broadcast_to(np.array([0.0, 1.0, 0.0]), motion.u1.shape)
    points = {"crank": np.zeros_like(motion.u1), "c1": motion.pin, "c2": motion.q2,
              "c3": motion.p3}
    axes: dict[str, list[np.ndarray]] = {"crank": [ex, ey]}
    for joint, u in (("c1", motion.u1), ("c2", motion.v), ("c3", motion.u3)):
        axes[joint] = list(normal_pair(u))
    row = {b: 6 * i for i, b in enumerate(BODIES)}
    coms = {b: motion.bodies[b].com for b in BODIES}
    ez = np.broadcast_to(EZ, motion.u1.shape)
    # Blocks (first row, column, 3-vector (M, N, 3)); the moment arms' cross products are
    # taken all at once.
    blocks: list[tuple[int, int, np.ndarray]] = [(row["crank"] + 3, 0, ez)]
    arms: list[tuple[int, int, np.ndarray, np.ndarray]] = []
    column = 1
    for joint in JOINTS:
        force_dirs = [ex, ey, ez] if joint == "crank" else axes[joint]
        giver, taker = JOINT_BODIES[joint]
        for body, sign in ((taker, 1.0), (giver, -1.0)):
            if body == "ground":
                continue
            r, arm = row[body], (points[joint] - coms[body]) * (sign / SCALE_M)
            for k, e in enumerate(force_dirs):
                blocks.append((r, column + k, sign * e))
                arms.append((r + 3, column + k, arm, e))
            for k, e in enumerate(axes[joint]):
                blocks.append((r + 3, column + len(force_dirs) + k, sign * e))
        column += len(force_dirs) + 2
    moments = cross(np.stack([a[2] for a in arms]), np.stack([a[3] for a in arms]))
    blocks += [(r, c, m) for (r, c, _, _), m in zip(arms, moments)]
    rows = np.array([b[0] for b in blocks])[:, None] + np.arange(3)
    cols = np.array([b[1] for b in blocks])[:, None]
    lhs[rows, cols] = np.stack([b[2] for b in blocks]).transpose(0, 3, 2, 1)
    lhs = lhs.transpose(3, 2, 0, 1)
    return lhs, axes, points


def _right_side(loads, motion: Motion, aero: AeroLoads) -> np.ndarray:
    """(M, N, 18): inertia and weight minus the air's wrench (on the frame)."""
    parts = []
    for b in BODIES:
        force, moment = loads[b]
        if b == "frame":
            arm = motion.p3 - motion.bodies[b].com
            force = force - aero.force_n
            moment = moment - (aero.moment_n_m + cross(arm, aero.force_n))
        parts += [force, moment / SCALE_M]
    return np.concatenate(parts, axis=-1)


def _wrenches(x: np.ndarray, axes) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Forces and moments (N, N m) of every joint from the scaled solution (M, N, 18)."""
    forces = {"crank": x[..., 1:4]}
    moments = {"crank": SCALE_M * (x[..., 4:5] * axes["crank"][0]
                                   + x[..., 5:6] * axes["crank"][1])}
    column = 6
    for joint in JOINTS[1:]:
        ea, eb = axes[joint]
        forces[joint] = x[..., column:column + 1] * ea + x[..., column + 1:column + 2] * eb
        moments[joint] = SCALE_M * (x[..., column + 2:column + 3] * ea
                                    + x[..., column + 3:column + 4] * eb)
        column += 4
    return forces, moments


def normal_pair(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (M, N, 3) normal to the unit u and to each other."""
    helper = np.where((np.abs(u[..., :1]) < 0.9), np.array([1.0, 0.0, 0.0]),
                      np.array([0.0, 1.0, 0.0]))
    a = cross(u, helper)
    a = a / np.sqrt(dot(a, a))[..., None]
    return a, cross(u, a)


def _body(rot: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """R^T v: ground vectors (M, N, 3) in the body's reference orientation."""
    return np.einsum("mnji,mnj->mni", rot, vec)
