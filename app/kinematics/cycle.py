"""The `Cycle`: one solved crank turn, the single object everything downstream reads."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import se3
from .design import Design
from .errors import Warning
from .geometry import ReferenceGeometry
from .loop import LoopState, frame_point_motion
from .summary import Summary, flap_extremes, trail_shape, upstroke_fraction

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

    @property
    def samples(self) -> int:
        return len(self.crank_deg)

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-sample arrays by field name, in export order."""
        return {name: getattr(self, name) for name in ARRAY_FIELDS}


def build_cycle(design: Design, geom: ReferenceGeometry, state: LoopState, method: str,
                flap: Callable[[np.ndarray], np.ndarray],
                warnings: tuple[Warning, ...] = ()) -> Cycle:
    """Assemble the `Cycle` of a solved loop; `flap` evaluates psi(theta) for refinements."""
    pos, vel, acc = frame_point_motion(state, np.stack([geom.lever_tip, geom.wing_tip]),
                                       geom.p3, geom.u3)
    lever, wing = (pos[:, 0], vel[:, 0], acc[:, 0]), (pos[:, 1], vel[:, 1], acc[:, 1])
    theta_ext, psi_ext = flap_extremes(state.theta, state.psi, flap)
    up = upstroke_fraction(theta_ext[0], theta_ext[1])
    strokes = np.ptp(state.slides, axis=0)
    summary = Summary(
        flap_min_deg=math.degrees(psi_ext[0]), flap_max_deg=math.degrees(psi_ext[1]),
        flap_pp_deg=math.degrees(psi_ext[1] - psi_ext[0]),
        upstroke_fraction=up, downstroke_fraction=1.0 - up,
        lever_tip_speed_max_m_s=float(np.linalg.norm(lever[1], axis=1).max()) / 1e3,
        wing_tip_speed_max_m_s=float(np.linalg.norm(wing[1], axis=1).max()) / 1e3,
        slide_stroke_mm=tuple(float(s) for s in strokes),
        stroke_limit_mm=design.stroke_limit_mm,
        trail_shape=trail_shape(state.psi, state.slides[:, 2]))
    poses = {b: se3.transforms(state.rot[b], state.trans[b]) for b in BODIES}
    arrays = dict(
        crank_deg=np.degrees(state.theta), time_s=state.theta / design.crank_rad_s,
        flap_deg=np.degrees(state.psi), flap_rate_rad_s=state.psi_rate,
        flap_accel_rad_s2=state.psi_accel,
        lever_tip_mm=lever[0], wing_tip_mm=wing[0],
        lever_tip_velocity_m_s=lever[1] / 1e3, wing_tip_velocity_m_s=wing[1] / 1e3,
        lever_tip_accel_m_s2=lever[2] / 1e3, wing_tip_accel_m_s2=wing[2] / 1e3,
        joint_angles_deg=np.degrees(state.joint_angles), slides_mm=state.slides)
    for value in list(arrays.values()) + list(poses.values()):
        value.setflags(write=False)
    return Cycle(design=design, method=method, poses=poses, summary=summary,
                 warnings=warnings, **arrays)
