"""A test oracle (not product code): the flapping body alone on a fixed hinge, driven as
psi0 sin(Omega t).

What a direct drive at the hinge would have to give, with no linkage in between: the frame
(lever and wing included) turns about the fixed c3 line by psi = psi0 sin(Omega t), Omega the
crank rate; the hinge holds it with a force and a moment normal to c3, and the drive gives the
torque about c3. The same mass properties, blade elements and (6 x 6) Newton-Euler solve as
the mechanism's, so the textbook answers check them: at the stroke reversals the air is still
and the drive torque is I_c3 psi0 Omega^2 (plus gravity's), and the mean lift is
1/2 rho C_L K2 psi0^2 Omega^2 / 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.forces.aero import aero_loads
from app.forces.dynamics import SCALE_M, G, normal_pair
from app.forces.mass import batch_mass
from app.forces.motion import MM, hinge_point_motion
from app.forces.solver import wing_shape
from app.forces.summary import frame_inertia_c3
from app.kinematics import Design
from app.kinematics.design import batch_of
from app.kinematics.se3 import cross, rot_axis
from app.parts import design_layout


@dataclass(frozen=True)
class HingeDrive:
    """The driven hinge over one period (N samples), SI, ground frame.

    Attributes:
        time_s, psi_rad, psi_rate, psi_accel: (N,) the prescribed motion.
        torque_n_m: (N,) drive torque about +c3.
        force_n, moment_n_m: (N, 3) the hinge's force and moment (about the c3 point at the
            lever) on the frame.
        lift_n, aero_moment_c3_n_m, aero_power_w: (N,) the air's lift, moment about c3 and
            the power it takes.
        inertia_c3_kg_m2: the frame's moment of inertia about c3.
    """

    time_s: np.ndarray
    psi_rad: np.ndarray
    psi_rate: np.ndarray
    psi_accel: np.ndarray
    torque_n_m: np.ndarray
    force_n: np.ndarray
    moment_n_m: np.ndarray
    lift_n: np.ndarray
    aero_moment_c3_n_m: np.ndarray
    aero_power_w: np.ndarray
    inertia_c3_kg_m2: float


def driven_hinge(design: Design, psi0_deg: float, samples: int = 360) -> HingeDrive:
    """Drive the frame of `design` on its fixed c3 hinge as psi0 sin(Omega t).

    Raises:
        DesignError: the design's reference assembly does not exist.
    """
    lay = design_layout(design)
    batch = batch_of(design)
    mass = batch_mass(lay, batch.part_density_g_cm3, batch.wing_areal_density_g_m2)
    g = lay.geom
    omega = design.crank_rad_s
    t = np.arange(samples) / samples / design.crank_hz
    psi0 = math.radians(psi0_deg)
    psi = psi0 * np.sin(omega * t)
    rate, accel = psi0 * omega * np.cos(omega * t), -psi0 * omega**2 * np.sin(omega * t)
    u3 = np.broadcast_to(g.u3[:, None], (1, samples, 3))
    p3 = g.p3[:, None] * MM
    rot = rot_axis(u3, psi[None])
    com = p3 + np.einsum("mnij,mj->mni", rot, mass.com_mm["frame"] * MM - p3[:, 0])
    zero = np.zeros((1, samples))
    velocity, acc = hinge_point_motion(com, p3, u3, rate[None], accel[None], zero, zero)
    span = np.einsum("mnij,mj->mni", rot, g.lever_dir)
    wing = wing_shape(mass, batch)
    air = aero_loads(wing, rate[None], zero, g.u3, span)
    inertia = rot @ mass.inertia_kg_m2["frame"][:, None] @ np.swapaxes(rot, -1, -2)
    w, a = rate[None, :, None] * u3, accel[None, :, None] * u3
    m = mass.mass_kg["frame"][0]
    need_force = m * (acc + G * np.array([0.0, 0.0, 1.0])) - air.force_n
    arm = p3 - com
    need_moment = (np.einsum("mnij,mnj->mni", inertia, a)
                   + cross(w, np.einsum("mnij,mnj->mni", inertia, w))
                   - air.moment_n_m - cross(arm, air.force_n))
    x = np.linalg.solve(_hinge_system(u3, arm), np.concatenate(
        [need_force, need_moment / SCALE_M], axis=-1)[..., None])[0, ..., 0]
    ea, eb = (e[0] for e in normal_pair(u3))
    return HingeDrive(time_s=t, psi_rad=psi, psi_rate=rate, psi_accel=accel,
                      torque_n_m=SCALE_M * x[:, 5], force_n=x[:, :3],
                      moment_n_m=SCALE_M * (x[:, 3:4] * ea + x[:, 4:5] * eb),
                      lift_n=air.lift_n[0], aero_moment_c3_n_m=air.moment_c3_n_m[0],
                      aero_power_w=air.power_w[0],
                      inertia_c3_kg_m2=float(frame_inertia_c3(mass, g.p3, g.u3)[0]))


def _hinge_system(u3: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """(1, N, 6, 6): columns force x, y, z at the hinge point, moment along e_a, e_b (normal
    to c3), drive torque along c3 (moments over SCALE_M); rows force, moment about the
    centre of mass over SCALE_M."""
    shape = u3.shape[:-1]
    lhs = np.zeros(shape + (6, 6))
    ea, eb = normal_pair(u3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        lhs[..., k, k] = 1.0
        lhs[..., 3:, k] = cross(arm / SCALE_M, np.broadcast_to(e, arm.shape))
    lhs[..., 3:, 3] = ea
    lhs[..., 3:, 4] = eb
    lhs[..., 3:, 5] = u3
    return lhs
