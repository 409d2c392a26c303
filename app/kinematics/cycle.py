"""The `Cycle`: one solved crank turn, the single object everything downstream reads."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import se3
from .design import Design
from .errors import DesignError, Warning
from .forms import speed_squared
from .loop import LoopState
from .summary import (
    Summary,
    flap_extremes,
    peak_triples,
    trail_shape,
    triple_peak,
    upstroke_fraction,
)

BODIES = ("crank", "rod", "frame")

#: Array fields of a `Cycle`, with their shapes, in export order.
ARRAY_FIELDS = {
    "crank_deg": "(N,)", "time_s": "(N,)", "flap_deg": "(N,)", "flap_rate_rad_s": "(N,)",
    "flap_accel_rad_s2": "(N,)", "lever_tip_mm": "(N, 3)", "wing_tip_mm": "(N, 3)",
    "lever_tip_velocity_m_s": "(N, 3)", "wing_tip_velocity_m_s": "(N, 3)",
    "lever_tip_accel_m_s2": "(N, 3)", "wing_tip_accel_m_s2": "(N, 3)",
    "joint_angles_deg": "(N, 4)", "slides_mm": "(N, 3)",
}


@dataclass(frozen=True)
class Cycle:
    """One crank turn sampled at crank_deg = 360 k / N, k = 0..N-1 (arrays read-only).

    Attributes:
        crank_deg, time_s: (N,) crank angle (deg) and time (s) at `design.crank_hz`.
        flap_deg, flap_rate_rad_s, flap_accel_rad_s2: (N,) flapping angle psi about c3
            relative to the reference, its rate and acceleration.
        lever_tip_mm, wing_tip_mm: (N, 3) tip positions, ground frame.
        *_velocity_m_s, *_accel_m_s2: (N, 3) their velocities and accelerations.
        joint_angles_deg: (N, 4) crank, c1, c2, c3 rotations relative to the reference.
        slides_mm: (N, 3) c1, c2, c3 slides relative to the reference.
        poses: "crank", "rod", "frame" -> (N, 4, 4) world-from-body transforms relative to the
            reference assembly (identity at sample 0), translations in mm.
        summary: per-cycle figures; warnings: what the user should know.
        failures: the requirements the design fails, for a cycle solved with
            `solve(..., require=False)` (empty for an accepted design).
    """

    design: Design
    method: str
    crank_deg: np.ndarray
    time_s: np.ndarray
    flap_deg: np.ndarray
    flap_rate_rad_s: np.ndarray
    flap_accel_rad_s2: np.ndarray
    lever_tip_mm: np.ndarray
    wing_tip_mm: np.ndarray
    lever_tip_velocity_m_s: np.ndarray
    wing_tip_velocity_m_s: np.ndarray
    lever_tip_accel_m_s2: np.ndarray
    wing_tip_accel_m_s2: np.ndarray
    joint_angles_deg: np.ndarray
    slides_mm: np.ndarray
    poses: dict[str, np.ndarray]
    summary: Summary
    warnings: tuple[Warning, ...] = field(default=())
    failures: tuple[DesignError, ...] = field(default=())

    @property
    def samples(self) -> int:
        return len(self.crank_deg)

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-sample arrays by field name, in export order."""
        return {name: getattr(self, name) for name in ARRAY_FIELDS}


@dataclass(frozen=True)
class Figures:
    """Per-cycle numbers of M designs (each (M,) or (M, 3)), shared by `solve` and the sweep.

    Angles in rad, speeds in mm/s, strokes in mm.
    """

    theta_min: np.ndarray
    theta_max: np.ndarray
    psi_min: np.ndarray
    psi_max: np.ndarray
    lever_speed_max: np.ndarray
    wing_speed_max: np.ndarray
    slide_strokes: np.ndarray


def cycle_figures(state: LoopState, lever_mm: np.ndarray, span_mm: np.ndarray,
                  refine: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None
                  ) -> Figures:
    """Figures of a batched state (M designs); lever and span (M,) in mm.

    A point of the frame at distance R from c3 moves at speed sqrt((R psi_rate)^2 + (c3 slide
    rate)^2): the frame only turns about c3 and slides along it. Maxima and strokes are refined
    between samples by parabolas, so a coarse sweep and a fine solve report the same figures.
    """
    theta_ext, psi_ext = flap_extremes(state.theta, state.psi, refine)
    m, n = state.psi.shape
    slides = np.moveaxis(state.slides, -1, 0)  # (3, M, N)
    rate, slide = state.psi_rate, state.slide3_rate
    # One refinement call for all eight maxima: +-slides, lever and wing speed squared.
    triples = peak_triples(np.concatenate([
        slides, -slides, speed_squared(lever_mm[:, None], rate, slide)[None],
        speed_squared(span_mm[:, None], rate, slide)[None]]).reshape(-1, n)).reshape(8, m, 3)
    return figures_of(theta_ext, psi_ext, np.moveaxis(triples, 0, 1))


def figures_of(theta_ext: np.ndarray, psi_ext: np.ndarray, triples: np.ndarray) -> Figures:
    """Figures from the flapping extremes (M, 2) and the largest samples (M, 8, 3) (between
    their neighbours) of slides c1..c3, minus slides c1..c3, lever and wing speed squared."""
    peaks = triple_peak(triples)
    return Figures(
        theta_min=theta_ext[:, 0], theta_max=theta_ext[:, 1],
        psi_min=psi_ext[:, 0], psi_max=psi_ext[:, 1],
        lever_speed_max=np.sqrt(peaks[:, 6]), wing_speed_max=np.sqrt(peaks[:, 7]),
        slide_strokes=peaks[:, 0:3] + peaks[:, 3:6])


def build_cycle(design: Design, state: LoopState, tips: tuple[np.ndarray, ...],
                figures: Figures, method: str, warnings: tuple[Warning, ...] = (),
                spinning: bool = False, failures: tuple[DesignError, ...] = ()) -> Cycle:
    """Assemble the `Cycle` of one design from batch-of-one results.

    Args:
        tips: position, velocity, acceleration of (lever tip, wing tip), each (1, N, 2, 3).
        spinning: the output turns fully (a failing design solved anyway): the flapping and
            joint angles are unwrapped into a continuous turn and the summary says so.
    """
    state = state.at(0)
    pos, vel, acc = (t[0] for t in tips)
    psi, joint_angles = state.psi, state.joint_angles
    if spinning:
        psi, joint_angles = np.unwrap(psi), np.unwrap(joint_angles, axis=0)
        sense = 1.0 if psi[-1] > psi[0] else -1.0
        flap = (min(0.0, 360.0 * sense), max(0.0, 360.0 * sense))
        up, shape = (1.0 if sense > 0 else 0.0), "arc"
    else:
        flap = (math.degrees(figures.psi_min[0]), math.degrees(figures.psi_max[0]))
        up = float(upstroke_fraction(figures.theta_min[0], figures.theta_max[0]))
        shape = trail_shape(state.psi, state.slides[:, 2])
    summary = Summary(
        flap_min_deg=flap[0], flap_max_deg=flap[1], flap_pp_deg=flap[1] - flap[0],
        upstroke_fraction=up, downstroke_fraction=1.0 - up,
        lever_tip_speed_max_m_s=float(figures.lever_speed_max[0]) / 1e3,
        wing_tip_speed_max_m_s=float(figures.wing_speed_max[0]) / 1e3,
        slide_stroke_mm=tuple(float(s) for s in figures.slide_strokes[0]),
        stroke_limit_mm=design.stroke_limit_mm, trail_shape=shape)
    poses = {b: se3.transforms(state.rot[b], state.trans[b]) for b in BODIES}
    arrays = dict(
        crank_deg=np.degrees(state.theta), time_s=state.theta / design.crank_rad_s,
        flap_deg=np.degrees(psi), flap_rate_rad_s=state.psi_rate,
        flap_accel_rad_s2=state.psi_accel,
        lever_tip_mm=pos[:, 0], wing_tip_mm=pos[:, 1],
        lever_tip_velocity_m_s=vel[:, 0] / 1e3, wing_tip_velocity_m_s=vel[:, 1] / 1e3,
        lever_tip_accel_m_s2=acc[:, 0] / 1e3, wing_tip_accel_m_s2=acc[:, 1] / 1e3,
        joint_angles_deg=np.degrees(joint_angles), slides_mm=state.slides)
    for name, value in list(arrays.items()):
        arrays[name] = np.ascontiguousarray(value)
    for value in list(arrays.values()) + list(poses.values()):
        value.setflags(write=False)
    return Cycle(design=design, method=method, poses=poses, summary=summary,
                 warnings=warnings, failures=failures, **arrays)
