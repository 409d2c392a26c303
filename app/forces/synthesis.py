"""What it would take to fly: the crank frequency, rod length or crank radius for a target
lift-to-weight.

Lift goes with the square of the flapping rate, so with the crank frequency it scales exactly
(f = f0 sqrt(target / now), the motion's shape does not change). Through the amplitude (rod
length or crank radius: the tilt of c1) it is found by scanning and bisecting the batched
kinematics' flapping rate (scipy's Brent method) through the same blade elements as
`solve_forces`. The answer is
given even where it lies outside the lab's slider range, with that said: "about 220 Hz" is
the finding for the paper prototype, whose crank goes to 100 Hz here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..kinematics import Design, DesignError
from ..kinematics.design import batch_of, either_words, parameter_range, parameter_words
from ..kinematics.reasons import code_of
from ..kinematics.solver import crank_angles, evaluate, prepare
from ..parts import layout_of, wing_root_mm
from .aero import WingShape
from .solver import solve_forces
from .summary import lift_to_weight

LIFT_PARAMETERS = ("crank_hz", "rod_length_mm", "crank_radius_mm")
SCAN = 240
SCAN_SAMPLES = 36    # the mean square flapping rate is exact to rounding well before
SAMPLES = 360


@dataclass(frozen=True)
class LiftProposal:
    """A change that makes the design lift `target` times its weight.

    Attributes:
        parameter, value: what to change, and to what (in the parameter's unit; may lie
            outside the lab's range, see `in_range`).
        target: the lift-to-weight asked for.
        method: "exact" (lift ~ frequency squared) or "root" (Brent's method).
        flap_pp_deg, crank_hz: the flapping amplitude and crank frequency at that value.
        in_range: the value is inside the parameter's slider range.
        design: the proposed design, when it is in range and runs (else None).
        lift_to_weight: what `solve_forces` gives for it (None without a design).
        note: why there is no design ("" when there is one).
    """

    parameter: str
    value: float
    target: float
    method: str
    flap_pp_deg: float
    crank_hz: float
    in_range: bool
    design: Design | None
    lift_to_weight: float | None
    note: str

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "value": self.value, "target": self.target,
                "method": self.method, "flap_pp_deg": self.flap_pp_deg,
                "crank_hz": self.crank_hz, "in_range": self.in_range,
                "design": None if self.design is None else self.design.as_dict(),
                "lift_to_weight": self.lift_to_weight, "note": self.note}


def synthesize_lift(design: Design, target: float = 1.0, parameter: str = "crank_hz",
                    samples: int = SAMPLES) -> LiftProposal:
    """The value of `parameter` for which `design` lifts `target` times its weight.

    Raises:
        DesignError: an unknown parameter or target, a rejected base design, or a target no
            value of the parameter reaches.
    """
    if parameter not in LIFT_PARAMETERS:
        raise DesignError("invalid-parameter", f"Lift synthesis changes the "
                          f"{either_words(LIFT_PARAMETERS)}, not {parameter!r}.", parameter)
    if isinstance(target, bool) or not isinstance(target, (int, float)) \
            or not 0.0 < target < 1e3 or not math.isfinite(target):
        raise DesignError("invalid-parameter", "The target lift-to-weight must be a positive "
                          "number below 1000 (1 = hover).", "target_lift_to_weight")
    base = solve_forces(design, samples)
    now = base.summary.lift_to_weight
    if parameter == "crank_hz":
        value = design.crank_hz * math.sqrt(target / now)
        return _proposal(design, parameter, value, target, "exact",
                         base.cycle.summary.flap_pp_deg, samples)
    value = _bisect(design, parameter, target, now, samples)
    pp = float(_lift_and_pp(design, parameter, np.array([value]), samples)[1][0])
    return _proposal(design, parameter, value, target, "root", pp, samples)


def _proposal(design: Design, parameter: str, value: float, target: float, method: str,
              pp: float, samples: int) -> LiftProposal:
    rng = parameter_range(parameter)
    in_range = rng.min <= value <= rng.max
    hz = value if parameter == "crank_hz" else design.crank_hz
    proposed, achieved, note = None, None, ""
    if not in_range:
        note = (f"The {parameter_words(parameter)} {value:.3g} {rng.unit} is outside the "
                f"range this lab covers ({rng.min:g} to {rng.max:g} {rng.unit}).")
    else:
        try:
            proposed = design.replace(**{parameter: value})
            achieved = solve_forces(proposed, samples).summary.lift_to_weight
        except DesignError as err:
            proposed, note = None, f"The {parameter_words(parameter)} would be {value:.3g} " \
                f"{rng.unit}, but then: {err.message}"
    return LiftProposal(parameter, float(value), float(target), method, float(pp), float(hz),
                        in_range, proposed, achieved, note)


def _domain(design: Design, parameter: str) -> np.ndarray:
    """Candidate values, beyond the lab's range where the geometry allows (r > L1)."""
    rng = parameter_range(parameter)
    if parameter == "rod_length_mm":
        low = design.crank_radius_mm * 1.0005
        return np.geomspace(low, max(rng.max, 4.0 * design.rod_length_mm), SCAN)
    return np.linspace(min(rng.min, 0.1 * design.crank_radius_mm),
                       design.rod_length_mm * 0.9995, SCAN)


def _lift_and_pp(design: Design, parameter: str, values: np.ndarray, samples: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Lift-to-weight and peak-to-peak flapping (deg) of the design with parameter = each
    value (NaN where the rotations cannot run; ranges and strokes are not limited here)."""
    batch = batch_of(design, **{parameter: values})
    prepared = prepare(batch, validated=True)      # beyond the sliders, on purpose
    ev = evaluate(batch, crank_angles(samples), accelerations=False, poses=False,
                  prepared=prepared)
    runs = (ev.codes == 0) | (ev.codes == code_of("stroke-exceeded"))
    lay = layout_of(batch, ev.geom)
    wing = WingShape.of(wing_root_mm(lay), batch.wing_span_mm, batch.wing_chord_mm,
                        batch.wing_pitch_deg)
    lw = lift_to_weight(wing.mean_lift_n(ev.state.psi_rate), batch.vehicle_mass_g)
    pp = np.degrees(ev.figures.psi_max - ev.figures.psi_min)
    return np.where(runs, lw, np.nan), np.where(runs, pp, np.nan)


def _bisect(design: Design, parameter: str, target: float, now: float, samples: int) -> float:
    """Scan the (extended) domain coarsely, then Brent's method in the bracket nearest the
    design's own value."""
    values = _domain(design, parameter)
    lw, _ = _lift_and_pp(design, parameter, values, SCAN_SAMPLES)
    gap = lw - target
    brackets = np.flatnonzero(np.isfinite(gap[:-1]) & np.isfinite(gap[1:])
                              & (np.sign(gap[:-1]) != np.sign(gap[1:])))
    if brackets.size == 0:
        finite = lw[np.isfinite(lw)]
        span = (f"from {finite.min():.3g} to {finite.max():.3g}" if finite.size
                else "nowhere")
        words = parameter_words(parameter)
        raise DesignError("not-assemblable", f"No {words} makes this design lift "
                          f"{target:g} times its weight: it lifts {span} times its weight "
                          f"as the {words} varies (now {now:.3g}).", parameter)
    k = brackets[np.argmin(np.abs(values[brackets] - getattr(design, parameter)))]

    def gap_at(value: float) -> float:
        return float(_lift_and_pp(design, parameter, np.array([value]), samples)[0][0]
                     - target)

    return float(brentq(gap_at, values[k], values[k + 1], xtol=1e-12, rtol=1e-12))

