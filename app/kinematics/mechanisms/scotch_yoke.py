"""The Scotch yoke: the crank pin runs in the yoke's slot, the yoke slides along y and its pin
runs in the slot of a lever pivoted `lever_arm_mm` from the yoke's line of travel.

Crank r = `crank_radius_mm` about the origin; the yoke's slot is along x, so the yoke (and its
pin on the y axis) is at height y = r sin(theta). The lever is pivoted at (-L, 0), L =
`lever_arm_mm`, and its slot points at the yoke's pin, so the flap angle obeys

    psi = atan(r sin(theta) / L).

psi is odd about theta = 0 and even about theta = 90 deg, so its extremes are at 90 and 270
deg exactly: each stroke takes exactly half the turn (upstroke fraction 0.5), and the
peak-to-peak is 2 atan(r / L). This is the R-C-C-C's law tan(psi) = tan(delta) sin(theta)
with tan(delta) = L1 / L7: the spatial loop moves its wing like a Scotch yoke with r = L1
and L = L7. Both slots push square to what they drive (transmission angle 90 deg throughout);
the yoke's guide carries the side load.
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

NAME = "scotch-yoke"


@dataclass(frozen=True)
class ScotchYoke(WingDrive):
    """A Scotch yoke and slotted lever sized for the prototype's 17.95 deg."""

    crank_radius_mm: float = num(1.5, 0.2, 5.0, 0.05, "mm", "linkage")
    """Crank radius r: the yoke travels r either side of the crank centre."""

    lever_arm_mm: float = num(9.5, 1.0, 40.0, 0.01, "mm", "linkage")
    """Lever arm L: from the lever's pivot (the wing hinge) to the yoke's line of travel."""

    def check(self) -> None:
        r, arm = self.crank_radius_mm, self.lever_arm_mm
        if arm <= r:
            raise DesignError(
                "not-assemblable", f"The lever pivot ({arm:g} mm from the yoke's line) sits "
                f"inside the {2 * r:g} mm the yoke's slot must span to hold the crank pin: the "
                "yoke would strike the pivot. Make the lever arm longer than the crank radius.",
                "lever_arm_mm")


def flap_pp_batch(values: dict[str, np.ndarray]) -> np.ndarray:
    """Peak-to-peak (deg) of many yokes: 2 atan(r / L); NaN where rejected."""
    r, arm = (np.asarray(values[k], float) for k in ("crank_radius_mm", "lever_arm_mm"))
    return np.where(arm > r, np.degrees(2.0 * np.arctan(r / arm)), np.nan)


def solve_scotch_yoke(design: ScotchYoke, samples: int = 360) -> MechanismCycle:
    theta = crank_angles(samples)
    r, arm = design.crank_radius_mm, design.lever_arm_mm
    y, dy, ddy = r * np.sin(theta), r * np.cos(theta), -r * np.sin(theta)
    zero = np.zeros_like(theta)
    yoke = np.stack([zero, y], axis=-1)
    psi, dpsi, ddpsi = atan_lever(y, dy, ddy, arm)
    tracks = {
        "crank": crank_track(theta),
        "yoke": Track.sliding(yoke, np.stack([zero, dy], -1), np.stack([zero, ddy], -1)),
        "lever": Track.fixed_pivot((-arm, 0.0), psi, dpsi, ddpsi),
    }
    peak = math.atan(r / arm)
    return assemble(design, NAME, theta, tracks, "lever", np.array([-arm, 0.0, 0.0]),
                    (-0.5 * math.pi, 0.5 * math.pi, -peak, peak), math.pi,
                    np.full(samples, 90.0), 90.0)
