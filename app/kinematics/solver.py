"""`solve(design)`: one crank turn of the closed loop, or a `DesignError` saying why not.

`evaluate` is the one pipeline behind it, vectorised over a `Batch` of designs: checks, the
reading's closed-form solver, tip motion, per-cycle figures and the checks that need the
cycle. `solve` runs it on a batch of one; the sweep runs it on many.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from . import planar, spatial
from .cycle import Cycle, Figures, build_cycle, cycle_figures
from .design import Batch, Design, batch_of
from .errors import DesignError, Warning
from .geometry import ReferenceGeometry, build_geometry, design_geometry
from .loop import LoopState, frame_point_motion
from .numeric import solve_numeric
from .reasons import CAUSE_NAMES, Codes, code_of, reject
from .summary import parabolic_extremes

MIN_SAMPLES, MAX_SAMPLES = 8, 100_000
METHODS = ("closed-form", "numeric")

#: Below this peak-to-peak flapping (rad) the frame does not turn at all.
NO_FLAP_RAD = math.radians(1e-6)
QUICK_RETURN = 0.005       # |upstroke share - 0.5| that counts as a quick return
NEAR_SINGULAR_DET = 0.1    # |det [u1, v, u3]| below which the slides are sensitive
NEAR_STROKE = 0.9          # share of the stroke limit that earns a warning
JOINTS = ("c1", "c2", "c3")
STROKE_TOLERANCE = 1e-9    # relative: a stroke this close to the limit still fits
#: Causes found at the reference assembly itself (crank angle 0).
AT_REFERENCE = ("jams-parallel", "jams-coplanar", "c2-unplaceable")


@dataclass(frozen=True)
class Evaluation:
    """Everything `evaluate` found for M designs; `codes` (M,) is 0 where accepted."""

    geom: ReferenceGeometry
    state: LoopState
    tips: tuple[np.ndarray, np.ndarray, np.ndarray] | None   # only with poses
    figures: Figures
    codes: np.ndarray
    finite: np.ndarray          # (M,) every slide and rate finite at every sample
    batch: Batch


def solve(design: Design, samples: int = 360, method: str = "closed-form",
          require: bool = True) -> Cycle:
    """Solve the loop at crank_deg = 360 k / samples, k = 0..samples-1.

    Args:
        design: the mechanism.
        samples: number of crank angles, MIN_SAMPLES..MAX_SAMPLES.
        method: "closed-form" (the product) or "numeric" (Newton continuation, for checking).
        require: reject a design that fails a requirement (the default). With False, a design
            that turns through a full cycle but fails a requirement (no-flapping,
            stroke-exceeded, output-rotates) is solved as it really moves, its failures in
            `cycle.failures` (a stroke-exceeded one per overrunning joint, worst first, with
            `err.joint`); a spinning output's flapping angle runs through a full turn.

    Raises:
        DesignError: with `.reason` saying why the design cannot run (with require=False:
            why it cannot turn; `.crank_deg` says where, when it fails at one angle).
    """
    if not isinstance(design, Design):   # a planar mechanism of the registry (mechanisms/)
        from .mechanisms import solve_mechanism
        return solve_mechanism(design, samples)  # type: ignore[return-value]
    _check_request(samples, method)
    batch = batch_of(design)
    geom, codes = prepare_design(design, batch)
    code = int(codes.codes[0])
    spinning = bool(code) and not require and CAUSE_NAMES[code - 1] == "output-rotates"
    if code and not spinning:
        raise _rejection(code, design, geom.at(0))
    if spinning:   # turns like a drag link, unless c2 cannot bridge c1 and c3 somewhere
        for cause, mask in spatial.spatial_causes(batch)[2:]:
            if mask[0]:
                raise _rejection(code_of(cause), design, geom.at(0))
        codes = Codes(1)
    ev = evaluate(batch, crank_angles(samples), method=method, prepared=(geom, codes))
    if require and ev.codes[0]:
        raise _rejection(int(ev.codes[0]), design, ev.geom.at(0), ev)
    failures = _failures(design, ev, spinning) if not require else ()
    cycle = build_cycle(design, ev.state, ev.tips, ev.figures, method, spinning=spinning,
                        failures=failures)
    rocks = not any(f.reason in ("output-rotates", "no-flapping") for f in failures)
    return replace(cycle, warnings=_warnings(design, ev.state.at(0), cycle, rocks))


def _failures(design: Design, ev: Evaluation, spinning: bool) -> tuple[DesignError, ...]:
    """The requirements a turning design fails (require=False), or its DesignError if the
    turn itself breaks (slides running off to infinity)."""
    out = [reject(code_of("output-rotates"), design)] if spinning else []
    for cause, mask in cycle_causes(ev.batch, ev.finite, ev.figures):
        if not mask[0] or (spinning and cause == "no-flapping"):
            continue
        if cause == "slides-infinite":
            raise _rejection(code_of(cause), design, ev.geom.at(0), ev)
        if cause == "stroke-exceeded":
            out.extend(_stroke_failures(design, ev))
        else:
            out.append(_rejection(code_of(cause), design, ev.geom.at(0), ev))
    return tuple(out)


def _stroke_failures(design: Design, ev: Evaluation) -> list[DesignError]:
    strokes = ev.figures.slide_strokes[0]
    over = [i for i in np.argsort(-strokes, kind="stable")
            if strokes[i] > design.stroke_limit_mm * (1.0 + STROKE_TOLERANCE)]
    return [reject(code_of("stroke-exceeded"), design, joint=JOINTS[i], stroke=float(strokes[i]))
            for i in over]


def crank_angles(samples: int) -> np.ndarray:
    """The sampled crank angles (samples,), rad."""
    return 2.0 * math.pi * np.arange(samples) / samples


def evaluate(batch: Batch, theta: np.ndarray, method: str = "closed-form",
             accelerations: bool = True, poses: bool = True,
             prepared: tuple[ReferenceGeometry, Codes] | None = None) -> Evaluation:
    """Run every check and the solver on M designs at crank angles theta (N,).

    Rejected designs are still computed on harmless stand-in values (so the batch stays
    rectangular); their `codes` say why they are rejected. The numeric method takes a batch
    of one design that passed the checks made before solving. `prepared`: the result of
    `prepare(batch)` when the caller already has it.
    """
    geom, codes = prepared or prepare(batch)
    with np.errstate(all="ignore"):
        if batch.reading == "planar":
            flap = partial(planar.flap_angle, geom, planar.slot_offset(batch), batch.branch)
            closed_form = partial(planar.solve_planar, geom, batch)
        else:
            loop = spatial.SphericalLoop.of(geom)
            closed_form = partial(spatial.solve_spatial, geom, batch.crank_rad_s, loop=loop)
        if method == "numeric":
            state = solve_numeric(geom.at(0), float(batch.crank_rad_s[0]), theta)
            refine = None
        else:
            state = closed_form(theta, accelerations, poses)
            refine = (partial(parabolic_extremes, theta, state.psi, flap=flap)
                      if batch.reading == "planar" else partial(loop.extremes, theta))
        tips = (frame_point_motion(state, np.stack([geom.lever_tip, geom.wing_tip], axis=1),
                                   geom.p3, geom.u3) if poses else None)
        figures = cycle_figures(state, batch.lever_length_mm, batch.wing_span_mm, refine)
    finite = np.isfinite(state.slides).all(axis=(-1, -2)) & np.isfinite(state.psi_rate).all(-1)
    check_cycle(batch, finite, figures, codes)
    return Evaluation(geom, state, tips, figures, codes.codes, finite, batch)


def prepare(batch: Batch, validated: bool = False) -> tuple[ReferenceGeometry, Codes]:
    """The reference geometry and the rejections known before solving (M designs).

    `validated`: the batch holds `Design`s, which check their parameters on construction.
    """
    codes = Codes(batch.size)
    if not validated:
        codes.add(batch.invalid(), "invalid")
    geom, geom_codes = build_geometry(batch)
    codes.merge(geom_codes)
    if batch.reading != "planar":
        with np.errstate(invalid="ignore"):
            spatial.check_spatial(batch, codes)
    return geom, codes


def prepare_design(design: Design, batch: Batch) -> tuple[ReferenceGeometry, Codes]:
    """`prepare` of one (validated) design, its geometry from `design_geometry`."""
    geom, code = design_geometry(design)
    codes = Codes(1)
    codes.codes[0] = code
    if batch.reading != "planar":
        with np.errstate(invalid="ignore"):
            spatial.check_spatial(batch, codes)
    return geom, codes


def _check_request(samples: int, method: str) -> None:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise DesignError("invalid-parameter", f"samples must be a whole number from "
                          f"{MIN_SAMPLES} to {MAX_SAMPLES}, not {samples!r}.", "samples")
    if method not in METHODS:
        raise DesignError("invalid-parameter", f"method must be one of {', '.join(METHODS)}, "
                          f"not {method!r}.", "method")


def check_cycle(batch: Batch, finite: np.ndarray, figures: Figures, codes: Codes) -> None:
    """Mark the rejections found over the cycle; finite (M,): every slide and rate finite."""
    for cause, mask in cycle_causes(batch, finite, figures):
        codes.add(mask, cause)


def cycle_causes(batch: Batch, finite: np.ndarray, figures: Figures
                 ) -> list[tuple[str, np.ndarray]]:
    """The rejections found over the cycle, in the order they are reported: (cause, (M,))."""
    over = figures.slide_strokes > batch.stroke_limit_mm[:, None] * (1.0 + STROKE_TOLERANCE)
    return [("slides-infinite", ~finite),
            ("no-flapping", figures.psi_max - figures.psi_min < NO_FLAP_RAD),
            ("stroke-exceeded", over.any(axis=-1))]


def _rejection(code: int, design: Design, geom: ReferenceGeometry,
               ev: Evaluation | None = None) -> DesignError:
    """The rejection of one design (geometry fields (3,)), with its numbers in the sentence
    and, for a design that cannot turn, where the turn fails."""
    crank_deg = _failure_crank_deg(CAUSE_NAMES[code - 1], design, geom, ev)
    if ev is None:
        return reject(code, design, crank_deg)
    strokes = ev.figures.slide_strokes[0]
    worst = int(np.argmax(strokes / design.stroke_limit_mm))
    lesson = " This is Table 1 of the paper taken literally." if design.reading == "table-1" \
        else ""
    return reject(code, design, crank_deg, shuttle=float(np.ptp(ev.state.slides[0, :, 2])),
                  lesson=lesson, joint=JOINTS[worst], stroke=float(strokes[worst]))


def _failure_crank_deg(cause: str, design: Design, geom: ReferenceGeometry,
                       ev: Evaluation | None) -> float | None:
    """Crank angle (deg) where the turn fails, None where it fails everywhere or turns."""
    if cause in AT_REFERENCE:
        return 0.0
    if cause == "slot-too-far":   # the pin comes closest to the hinge at crank angle 0
        reach = design.rod_length_mm + design.crank_radius_mm
        return 0.0 if reach > design.frame_width_mm + design.rod_offset_mm else None
    if cause in ("change-point", "c2-range", "dead-point"):
        return spatial.failure_crank_deg(geom, cause, (design.twist_c1_c2_deg,
                                                       design.twist_c2_c3_deg))
    if cause == "slides-infinite" and ev is not None:
        state = ev.state
        bad = ~(np.isfinite(state.slides[0]).all(-1) & np.isfinite(state.psi_rate[0]))
        return float(np.degrees(state.theta[int(np.argmax(bad))]))
    return None


def _warnings(design: Design, state: LoopState, cycle: Cycle,
              rocks: bool = True) -> tuple[Warning, ...]:
    """What the user should know; `rocks`: the frame rocks (the stroke split means something)."""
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
    if abs(s.upstroke_fraction - 0.5) > QUICK_RETURN and rocks:
        out.append(Warning("quick-return", f"The upstroke takes {100 * s.upstroke_fraction:.1f}%"
                           f" of the turn and the downstroke {100 * s.downstroke_fraction:.1f}%: "
                           "a quick return."))
    for name, stroke in zip(JOINTS, s.slide_stroke_mm):
        if stroke > NEAR_STROKE * design.stroke_limit_mm:
            out.append(Warning("stroke-near-limit", f"Joint {name} uses {stroke:.2f} mm of its "
                               f"{design.stroke_limit_mm:g} mm stroke."))
    return tuple(out)
