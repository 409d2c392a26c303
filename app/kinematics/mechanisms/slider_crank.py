"""The slider-crank: crank, connecting rod and an offset slider whose pin rocks the wing lever.

Crank a = `crank_radius_mm` about the origin, rod l = `rod_length_mm` from the crank pin B to
the slider S, which runs along the line y = e (e = `offset_mm`):

    s = a cos(theta) + sqrt(l^2 - (e - a sin(theta))^2).

The slider's pin runs in the slot of a lever pivoted `lever_arm_mm` (L) from the slider's
line, above the middle of its travel, so the flap angle is psi = atan((s - s_mid) / L). The
dead centres (crank and rod in line) bound the travel: s_max = sqrt((l + a)^2 - e^2) at
theta = asin(e / (l + a)), s_min = sqrt((l - a)^2 - e^2) at theta = 180 deg + asin(e / (l - a)),
so an offset makes the strokes take unequal time (a quick return). The transmission angle is
90 deg minus the rod's angle to the slide, at worst 90 - asin((a + |e|) / l).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError
from .common import (
    MechanismCycle,
    Track,
    WingDrive,
    assemble,
    atan_lever,
    crank_angles,
    crank_track,
    num,
)

NAME = "slider-crank"
TOLERANCE = 1e-9


@dataclass(frozen=True)
class SliderCrank(WingDrive):
    """An offset slider-crank and slotted lever sized for about 18 deg."""

    crank_radius_mm: float = num(1.5, 0.2, 5.0, 0.05, "mm", "linkage")
    """Crank radius a: the slider travels about 2 a."""

    rod_length_mm: float = num(8.0, 1.0, 40.0, 0.05, "mm", "linkage")
    """Connecting rod l: from the crank pin to the slider's pin."""

    offset_mm: float = num(0.5, -5.0, 5.0, 0.05, "mm", "linkage")
    """Offset e of the slider's line from the crank centre: unequal strokes when not 0."""

    lever_arm_mm: float = num(9.5, 1.0, 40.0, 0.01, "mm", "linkage")
    """Lever arm L: from the lever's pivot (the wing hinge) to the slider's line."""

    def check(self) -> None:
        a, l, e = self.crank_radius_mm, self.rod_length_mm, self.offset_mm
        if l > (a + abs(e)) * (1.0 + TOLERANCE):
            return
        reach = "cannot reach" if l < (a + abs(e)) * (1.0 - TOLERANCE) else "only just reaches"
        # First crank angle where the pin is l away from the slider's line (|e - a sin| = l):
        # below it near 90 deg (e - a < -l), above it near 270 deg (e + a > l).
        below = [math.degrees(math.asin((e + l) / a))] if -a <= e + l <= a else []
        above = [180.0 - math.degrees(math.asin((e - l) / a))] if -a <= e - l <= a else []
        at = min(below + above) % 360.0 if below + above else None
        where = f"at crank angle {at:.1f} deg" if at is not None else "at any crank angle"
        reason = "not-assemblable" if reach == "cannot reach" else "jams"
        raise DesignError(
            reason, f"The rod ({l:g} mm) {reach} the slider's line from the crank pin {where}, "
            f"where the pin is {a + abs(e):g} mm from that line (crank "
            "radius plus offset): the crank cannot make a full turn. Lengthen the rod or "
            "reduce the offset.", "rod_length_mm", crank_deg=at)


def travel(a, l, e):
    """(theta_at_max, s_max, theta_at_min, s_min) of the slider, from the dead centres."""
    return (np.arcsin(e / (l + a)), np.sqrt((l + a) ** 2 - e * e),
            math.pi + np.arcsin(e / (l - a)), np.sqrt((l - a) ** 2 - e * e))


def flap_pp_batch(values: dict[str, np.ndarray]) -> np.ndarray:
    """Peak-to-peak (deg) of many slider-cranks; NaN where rejected."""
    a, l, e, arm = (np.asarray(values[k], float) for k in
                    ("crank_radius_mm", "rod_length_mm", "offset_mm", "lever_arm_mm"))
    ok = l > (a + np.abs(e)) * (1.0 + TOLERANCE)
    with np.errstate(invalid="ignore"):
        _, s_max, _, s_min = travel(a, l, e)
        pp = np.degrees(2.0 * np.arctan(0.5 * (s_max - s_min) / arm))
    return np.where(ok, pp, np.nan)


def solve_slider_crank(design: SliderCrank, samples: int = 360) -> MechanismCycle:
    theta = crank_angles(samples)
    a, l, e, arm = (design.crank_radius_mm, design.rod_length_mm, design.offset_mm,
                    design.lever_arm_mm)
    c, s = np.cos(theta), np.sin(theta)
    h, dh, ddh = e - a * s, -a * c, a * s          # height of S above B, and derivatives
    w = np.sqrt(l * l - h * h)                     # run of the rod along the slide
    dw = -h * dh / w
    ddw = -(dh * dh + h * ddh + dw * dw) / w
    x, dx, ddx = a * c + w, -a * s + dw, -a * c + ddw
    th_max, s_max, th_min, s_min = travel(a, l, e)
    mid = 0.5 * (s_max + s_min)
    psi, dpsi, ddpsi = atan_lever(x - mid, dx, ddx, arm)
    rod = np.arcsin(h / l)
    drod = dh / w
    ddrod = (ddh * w - dh * dw) / (w * w)
    zero = np.zeros_like(theta)
    pin = a * np.stack([c, s], -1)
    tracks = {
        "crank": crank_track(theta),
        "rod": Track(rod, drod, ddrod, pin, a * np.stack([-s, c], -1), -pin),
        "slider": Track.sliding(np.stack([x, zero + e], -1), np.stack([dx, zero], -1),
                                np.stack([ddx, zero], -1)),
        "lever": Track.fixed_pivot((mid, e + arm), psi - 0.5 * math.pi, dpsi, ddpsi),
    }
    peak = math.atan(0.5 * (s_max - s_min) / arm)
    worst = 90.0 - math.degrees(math.asin((a + abs(e)) / l))
    return assemble(design, NAME, theta, tracks, "lever", np.array([mid, e + arm, 0.0]),
                    (float(th_min), float(th_max), -peak - 0.5 * math.pi,
                     peak - 0.5 * math.pi), 0.5 * math.pi,
                    90.0 - np.degrees(np.abs(rod)), worst)
