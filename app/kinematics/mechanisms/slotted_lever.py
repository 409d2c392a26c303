"""The planar slotted lever (the R-C-C-C's planar reading as a mechanism of its own): the crank
pin slides in the slot of a lever pivoted at the wing hinge.

Crank a = `crank_radius_mm` about the origin, lever pivot P at (D, 0), D =
`pivot_distance_mm`; the slot runs at the offset e = `slot_offset_mm` from P. With B - P =
rho (cos beta, sin beta), the lever's angle (along the slot, towards the crank) is

    phi = beta - asin(e / rho).

The lever turns back where the slot is tangent to the pin's circle: sin(phi) = (e -+ a) / D,
so the swing is asin((a - e) / D) + asin((a + e) / D) (2 asin(a / D) for e = 0), and the two
tangent points are not opposite on the circle: the strokes take unequal time. The slot pushes
square to the lever, so the transmission angle is 90 deg - asin(|e| / rho) (90 for e = 0).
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
    crank_angles,
    crank_track,
    num,
    unit,
)

NAME = "slotted-lever"
TOLERANCE = 1e-9


@dataclass(frozen=True)
class SlottedLever(WingDrive):
    """A crank and slotted lever sized like the R-C-C-C's planar reading (17.95 deg)."""

    crank_radius_mm: float = num(1.5, 0.2, 5.0, 0.05, "mm", "linkage")
    """Crank radius a: how far the crank pin sits from the motor axis."""

    pivot_distance_mm: float = num(math.hypot(1.5, 9.5), 1.0, 40.0, 0.01, "mm", "linkage")
    """Pivot distance D: from the motor axis to the lever's pivot (the wing hinge)."""

    slot_offset_mm: float = num(0.0, -5.0, 5.0, 0.05, "mm", "linkage")
    """Slot offset e: how far the slot's line passes from the pivot."""

    def check(self) -> None:
        a, dist, e = self.crank_radius_mm, self.pivot_distance_mm, self.slot_offset_mm
        if abs(dist - a) <= abs(e) * (1.0 + TOLERANCE) + TOLERANCE * dist:
            raise DesignError(
                "not-assemblable", f"At crank angle 0 deg the crank pin is {abs(dist - a):g} mm "
                f"from the lever pivot, no further than the slot's offset ({abs(e):g} mm): the "
                "slot cannot pass through the pin there, and the crank cannot make a full "
                "turn. Move the pivot further out or reduce the offset.", "pivot_distance_mm",
                crank_deg=0.0)
        if dist < a:
            raise DesignError(
                "output-rotates", f"The lever pivot ({dist:g} mm from the motor axis) is inside "
                f"the crank pin's circle ({a:g} mm): the lever turns round with the crank "
                "instead of rocking. Move the pivot beyond the crank radius.",
                "pivot_distance_mm")


def swing(a, dist, e):
    """(t_min, t_max): the lever's extreme turns from pointing along -x, rad."""
    return -np.arcsin((a + e) / dist), np.arcsin((a - e) / dist)


def flap_pp_batch(values: dict[str, np.ndarray]) -> np.ndarray:
    """Peak-to-peak (deg) of many slotted levers; NaN where rejected."""
    a, dist, e = (np.asarray(values[k], float) for k in
                  ("crank_radius_mm", "pivot_distance_mm", "slot_offset_mm"))
    ok = (np.abs(dist - a) > np.abs(e) * (1.0 + TOLERANCE) + TOLERANCE * dist) & (dist > a)
    with np.errstate(invalid="ignore"):
        t_min, t_max = swing(a, dist, e)
    return np.where(ok, np.degrees(t_max - t_min), np.nan)


def solve_slotted_lever(design: SlottedLever, samples: int = 360) -> MechanismCycle:
    theta = crank_angles(samples)
    a, dist, e = design.crank_radius_mm, design.pivot_distance_mm, design.slot_offset_mm
    pin = a * unit(theta)
    rel = pin - np.array([dist, 0.0])
    rho = np.hypot(rel[:, 0], rel[:, 1])
    phi = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]) - np.arcsin(e / rho))
    slide = (rel * unit(phi)).sum(-1)                    # the pin's place along the slot
    dphi = a * np.cos(theta - phi) / slide
    dslide = dphi * e + a * np.sin(phi - theta)
    ddphi = (-a * np.sin(theta - phi) * (1.0 - dphi) - dslide * dphi) / slide
    d_pin = a * unit(theta + 0.5 * math.pi)
    tracks = {
        "crank": crank_track(theta),
        "block": Track(phi, dphi, ddphi, pin, d_pin, -pin),
        "lever": Track.fixed_pivot((dist, 0.0), phi, dphi, ddphi),
    }
    t_min, t_max = (float(t) for t in swing(a, dist, e))
    th_max, th_min = t_max - 0.5 * math.pi, t_min + 0.5 * math.pi
    base = phi[0] - np.angle(np.exp(1j * (phi[0] - math.pi)))   # pi on phi's own turn
    mid = base + 0.5 * (t_min + t_max)
    mu = 90.0 - np.degrees(np.arcsin(np.abs(e) / rho))
    worst = 90.0 - math.degrees(math.asin(abs(e) / (dist - a)))
    return assemble(design, NAME, theta, tracks, "lever", np.array([dist, 0.0, 0.0]),
                    (th_min % (2 * math.pi), th_max % (2 * math.pi), base + t_min,
                     base + t_max), mid + math.pi, mu, worst)
