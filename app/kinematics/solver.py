"""`solve(design)`: one crank turn of the closed loop, or a `DesignError` saying why not."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partial

import numpy as np

from . import planar, spatial
from .cycle import Cycle, build_cycle
from .design import Design
from .errors import DesignError, Warning
from .geometry import reference_geometry
from .loop import LoopState
from .numeric import solve_numeric

MIN_SAMPLES, MAX_SAMPLES = 8, 100_000
METHODS = ("closed-form", "numeric")

#: Below this peak-to-peak flapping (deg) the frame does not turn at all.
NO_FLAP_DEG = 1e-6
QUICK_RETURN = 0.005       # |upstroke share - 0.5| that counts as a quick return
NEAR_SINGULAR_DET = 0.1    # |det [u1, v, u3]| below which the slides are sensitive
NEAR_STROKE = 0.9          # share of the stroke limit that earns a warning


def solve(design: Design, samples: int = 360, method: str = "closed-form") -> Cycle:
    """Solve the loop at crank_deg = 360 k / samples, k = 0..samples-1.

    Args:
        design: the mechanism.
        samples: number of crank angles, MIN_SAMPLES..MAX_SAMPLES.
        method: "closed-form" (the product) or "numeric" (Newton continuation, for checking).

    Raises:
        DesignError: with `.reason` saying why the design cannot run.
    """
    _check_request(samples, method)
    geom = reference_geometry(design)
    theta = 2.0 * math.pi * np.arange(samples) / samples
    if design.reading == "planar":
        eps = design.frame_width_mm + design.rod_offset_mm
        flap = partial(planar.flap_angle, geom, eps, design.branch)
        solver = planar.solve_planar
    else:
        spatial.check_spatial(design, geom)
        flap = partial(spatial.flap_angle, geom)
        solver = spatial.solve_spatial
    if method == "numeric":
        solver = solve_numeric
    state = solver(design, geom, theta)
    _check_state(design, state)
    cycle = build_cycle(design, geom, state, method, flap)
    _check_cycle(design, cycle)
    return replace(cycle, warnings=_warnings(design, state, cycle))


def _check_request(samples: int, method: str) -> None:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise DesignError("invalid-parameter", f"samples must be a whole number from "
                          f"{MIN_SAMPLES} to {MAX_SAMPLES}, not {samples!r}.", "samples")
    if method not in METHODS:
        raise DesignError("invalid-parameter", f"method must be one of {', '.join(METHODS)}, "
                          f"not {method!r}.", "method")


def _check_state(design: Design, state: LoopState) -> None:
    values = (state.joint_angles, state.slides, state.psi_rate, state.psi_accel,
              state.slide3_rate, state.slide3_accel)
    if not all(np.isfinite(v).all() for v in values):
        raise DesignError("jams", "Somewhere in the turn the three slide axes fall into one "
                          "plane and the slides would have to be infinite: the mechanism jams.")
    pp = math.degrees(np.ptp(state.psi))
    if pp < NO_FLAP_DEG:
        shuttle = float(np.ptp(state.slides[:, 2]))
        lesson = (" This is Table 1 of the paper taken literally." if design.reading == "table-1"
                  else "")
        raise DesignError(
            "no-flapping", "The frame cannot turn about the hinge: with c1 parallel to the "
            f"crank axis the rotations lock, and the frame only shuttles {shuttle:.2f} mm along "
            f"c3.{lesson} Tilt c1 on the crank (spatial reading) to make the wing flap.",
            "reading")


def _check_cycle(design: Design, cycle: Cycle) -> None:
    for name, stroke in zip(("c1", "c2", "c3"), cycle.summary.slide_stroke_mm):
        if stroke > design.stroke_limit_mm * (1.0 + 1e-9):
            raise DesignError(
                "stroke-exceeded", f"Joint {name} would have to slide {stroke:.2f} mm per turn, "
                f"more than the {design.stroke_limit_mm:g} mm it has: the joint hits its end "
                "stop. Raise the stroke limit or make the offsets smaller.", "stroke_limit_mm")


def _warnings(design: Design, state: LoopState, cycle: Cycle) -> tuple[Warning, ...]:
    out: list[Warning] = []
    s = cycle.summary
    if design.reading == "planar":
        out.append(Warning("idle-dof", "The rod and the frame can slide together along the "
                           "axes (an idle freedom, held at 0 here) and one constraint is "
                           "redundant."))
        out.append(Warning("structurally-unstable", "The planar reading only moves if c1 and c3 "
                           "are exactly parallel: a 0.5 deg misalignment locks or jams it."))
    elif state.slide_det is not None:
        det = np.abs(state.slide_det)
        if det.min() < NEAR_SINGULAR_DET:
            at = float(cycle.crank_deg[int(np.argmin(det))])
            out.append(Warning("near-singular", f"Near crank angle {at:.0f} deg the three "
                               "joint axes are close to one plane: the slides react strongly "
                               "and the joints may bind."))
    if abs(s.upstroke_fraction - 0.5) > QUICK_RETURN:
        out.append(Warning("quick-return", f"The upstroke takes {100 * s.upstroke_fraction:.1f}%"
                           f" of the turn and the downstroke {100 * s.downstroke_fraction:.1f}%: "
                           "a quick return."))
    for name, stroke in zip(("c1", "c2", "c3"), s.slide_stroke_mm):
        if stroke > NEAR_STROKE * design.stroke_limit_mm:
            out.append(Warning("stroke-near-limit", f"Joint {name} uses {stroke:.2f} mm of its "
                               f"{design.stroke_limit_mm:g} mm stroke."))
    return tuple(out)
