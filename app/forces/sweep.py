"""Force maps: lift-to-weight, peak motor torque and mean motor power over a grid of designs.

Vectorised over designs: the kinematics' batched pipeline (`evaluate` with accelerations and
poses), the closed-form mass properties of the same batch, the same body motion and blade
elements as `solve_forces`, and the motor torque from the power balance (the rate of kinetic
energy, the power against gravity and into the air, over the crank rate) instead of one 18 x 18
system per sample: the tests hold it to the Newton-Euler torque of `solve_forces`. So every
cell equals `solve_forces(design, samples)` for its design, figure for figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..kinematics import Design
from ..kinematics.design import Batch
from ..kinematics.reasons import reason_of
from ..kinematics.solver import crank_angles, evaluate
from ..kinematics.sweep import SWEEP_SAMPLES, SweepMap, check_grid, grid_blocks
from ..parts import layout_of
from .aero import aero_power
from .dynamics import power_balance
from .mass import batch_mass
from .motion import MM, Kinematics, body_motion
from .solver import wing_shape
from .summary import lift_to_weight, power_mean, torque_peak

#: Designs per vectorised block: smaller than the kinematic sweep's, as a design here holds
#: many more arrays (they stay in cache) and the per-block overhead is still small.
CHUNK = 128
#: map quantity -> (what it is, unit, number format), as the viewer's map legend shows them.
FORCE_QUANTITIES = {
    "lift_to_weight": ("lift-to-weight", "", "{:.3f}"),
    "motor_torque_peak_mn_m": ("peak motor torque", " mN m", "{:.4f}"),
    "motor_power_mean_mw": ("mean motor power", " mW", "{:.3f}"),
}


@dataclass(frozen=True)
class ForceFigures:
    """Per-design figures of a batch (M,), NaN where the design is rejected.

    Attributes:
        codes: (M,) kinematic rejection codes (0: accepted).
        flap_pp_deg, wing_tip_speed_max_m_s: the kinematic map figures.
        lift_to_weight, motor_torque_peak_mn_m, motor_power_mean_mw: as `ForceSummary`.
    """

    codes: np.ndarray
    flap_pp_deg: np.ndarray
    wing_tip_speed_max_m_s: np.ndarray
    lift_to_weight: np.ndarray
    motor_torque_peak_mn_m: np.ndarray
    motor_power_mean_mw: np.ndarray


def force_figures(batch: Batch, theta: np.ndarray) -> ForceFigures:
    """Solve M designs at crank angles theta (N,) and reduce their forces per design."""
    ev = evaluate(batch, theta, accelerations=True, poses=True)
    ok = ev.codes == 0
    with np.errstate(all="ignore"):
        lay = layout_of(batch, ev.geom)
        mass = batch_mass(lay, batch.part_density_g_cm3, batch.wing_areal_density_g_m2)
        st = ev.state
        kin = Kinematics(omega=batch.crank_rad_s, rot=st.rot,
                         trans={b: t * MM for b, t in st.trans.items()},
                         psi_rate=st.psi_rate, psi_accel=st.psi_accel,
                         slide3_rate=st.slide3_rate * MM, slide3_accel=st.slide3_accel * MM,
                         geom=ev.geom)
        motion = body_motion(kin, mass.com_mm)
        wing = wing_shape(mass, batch)
        air_power = aero_power(wing, st.psi_rate, kin.slide3_rate)[3]
        torque = sum(power_balance(mass, motion, air_power, kin.rot, kin.omega))
        figures = {
            "flap_pp_deg": np.degrees(ev.figures.psi_max - ev.figures.psi_min),
            "wing_tip_speed_max_m_s": ev.figures.wing_speed_max / 1e3,
            "lift_to_weight": lift_to_weight(wing.mean_lift_n(st.psi_rate),
                                             batch.vehicle_mass_g),
            "motor_torque_peak_mn_m": 1e3 * torque_peak(torque),
            "motor_power_mean_mw": 1e3 * power_mean(torque, batch.crank_rad_s),
        }
    return ForceFigures(codes=ev.codes, **{k: np.where(ok, v, np.nan)
                                           for k, v in figures.items()})


@dataclass(frozen=True)
class ForceMap(SweepMap):
    """A sweep map with the force figures of every cell, (ny, nx), NaN where rejected."""

    lift_to_weight: np.ndarray
    motor_torque_peak_mn_m: np.ndarray
    motor_power_mean_mw: np.ndarray

    def as_dict(self) -> dict:
        out = super().as_dict()
        for name in FORCE_QUANTITIES:
            out[name] = [[None if math.isnan(v) else v for v in row]
                         for row in getattr(self, name).tolist()]
        return out


def force_sweep(design: Design, x_param: str, x_values, y_param: str, y_values,
                samples: int = SWEEP_SAMPLES,
                progress: Callable[[int, int], None] | None = None) -> ForceMap:
    """The kinematic map of `sweep` plus lift-to-weight, peak motor torque and mean motor
    power of every design of the grid (`design` with x_param = x, y_param = y).

    Raises:
        DesignError: a parameter that cannot be swept, or a grid over the size bound.
    """
    xs, ys = check_grid(x_param, x_values, y_param, y_values, samples)
    total = xs.size * ys.size
    names = ("flap_pp_deg", "wing_tip_speed_max_m_s", *FORCE_QUANTITIES)
    out = {name: np.full(total, np.nan) for name in names}
    codes = np.zeros(total, dtype=np.int16)
    theta = crank_angles(samples)
    for part, batch in grid_blocks(design, x_param, xs, y_param, ys, CHUNK):
        figures = force_figures(batch, theta)
        codes[part] = figures.codes
        for name in names:
            out[name][part] = getattr(figures, name)
        if progress is not None:
            progress(part.stop, total)
    shape = (ys.size, xs.size)
    return ForceMap(design, x_param, xs, y_param, ys, samples,
                    reason=reason_of(codes).reshape(shape),
                    **{name: value.reshape(shape) for name, value in out.items()})
