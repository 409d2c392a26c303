"""`solve_forces(design)`: what the mechanism lifts, what the motor gives, what the joints carry.

It solves the kinematics once (`app.kinematics.solve`, rejections and all) and reads that
`Cycle`: mass properties of the parts (`mass.py`), the quasi-steady wing (`aero.py`), each
body's motion (`motion.py`), then the 18 x 18 Newton-Euler system of every sample
(`dynamics.py`). docs/model.md ("Forces") describes the model in these names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..kinematics import Cycle, Design, Warning, solve
from ..kinematics.design import Batch, batch_of
from ..parts import design_layout
from .aero import WingShape, aero_loads
from .dynamics import JOINTS, Reaction, power_balance, solve_wrenches
from .mass import BodyMass, MassBatch, batch_mass
from .motion import MM, Motion, body_motion, cycle_kinematics
from .summary import ForceSummary, force_summary, force_warnings


@dataclass(frozen=True)
class ForceCycle:
    """The forces of one crank turn, sample by sample (arrays read-only), ground frame.

    Attributes:
        cycle: the `Cycle` they were computed from.
        mass: "crank", "rod", "frame" -> `BodyMass` (reference assembly).
        wing_root_mm: r0, the wing root's distance from the c3 axis.
        motor_torque_n_m, motor_power_w: (N,) torque the motor applies to the crank about +z,
            and its power (torque x crank rate).
        torque_inertia_n_m, torque_gravity_n_m, torque_aero_n_m: (N,) the motor torque split
            by where its power goes (kinetic energy, against gravity, into the air).
        kinetic_energy_j: (N,) of the three bodies.
        reactions: "crank", "c1", "c2", "c3" -> `Reaction`: the wrench the joint's first body
            exerts on its second (ground on crank, crank on rod, rod on frame, ground on frame).
        lift_n, drag_n: (N,) on the wing (lift along +c3).
        aero_force_n: (N, 3); aero_moment_c3_n_m: (N,); aero_power_w: (N,) the power the air
            takes from the wing; aero_moment_n_m: (N, 3) the air's whole moment about
            aero_point_mm (N, 3), the c3-axis point of the wing root (on the frame);
            lift_point_mm: (N, 3) the centre of pressure on the leading edge.
        residual: (N,) the largest residual of the Newton-Euler equations (N or N m; zero but
            for the planar reading's idle slide).
        summary: the per-cycle figures; warnings: what the designer should know.
    """

    cycle: Cycle
    mass: dict[str, BodyMass]
    wing_root_mm: float
    motor_torque_n_m: np.ndarray
    motor_power_w: np.ndarray
    torque_inertia_n_m: np.ndarray
    torque_gravity_n_m: np.ndarray
    torque_aero_n_m: np.ndarray
    kinetic_energy_j: np.ndarray
    reactions: dict[str, Reaction]
    lift_n: np.ndarray
    drag_n: np.ndarray
    aero_force_n: np.ndarray
    aero_moment_c3_n_m: np.ndarray
    aero_power_w: np.ndarray
    aero_moment_n_m: np.ndarray
    aero_point_mm: np.ndarray
    lift_point_mm: np.ndarray
    residual: np.ndarray
    summary: ForceSummary
    warnings: tuple[Warning, ...] = field(default=())

    @property
    def design(self) -> Design:
        return self.cycle.design

    @property
    def samples(self) -> int:
        return self.cycle.samples

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-sample arrays by name, in export order (reactions as <joint>_force_n,
        <joint>_moment_n_m and <joint>_point_mm)."""
        out = {name: getattr(self, name) for name in ARRAY_FIELDS}
        for joint, r in self.reactions.items():
            out[f"{joint}_force_n"] = r.force_n
            out[f"{joint}_moment_n_m"] = r.moment_n_m
            out[f"{joint}_point_mm"] = r.point_mm
        return out


#: Per-sample arrays of a `ForceCycle` (besides the reactions), in export order.
ARRAY_FIELDS = ("motor_torque_n_m", "motor_power_w", "torque_inertia_n_m",
                "torque_gravity_n_m", "torque_aero_n_m", "kinetic_energy_j", "lift_n",
                "drag_n", "aero_force_n", "aero_moment_c3_n_m", "aero_power_w",
                "aero_moment_n_m", "aero_point_mm", "lift_point_mm")


def solve_forces(design: Design, samples: int = 360) -> ForceCycle:
    """Inverse dynamics of one crank turn at crank_deg = 360 k / samples.

    Raises:
        DesignError: exactly as `solve(design, samples)` does.
    """
    cycle = solve(design, samples)
    return forces_of(cycle)


def forces_of(cycle: Cycle) -> ForceCycle:
    """The forces of an already solved turn (what `solve_forces` returns for its design)."""
    design = cycle.design
    batch = batch_of(design)
    lay = design_layout(design)
    mass = batch_mass(lay, batch.part_density_g_cm3, batch.wing_areal_density_g_m2)
    kin = cycle_kinematics(cycle, lay.geom)
    motion = body_motion(kin, mass.com_mm)
    wing = wing_shape(mass, batch)
    air = aero_loads(wing, kin.psi_rate, kin.slide3_rate, lay.geom.u3, motion.span)
    wrenches = solve_wrenches(mass, motion, air, kin.rot,
                              least_squares=design.reading == "planar")
    split = power_balance(mass, motion, air.power_w, kin.rot, kin.omega)
    torque = wrenches.motor_torque_n_m[0]
    lift_point = motion.p3 + wing.centre_of_pressure_m[:, None, None] * motion.span
    arrays = {k: _read_only(v) for k, v in dict(
        motor_torque_n_m=torque, motor_power_w=torque * design.crank_rad_s,
        torque_inertia_n_m=split[0][0], torque_gravity_n_m=split[1][0],
        torque_aero_n_m=split[2][0], kinetic_energy_j=kinetic_energy(mass, motion, kin.rot)[0],
        lift_n=air.lift_n[0], drag_n=air.drag_n[0], aero_force_n=air.force_n[0],
        aero_moment_c3_n_m=air.moment_c3_n_m[0], aero_power_w=air.power_w[0],
        aero_moment_n_m=air.moment_n_m[0], aero_point_mm=motion.p3[0] / MM,
        lift_point_mm=lift_point[0] / MM, residual=wrenches.residual[0]).items()}
    reactions = {j: Reaction(_read_only(wrenches.force_n[j][0]),
                             _read_only(wrenches.moment_n_m[j][0]),
                             _read_only(wrenches.point_m[j][0] / MM)) for j in JOINTS}
    summary = force_summary(cycle, mass, wing, lay.geom, arrays, reactions, wrenches)
    return ForceCycle(cycle=cycle, mass=mass.at(0), wing_root_mm=float(mass.wing_root_mm[0]),
                      reactions=reactions, summary=summary,
                      warnings=force_warnings(cycle, summary, wrenches, mass), **arrays)


def wing_shape(mass: MassBatch, batch: Batch) -> WingShape:
    """The blade-element wing of a batch (its root where the parts' layout puts it)."""
    return WingShape.of(mass.wing_root_mm, batch.wing_span_mm, batch.wing_chord_mm,
                        batch.wing_pitch_deg)


def kinetic_energy(mass: MassBatch, motion: Motion, rot: dict[str, np.ndarray]) -> np.ndarray:
    """Kinetic energy (M, N) J of the three bodies."""
    total = 0.0
    for b, bm in motion.bodies.items():
        w_body = np.einsum("mnji,mnj->mni", rot[b], bm.omega)
        spin = np.einsum("mni,mij,mnj->mn", w_body, mass.inertia_kg_m2[b], w_body)
        speed2 = np.einsum("mni,mni->mn", bm.com_velocity, bm.com_velocity)
        total = total + 0.5 * (mass.mass_kg[b][:, None] * speed2 + spin)
    return total


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a
