"""Per-cycle force figures (docs/model.md, "Forces") and the warnings that go with them.

The reductions here (`lift_to_weight`, `torque_peak`, `power_mean`) are shared by
`solve_forces` and the force maps, so a map cell is the summary of that design, figure for
figure. Units at this edge: mN, mN m, mW, mg as docs/model.md ("Forces") reports them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..kinematics import Cycle, Warning
from ..kinematics.geometry import ReferenceGeometry
from ..kinematics.summary import periodic_peak
from .aero import VALID_REYNOLDS, VALID_STROKE_CHORDS, WingShape, reynolds_number, stroke_arc_chords
from .dynamics import ILL_CONDITIONED, G, Reaction, Wrenches
from .mass import MassBatch

WINGS = 2                 # two mirrored wings, each on its own mechanism


@dataclass(frozen=True)
class ForceSummary:
    """What one crank turn asks and gives. Motor, joints and power are per mechanism (one
    wing); lift-to-weight counts both wings.

    Attributes:
        mean_lift_mn: mean lift of the vehicle (both wings).
        wing_mean_lift_mn: mean lift of one wing.
        weight_mn: `vehicle_mass_g` times g.
        lift_to_weight: mean vehicle lift over weight (1 = hover).
        motor_torque_peak_mn_m, motor_torque_rms_mn_m: largest |torque| and its rms.
        motor_power_mean_mw, motor_power_peak_mw: mean and largest motor power.
        aero_power_mean_mw: mean power the air takes from the wing.
        inertial_share: the inertia's part of the torque at its peak (torque of the kinetic
            energy's rate over the torque there; above 1 where the air and gravity help).
        peak_reaction_n: joint -> largest reaction force, N.
        peak_moment_mn_m: joint -> largest reaction moment (normal to the axis), mN m.
        spring_stiffness_n_m_rad: the spring about c3 that would cancel the frame's inertia at
            the crank frequency, I_c3 Omega^2.
        frame_inertia_c3_kg_m2: the frame's (lever and wing included) inertia about c3.
        stroke_arc_chords: stroke arc at the second-moment radius in chords (validity).
        reynolds_number: mean chord Reynolds number at that radius.
        angle_of_attack_deg, lift_coefficient, drag_coefficient: of the quasi-steady wing.
        body_mass_mg: body -> mass; wing_mass_mg: the wing plate alone.
        condition_max, condition_crank_deg: the worst condition number of the (scaled)
            Newton-Euler system and where it is (`dynamics.condition_samples` says which
            crank angles are examined).
    """

    mean_lift_mn: float
    wing_mean_lift_mn: float
    weight_mn: float
    lift_to_weight: float
    motor_torque_peak_mn_m: float
    motor_torque_rms_mn_m: float
    motor_power_mean_mw: float
    motor_power_peak_mw: float
    aero_power_mean_mw: float
    inertial_share: float
    peak_reaction_n: dict[str, float]
    peak_moment_mn_m: dict[str, float]
    spring_stiffness_n_m_rad: float
    frame_inertia_c3_kg_m2: float
    stroke_arc_chords: float
    reynolds_number: float
    angle_of_attack_deg: float
    lift_coefficient: float
    drag_coefficient: float
    body_mass_mg: dict[str, float]
    wing_mass_mg: float
    condition_max: float
    condition_crank_deg: float

    def as_dict(self) -> dict:
        out = asdict(self)
        if not math.isfinite(out["condition_max"]):
            out["condition_max"] = None
        return out


# ----------------------------------------------------------------------------- reductions


def lift_to_weight(wing_mean_lift_n: np.ndarray, vehicle_mass_g: np.ndarray) -> np.ndarray:
    """Mean vehicle lift (both wings) over the vehicle's weight, (M,)."""
    return WINGS * wing_mean_lift_n / (vehicle_mass_g * 1e-3 * G)


def torque_peak(torque_n_m: np.ndarray) -> np.ndarray:
    """Largest |torque| (M,) over a sampled turn (M, N), refined between samples."""
    return periodic_peak(np.abs(torque_n_m))


def power_mean(torque_n_m: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Mean motor power (M,) W of torques (M, N) at crank rates (M,) rad/s."""
    return np.mean(torque_n_m, axis=-1) * omega


def frame_inertia_c3(mass: MassBatch, p3_mm: np.ndarray, u3: np.ndarray) -> np.ndarray:
    """The frame's moment of inertia (M,) kg m^2 about the c3 line (point p3, unit u3)."""
    inertia, com = mass.inertia_kg_m2["frame"], mass.com_mm["frame"]
    d = (com - p3_mm) * 1e-3
    off = d - u3 * np.einsum("mi,mi->m", d, u3)[:, None]
    return (np.einsum("mi,mij,mj->m", u3, inertia, u3)
            + mass.mass_kg["frame"] * np.einsum("mi,mi->m", off, off))


# ----------------------------------------------------------------------------- one design


def force_summary(cycle: Cycle, mass: MassBatch, wing: WingShape, geom: ReferenceGeometry,
                  arrays: dict, reactions: dict[str, Reaction], w: Wrenches) -> ForceSummary:
    """The per-cycle figures of one design (a batch of one) from its per-sample arrays."""
    d = cycle.design
    psi_rate = cycle.flap_rate_rad_s[None]
    torque = arrays["motor_torque_n_m"]
    wing_lift = wing.mean_lift_n(psi_rate)
    peak_at = int(np.argmax(np.abs(torque)))
    i_c3 = frame_inertia_c3(mass, geom.p3, geom.u3)
    c_lift, c_drag = float(wing.c_lift[0]), float(wing.c_drag[0])
    power = arrays["motor_power_w"]
    return ForceSummary(
        mean_lift_mn=WINGS * 1e3 * float(wing_lift[0]), wing_mean_lift_mn=1e3 * float(
            wing_lift[0]),
        weight_mn=1e3 * d.vehicle_mass_g * 1e-3 * G,
        lift_to_weight=float(lift_to_weight(wing_lift, np.array([d.vehicle_mass_g]))[0]),
        motor_torque_peak_mn_m=1e3 * float(torque_peak(torque[None])[0]),
        motor_torque_rms_mn_m=1e3 * float(np.sqrt(np.mean(torque**2))),
        motor_power_mean_mw=1e3 * float(power_mean(torque[None], np.array([d.crank_rad_s]))[0]),
        motor_power_peak_mw=1e3 * float(periodic_peak(power[None])[0]),
        aero_power_mean_mw=1e3 * float(np.mean(arrays["aero_power_w"])),
        inertial_share=_share(arrays["torque_inertia_n_m"][peak_at], torque[peak_at]),
        peak_reaction_n={j: float(np.linalg.norm(r.force_n, axis=1).max())
                         for j, r in reactions.items()},
        peak_moment_mn_m={j: 1e3 * float(np.linalg.norm(r.moment_n_m, axis=1).max())
                          for j, r in reactions.items()},
        spring_stiffness_n_m_rad=float(i_c3[0]) * d.crank_rad_s**2,
        frame_inertia_c3_kg_m2=float(i_c3[0]),
        stroke_arc_chords=float(stroke_arc_chords(np.radians(cycle.summary.flap_pp_deg),
                                                  wing)[0]),
        reynolds_number=float(reynolds_number(psi_rate, wing)[0]),
        angle_of_attack_deg=90.0 - d.wing_pitch_deg, lift_coefficient=c_lift,
        drag_coefficient=c_drag,
        body_mass_mg={b: 1e6 * float(m[0]) for b, m in mass.mass_kg.items()},
        wing_mass_mg=1e6 * float(mass.wing_mass_kg[0]),
        condition_max=float(np.max(w.condition[0])),
        condition_crank_deg=float(cycle.crank_deg[w.condition_at[0]]))


def force_warnings(cycle: Cycle, s: ForceSummary, w: Wrenches, mass: MassBatch
                   ) -> tuple[Warning, ...]:
    """What the designer should know about these forces."""
    out = []
    lo, hi = VALID_STROKE_CHORDS
    if s.stroke_arc_chords < 1.0:
        out.append(Warning("quasi-steady-validity", (
            f"The wing sweeps only {s.stroke_arc_chords:.2f} chords at its second-moment "
            f"radius (Re about {s.reynolds_number:.0f}); the lift and drag coefficients were "
            f"measured for strokes of {lo:g}-{hi:g} chords at Re {VALID_REYNOLDS[0]:g}-"
            f"{VALID_REYNOLDS[1]:g}, so these aerodynamic forces are a rough estimate. Not "
            "modelled: added mass, rotational circulation, wake capture, wing flexibility.")))
    if w.least_squares:
        weight = G * 1e3 * float(mass.mass_kg["rod"][0] + mass.mass_kg["frame"][0])
        out.append(Warning("idle-slide-forces", (
            "Rod and frame can slide together along the parallel axes and no joint holds them "
            f"there: their weight along the axes ({weight:.3f} mN) is left unbalanced (they "
            "would slide to an end stop), and the redundant constraint's share is split the "
            "least-squares way.")))
    if not w.least_squares and s.condition_max > ILL_CONDITIONED:
        at = s.condition_crank_deg
        out.append(Warning("ill-conditioned-forces", (
            f"Near crank angle {at:.0f} deg the joints barely hold the bodies (condition "
            f"number {s.condition_max:.2g}): the reactions there are large and sensitive.")))
    return tuple(out)


def _share(part: float, whole: float) -> float:
    return float(part / whole) if whole != 0.0 else 0.0

