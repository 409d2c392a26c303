"""Forces of a planar mechanism: its parts' mass, the wing's air loads, and a planar
Newton-Euler solve for the motor torque and every joint's force (docs/model.md "Forces", planar
mechanisms).

The same wing and air model as the R-C-C-C (`app.forces.aero`: blade elements, Robofly
coefficients), driven by the mechanism's flap rate about its hinge (+z). Mass properties come
from the part meshes (trimesh, at `part_density_g_cm3`), the wing from its plate (areal
density), as `app.forces.mass` does. Every body moves in a horizontal plane (the crank axis is
vertical, as on the paper's bench), so gravity does no work and the in-plane equations are
exact: 3 per moving body, as many unknowns (2 per pin, 1 per pin in a slot, 2 per sliding
block: its normal force and moment, and the motor torque): one square linear system per
sample. The out-of-plane loads (weight, lift: below 1 mN) go to the bearings and are not in
the joint forces reported. The motor torque also follows from the power balance, motor power
= d/dt kinetic energy + power into the air, which the tests check against the solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..forces.aero import WingShape, aero_loads
from ..forces.summary import lift_to_weight
from ..kinematics.mechanisms import MechanismCycle
from ..kinematics.mechanisms.common import unit
from ..meshes.mechanisms import mechanism_parts, prototype_wing_root_mm

MM = 1e-3


@dataclass(frozen=True)
class BodyMass:
    """mass_kg; com_mm (2,) in the plane at crank angle 0; izz_kg_m2 about the centre of mass."""

    mass_kg: float
    com_mm: np.ndarray
    izz_kg_m2: float


@dataclass(frozen=True)
class Joint:
    """A joint: body `a` acts on body `b` ("ground" for the frame) at `point_mm` (N, 2).

    kind: "R" a pin (force in the plane), "slot" a pin in a slot (force along `normal`),
    "P" a sliding block (force along `normal` and a moment about z).
    """

    name: str
    kind: str
    a: str
    b: str
    point_mm: np.ndarray
    normal: np.ndarray | None = None


@dataclass(frozen=True)
class MechanismForces:
    """The forces of one turn (N samples), SI. joint_force_n: joint -> (N,) magnitude."""

    cycle: MechanismCycle
    mass: dict[str, BodyMass]
    wing_mass_kg: float
    motor_torque_n_m: np.ndarray
    motor_power_w: np.ndarray
    kinetic_power_w: np.ndarray
    aero_power_w: np.ndarray
    lift_n: np.ndarray
    joint_force_n: dict[str, np.ndarray]
    residual: float

    @property
    def moving_mass_mg(self) -> float:
        return 1e6 * sum(b.mass_kg for b in self.mass.values())

    @property
    def mean_lift_mn(self) -> float:
        """Of the vehicle: two wings."""
        return 2e3 * float(np.mean(self.lift_n))

    @property
    def lift_to_weight(self) -> float:
        return float(lift_to_weight(np.mean(self.lift_n), self.cycle.design.vehicle_mass_g))

    @property
    def motor_torque_peak_mn_m(self) -> float:
        return 1e3 * float(np.max(np.abs(self.motor_torque_n_m)))

    @property
    def motor_power_mean_mw(self) -> float:
        return 1e3 * float(np.mean(self.motor_power_w))

    @property
    def peak_joint(self) -> tuple[str, float]:
        """(joint, its peak force in N) of the most loaded joint."""
        name = max(self.joint_force_n, key=lambda j: float(np.max(self.joint_force_n[j])))
        return name, float(np.max(self.joint_force_n[name]))


def wing_shape(cycle: MechanismCycle) -> WingShape:
    d = cycle.design
    return WingShape.of([prototype_wing_root_mm()], [d.wing_span_mm], [d.wing_chord_mm],
                        [d.wing_pitch_deg])


def body_masses(cycle: MechanismCycle) -> tuple[dict[str, BodyMass], float]:
    """Each moving body's mass properties from its part meshes (the wing as its plate), and
    the wing's mass."""
    d = cycle.design
    rho = d.part_density_g_cm3 * 1e-6                  # kg/mm^3
    pieces: dict[str, list[tuple[float, np.ndarray, float]]] = {b: [] for b in cycle.tracks}
    wing_kg = 0.0
    for name, part in mechanism_parts(cycle).items():
        if part.body == "ground":
            continue
        if name == "wing":
            length = d.wing_span_mm - prototype_wing_root_mm()
            wing_kg = d.wing_areal_density_g_m2 * 1e-3 * length * d.wing_chord_mm * 1e-6
            centre = cycle.hinge_mm[:2] + (prototype_wing_root_mm() + 0.5 * length) \
                * cycle.wing_dir0[:2]
            pieces[part.body].append((wing_kg, centre, wing_kg * (length * MM) ** 2 / 12.0))
            continue
        mesh = part.mesh
        m = rho * mesh.volume
        pieces[part.body].append((m, np.asarray(mesh.center_mass)[:2],
                                  rho * 1e-6 * float(mesh.moment_inertia[2, 2])))
    out = {}
    for body, items in pieces.items():
        total = sum(m for m, _, _ in items)
        com = sum(m * c for m, c, _ in items) / total
        izz = sum(i + m * float(np.sum((c - com) ** 2)) * MM**2 for m, c, i in items)
        out[body] = BodyMass(total, com, izz)
    return out, wing_kg


def joints_of(cycle: MechanismCycle) -> list[Joint]:
    """The joints of a solved planar mechanism, in the order of its drawing."""
    d, t = cycle.design, cycle.tracks
    n = cycle.samples
    origin = np.zeros((n, 2))
    hinge = np.broadcast_to(cycle.hinge_mm[:2], (n, 2))
    out_normal = unit(t[cycle.output].angle + 0.5 * math.pi)
    name = cycle.mechanism
    if name == "four-bar":
        pin = t["coupler"].point
        c_pin = d.ground_mm * np.array([1.0, 0.0]) + d.rocker_mm * unit(t["rocker"].angle)
        return [Joint("crank", "R", "ground", "crank", origin),
                Joint("crank pin", "R", "crank", "coupler", pin),
                Joint("rocker pin", "R", "coupler", "rocker", c_pin),
                Joint("hinge", "R", "ground", "rocker", hinge)]
    pin = t["crank"].carry(np.array([d.crank_radius_mm, 0.0]))[0]
    if name == "scotch-yoke":
        yoke = t["yoke"].point
        return [Joint("crank", "R", "ground", "crank", origin),
                Joint("crank pin in yoke", "slot", "crank", "yoke", pin,
                      np.broadcast_to([0.0, 1.0], (n, 2))),
                Joint("yoke guide", "P", "ground", "yoke", yoke,
                      np.broadcast_to([1.0, 0.0], (n, 2))),
                Joint("yoke pin in lever", "slot", "yoke", "lever", yoke, out_normal),
                Joint("hinge", "R", "ground", "lever", hinge)]
    if name == "slider-crank":
        s = t["slider"].point
        return [Joint("crank", "R", "ground", "crank", origin),
                Joint("crank pin", "R", "crank", "rod", pin),
                Joint("slider pin", "R", "rod", "slider", s),
                Joint("slide guide", "P", "ground", "slider", s,
                      np.broadcast_to([0.0, 1.0], (n, 2))),
                Joint("slider pin in lever", "slot", "slider", "lever", s, out_normal),
                Joint("hinge", "R", "ground", "lever", hinge)]
    return [Joint("crank", "R", "ground", "crank", origin),
            Joint("crank pin", "R", "crank", "block", pin),
            Joint("block in slot", "P", "block", "lever", pin, out_normal),
            Joint("hinge", "R", "ground", "lever", hinge)]


UNKNOWNS = {"R": 2, "slot": 1, "P": 2}


def solve_mechanism_forces(cycle: MechanismCycle) -> MechanismForces:
    """Motor torque, joint forces, air loads and power of a solved planar mechanism."""
    mass, wing_kg = body_masses(cycle)
    bodies = list(cycle.tracks)
    index = {b: i for i, b in enumerate(bodies)}
    om = cycle.design.crank_rad_s
    n = cycle.samples
    joints = joints_of(cycle)
    cols = sum(UNKNOWNS[j.kind] for j in joints) + 1
    if cols != 3 * len(bodies):
        raise AssertionError(f"{cycle.mechanism}: {cols} unknowns for {3 * len(bodies)} equations")
    lhs = np.zeros((n, 3 * len(bodies), cols))
    rhs = np.zeros((n, 3 * len(bodies)))
    coms, kinetic = {}, np.zeros(n)
    for body, i in index.items():
        track, bm = cycle.tracks[body], mass[body]
        pos, vel, acc = track.carry(bm.com_mm)
        coms[body] = pos * MM
        v, a = om * vel * MM, om**2 * acc * MM
        w, alpha = om * track.d_angle, om**2 * track.dd_angle
        rhs[:, 3 * i:3 * i + 2] = bm.mass_kg * a
        rhs[:, 3 * i + 2] = bm.izz_kg_m2 * alpha
        kinetic += bm.mass_kg * np.sum(v * a, axis=-1) + bm.izz_kg_m2 * w * alpha
    # The air on the wing (in the plane: the drag and its moment about the hinge).
    wing = wing_shape(cycle)
    span = np.concatenate([unit(np.arctan2(cycle.wing_dir0[1], cycle.wing_dir0[0])
                                + np.radians(cycle.flap_deg - cycle.flap_deg[0])),
                           np.zeros((n, 1))], axis=1)
    air = aero_loads(wing, cycle.flap_rate_rad_s[None], np.zeros((1, n)),
                     np.array([[0.0, 0.0, 1.0]]), span[None])
    k = 3 * index[cycle.output]
    force_xy = air.force_n[0, :, :2]
    arm = cycle.hinge_mm[:2] * MM - coms[cycle.output]
    rhs[:, k:k + 2] -= force_xy
    rhs[:, k + 2] -= air.moment_n_m[0, :, 2] + _cross(arm, force_xy)
    col = 0
    for j in joints:
        p = j.point_mm * MM
        for body, sign in ((j.b, 1.0), (j.a, -1.0)):
            if body == "ground":
                continue
            r, row = p - coms[body], 3 * index[body]
            if j.kind == "R":
                lhs[:, row, col] += sign
                lhs[:, row + 1, col + 1] += sign
                lhs[:, row + 2, col] -= sign * r[:, 1]
                lhs[:, row + 2, col + 1] += sign * r[:, 0]
            else:
                lhs[:, row:row + 2, col] += sign * j.normal
                lhs[:, row + 2, col] += sign * _cross(r, j.normal)
                if j.kind == "P":
                    lhs[:, row + 2, col + 1] += sign
        col += UNKNOWNS[j.kind]
    lhs[:, 3 * index["crank"] + 2, -1] = 1.0
    x = np.linalg.solve(lhs, rhs[..., None])[..., 0]
    residual = float(np.max(np.abs(np.einsum("nij,nj->ni", lhs, x) - rhs)))
    forces, col = {}, 0
    for j in joints:
        if j.kind == "R":
            forces[j.name] = np.hypot(x[:, col], x[:, col + 1])
        else:
            forces[j.name] = np.abs(x[:, col])
        col += UNKNOWNS[j.kind]
    torque = x[:, -1]
    return MechanismForces(cycle=cycle, mass=mass, wing_mass_kg=wing_kg, motor_torque_n_m=torque,
                           motor_power_w=torque * om, kinetic_power_w=kinetic,
                           aero_power_w=air.power_w[0], lift_n=air.lift_n[0],
                           joint_force_n=forces, residual=residual)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
