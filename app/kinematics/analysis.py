"""Design analysis on the closed-loop solution: synthesis of a flapping amplitude, and the
Jacobian of the paper's serial chain at one crank angle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .design import Design, batch_of, either_words, parameter_range, parameter_words
from .errors import DesignError
from .reasons import code_of
from .solver import crank_angles, evaluate, prepare, solve

SYNTHESIS_PARAMETERS = ("rod_length_mm", "crank_radius_mm")
GRID = 400          # candidate values scanned over the parameter's range
BISECTIONS = 60


@dataclass(frozen=True)
class Proposal:
    """A design change that gives the target flapping amplitude."""

    parameter: str
    value: float
    design: Design
    flap_pp_deg: float     # what `solve` gives for the proposed design
    method: str            # "exact" (the amplitude law) or "bisection" (on the closed form)

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "value": self.value, "method": self.method,
                "flap_pp_deg": self.flap_pp_deg, "design": self.design.as_dict()}


def synthesize(design: Design, target_pp_deg: float, parameter: str = "rod_length_mm",
               hinge_angle_deg: float | None = None) -> Proposal:
    """The rod length (or crank radius) for which `design` flaps `target_pp_deg` peak-to-peak.

    Uses the exact amplitude law where it holds (spatial reading with both twists at 90 deg:
    sin(pp / 2) = sin(delta) / sin(gamma); planar reading without slot offset:
    pp = 2 asin(L1 / D)), otherwise bisection on the closed-form solution.

    Raises:
        DesignError: the target cannot be reached within the parameter's range, or the design
            that reaches it is rejected for another reason (its reason is kept).
    """
    if parameter not in SYNTHESIS_PARAMETERS:
        raise DesignError("invalid-parameter", f"Synthesis changes the "
                          f"{either_words(SYNTHESIS_PARAMETERS)}, not {parameter!r}.", parameter)
    if not (isinstance(target_pp_deg, (int, float)) and 0.0 < target_pp_deg < 180.0):
        raise DesignError("invalid-parameter", "The target peak-to-peak flapping must be a "
                          "number of degrees between 0 and 180.", "target_pp_deg")
    if hinge_angle_deg is not None:
        design = design.replace(hinge_angle_deg=hinge_angle_deg)
    value, method = _exact(design, target_pp_deg, parameter)
    if value is None:
        value, method = _bisect(design, target_pp_deg, parameter), "bisection"
    rng = parameter_range(parameter)
    if not rng.min <= value <= rng.max:
        raise DesignError("invalid-parameter", f"{target_pp_deg:g} deg peak-to-peak needs "
                          f"the {parameter_words(parameter)} at {value:.3f} {rng.unit}, "
                          "outside its range "
                          f"({rng.min:g} to {rng.max:g} {rng.unit}).", parameter)
    proposed = design.replace(**{parameter: value})
    try:
        achieved = solve(proposed).summary.flap_pp_deg
    except DesignError as err:
        raise DesignError(err.reason, f"{target_pp_deg:g} deg peak-to-peak needs the "
                          f"{parameter_words(parameter)} at {value:.3f} {rng.unit}, but then: "
                          f"{err.message}", err.parameter
                          ) from None
    return Proposal(parameter, value, proposed, achieved, method)


def _exact(design: Design, target_deg: float, parameter: str) -> tuple[float | None, str]:
    half = math.radians(target_deg) / 2.0
    if design.reading == "spatial" and design.twist_c1_c2_deg == design.twist_c2_c3_deg == 90:
        s = math.sin(half) * math.sin(math.radians(design.hinge_angle_deg))
    elif design.reading == "planar" and design.frame_width_mm + design.rod_offset_mm == 0:
        s = math.sin(half)
    else:
        return None, ""
    if not 0.0 < s < 1.0:
        return math.inf, "exact"
    if parameter == "rod_length_mm":
        return design.crank_radius_mm / s, "exact"
    return design.rod_length_mm * s, "exact"


def _bisect(design: Design, target_deg: float, parameter: str) -> float:
    """Scan the parameter's range on the closed form, then bisect the first bracket."""
    rng = parameter_range(parameter)
    values = np.linspace(rng.min, rng.max, GRID)
    pp = _amplitudes(design, parameter, values)
    gap = pp - target_deg
    brackets = np.flatnonzero(np.isfinite(gap[:-1]) & np.isfinite(gap[1:])
                              & (np.sign(gap[:-1]) != np.sign(gap[1:])))
    if brackets.size == 0:
        finite = pp[np.isfinite(pp)]
        span = (f"from {finite.min():.2f} to {finite.max():.2f} deg" if finite.size
                else "nowhere")
        raise DesignError("not-assemblable", f"No {parameter_words(parameter)} in its range "
                          "gives "
                          f"{target_deg:g} deg: this design flaps {span} there.", parameter)
    lo, hi = values[brackets[0]], values[brackets[0] + 1]
    f_lo = gap[brackets[0]]
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        f_mid = _amplitudes(design, parameter, np.array([mid]))[0] - target_deg
        if np.sign(f_mid) == np.sign(f_lo):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _amplitudes(design: Design, parameter: str, values: np.ndarray) -> np.ndarray:
    """Peak-to-peak flapping (deg) of the design with parameter = each value (NaN if the
    rotations cannot run; strokes are not limited here, they are checked on the proposal)."""
    batch = batch_of(design, **{parameter: values})
    ev = evaluate(batch, crank_angles(36), accelerations=False, poses=False)
    pp = np.degrees(ev.figures.psi_max - ev.figures.psi_min)
    rotations_ok = (ev.codes == 0) | (ev.codes == code_of("stroke-exceeded"))
    return np.where(rotations_ok, pp, np.nan)


@dataclass(frozen=True)
class JacobianReport:
    """The serial chain crank -> c1 -> c2 -> c3 -> lever tip, at one crank angle.

    Attributes:
        crank_deg: where it is evaluated.
        velocity_ratio: d(flap)/d(crank), dimensionless.
        jacobian: (6, 4) columns [u_i x (p_tip - p_i); u_i] of the crank, c1, c2, c3 rotation
            axes in their current place (linear part in mm/rad, angular part unitless).
        manipulability: Yoshikawa's sqrt(det(J^T J)) (zero at a singular pose).
        slide_condition: condition number of the slide matrix [u1, -v, -u3] (inf at a jam).
        slide_det: its determinant (signed; zero at a jam).
    """

    crank_deg: float
    velocity_ratio: float
    jacobian: np.ndarray
    manipulability: float
    slide_condition: float
    slide_det: float

    def as_dict(self) -> dict:
        return {"crank_deg": self.crank_deg, "velocity_ratio": self.velocity_ratio,
                "jacobian": self.jacobian.tolist(), "manipulability": self.manipulability,
                "slide_condition": self.slide_condition, "slide_det": self.slide_det}


def jacobian_at(design: Design, crank_deg: float) -> JacobianReport:
    """Evaluate the paper's serial-chain Jacobian on the closed-loop pose at `crank_deg`.

    Raises:
        DesignError: the design is rejected (its reason).
    """
    solve(design, 36)  # the design must run at all; raises its rejection otherwise
    batch = batch_of(design)
    prepared = prepare(batch)
    theta = np.array([math.radians(crank_deg % 360.0)])
    state = evaluate(batch, theta, prepared=prepared).state.at(0)
    g = prepared[0].at(0)
    rot = {b: r[0] for b, r in state.rot.items()}
    trans = {b: t[0] for b, t in state.trans.items()}
    axes = [  # (direction, point) of each rotation axis, now, carried by the body before it
        (np.array([0.0, 0.0, 1.0]), np.zeros(3)),
        (rot["crank"] @ g.u1, rot["crank"] @ g.pin + trans["crank"]),
        (rot["frame"] @ g.u2, rot["frame"] @ g.q2 + trans["frame"]),
        (g.u3, g.p3),
    ]
    tip = rot["frame"] @ g.lever_tip + trans["frame"]
    jac = np.array([np.concatenate([np.cross(u, tip - p), u]) for u, p in axes]).T
    mat = np.column_stack([axes[1][0], -axes[2][0], -axes[3][0]])
    sv = np.linalg.svd(mat, compute_uv=False)
    return JacobianReport(
        crank_deg=float(crank_deg), velocity_ratio=float(state.psi_rate[0] / design.crank_rad_s),
        jacobian=jac, manipulability=float(math.sqrt(max(np.linalg.det(jac.T @ jac), 0.0))),
        slide_condition=float(sv[0] / sv[-1]) if sv[-1] > 1e-15 else math.inf,
        slide_det=float(np.linalg.det(mat)))

