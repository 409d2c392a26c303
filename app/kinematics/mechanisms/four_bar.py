"""The planar four-bar crank-rocker (DelFly, KUBeetle): the wing on the rocker.

Crank pivot A at the origin, rocker pivot D at (d, 0) with d = `ground_mm`; crank a =
`crank_mm`, coupler b = `coupler_mm`, rocker c = `rocker_mm`. The crank pin B = a (cos theta,
sin theta); C closes the triangle B, C, D: with f = |DB| (f^2 = a^2 + d^2 - 2 a d cos theta),
the rocker's angle is phi4 = angle(D -> B) - branch acos((c^2 + f^2 - b^2) / (2 c f)).
Branch +1 ("upper"): C lies to the left of the line from B to D (above the ground line).

The rocker's extremes are the toggle positions, where crank and coupler are in line: extended
(|AC| = a + b) and folded (|AC| = b - a); the law of cosines in triangle A, C, D gives the
rocker angle and the crank angle at each, hence the swing and the time ratio. The
transmission angle mu is the angle between coupler and rocker, cos mu = (b^2 + c^2 - f^2) /
(2 b c); its worst (furthest from 90 deg) is at crank angle 0 or 180.

Grashof: the crank turns fully and the rocker rocks when the crank is the shortest link and
s + l < p + q (shortest plus longest below the other two); anything else is rejected with the
crank angle where the turn fails.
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
    choice,
    crank_angles,
    crank_track,
    num,
    unit,
)

NAME = "four-bar"
BRANCHES = {1: "upper", -1: "lower"}
TOLERANCE = 1e-9       # relative margin of the Grashof and toggle inequalities


@dataclass(frozen=True)
class FourBar(WingDrive):
    """A planar crank-rocker sized for the paper's wing (about 18 deg peak-to-peak)."""

    ground_mm: float = num(13.8, 1.0, 40.0, 0.05, "mm", "linkage")
    """Ground d: from the crank pivot to the rocker pivot (the wing hinge)."""

    crank_mm: float = num(1.5, 0.2, 5.0, 0.05, "mm", "linkage")
    """Crank a: from the motor axis to the crank pin."""

    coupler_mm: float = num(10.0, 1.0, 40.0, 0.05, "mm", "linkage")
    """Coupler b: from the crank pin to the rocker's pin."""

    rocker_mm: float = num(9.6, 1.0, 40.0, 0.05, "mm", "linkage")
    """Rocker c: from the wing hinge to the coupler's pin; the shorter, the wider the swing."""

    branch: int = choice(1, (1, -1), "linkage")
    """Assembly mode: +1 upper (the coupler's pin above the ground line), -1 lower."""

    def check(self) -> None:
        check_four_bar(self.ground_mm, self.crank_mm, self.coupler_mm, self.rocker_mm,
                       self.branch)

    @property
    def branch_name(self) -> str:
        return BRANCHES[self.branch]


def check_four_bar(d: float, a: float, b: float, c: float, branch: int) -> None:
    """Raise the `DesignError` of a four-bar that is not a turning crank-rocker."""
    if branch not in BRANCHES:
        raise DesignError("invalid-parameter", f"The branch must be 1 or -1, not {branch!r}.",
                          "branch")
    links = {"ground": d, "crank": a, "coupler": b, "rocker": c}
    s, l = min(links.values()), max(links.values())
    grashof = (f"(Grashof: shortest + longest = {s + l:.2f} mm, the other two "
               f"{d + a + b + c - s - l:.2f} mm)")
    total = d + a + b + c
    if abs(2.0 * (s + l) - total) <= TOLERANCE * total:
        raise _change_point(grashof)
    if d + a > (b + c) * (1.0 + TOLERANCE):
        ratio = (a * a + d * d - (b + c) ** 2) / (2.0 * a * d)
        at = math.degrees(math.acos(ratio)) if ratio < 1.0 else None
        where = f"at crank angle {at:.1f} deg" if at is not None else "at every crank angle"
        raise DesignError(
            "not-assemblable", f"The crank cannot make a full turn: {where} the coupler and "
            f"rocker ({b:g} + {c:g} mm), stretched straight, cannot reach the crank pin, which "
            f"gets {d + a:g} mm from the rocker pivot {grashof}. Lengthen the coupler or the "
            "rocker, or shorten the ground.", "coupler_mm", crank_deg=at)
    near = abs(d - a)
    if near < abs(b - c) * (1.0 + TOLERANCE):
        ok = (a * a + d * d - (b - c) ** 2) / (2.0 * a * d)
        span = f" (it only moves between {math.degrees(math.acos(ok)):.1f} and " \
            f"{360 - math.degrees(math.acos(ok)):.1f} deg)" if -1.0 < ok < 1.0 else ""
        raise DesignError(
            "not-assemblable", f"The crank cannot make a full turn: at crank angle 0 deg the "
            f"crank pin comes within {near:g} mm of the rocker pivot, nearer than the coupler "
            f"and rocker folded together ({abs(b - c):g} mm) can reach{span} {grashof}.",
            "rocker_mm", crank_deg=0.0)
    if d + a > (b + c) * (1.0 - 1e-6) or near < abs(b - c) * (1.0 + 1e-6):
        raise _change_point(grashof)
    if a > s:
        raise DesignError(
            "output-rotates", f"The ground ({d:g} mm) is the shortest link, not the crank: "
            f"this four-bar is a double crank, its rocker turns fully instead of rocking "
            f"{grashof}. Make the crank the shortest link.", "crank_mm")


def _change_point(grashof: str) -> DesignError:
    return DesignError(
        "jams", f"Shortest + longest equals the other two {grashof}, or nearly: once per turn "
        "the links fall into one line (a change point), the branches meet and the linkage can "
        "lock or flip.", "rocker_mm")


def rocker_angle(d, a, b, c, branch, theta):
    """Rocker angle phi4 and coupler angle phi3 (rad), broadcast over arrays."""
    bx, by = a * np.cos(theta), a * np.sin(theta)
    f2 = (bx - d) ** 2 + by**2
    gamma = np.arccos(np.clip((c * c + f2 - b * b) / (2.0 * c * np.sqrt(f2)), -1.0, 1.0))
    phi4 = np.arctan2(by, bx - d) - branch * gamma
    cx, cy = d + c * np.cos(phi4), c * np.sin(phi4)
    phi3 = np.arctan2(cy - by, cx - bx)
    return phi4, phi3


def toggles(d, a, b, c, branch):
    """The toggle positions by the law of cosines: (theta_ext, phi4_ext, theta_fold,
    phi4_fold) (rad), broadcast over arrays of the four lengths.

    Extended: |AC| = a + b, B between A and C; folded: |AC| = b - a, A between B and C. Of
    the two places for C (either side of the ground line) the one on the design's branch is
    taken: C to the left of B -> D for branch +1."""
    out = []
    for reach, sign in ((a + b, 1.0), (b - a, -1.0)):
        alpha = np.arccos((reach**2 + d * d - c * c) / (2.0 * reach * d))
        up = np.cos(alpha), np.sin(alpha)          # direction A -> C with C above
        bx, by = sign * a * up[0], sign * a * up[1]
        cx, cy = reach * up[0], reach * up[1]
        left = (d - bx) * (cy - by) - (0.0 - by) * (cx - bx) > 0
        side = np.where(left == (np.asarray(branch) > 0), 1.0, -1.0)
        crank = np.arctan2(side * by, bx)
        out += [np.mod(crank, 2 * math.pi), np.arctan2(side * cy, cx - d)]
    return tuple(out)


def swing_extremes(d, a, b, c, branch):
    """(theta_min, theta_max, phi_min, phi_max) of the rocker, from the toggle positions,
    its angles on the same turn as its angle at crank angle 0."""
    te, pe, tf, pf = toggles(d, a, b, c, branch)
    ref, _ = rocker_angle(d, a, b, c, branch, 0.0)
    pe, pf = (ref + np.angle(np.exp(1j * (p - ref))) for p in (pe, pf))
    ext_is_max = pe > pf
    return (np.where(ext_is_max, tf, te), np.where(ext_is_max, te, tf),
            np.minimum(pe, pf), np.maximum(pe, pf))


def flap_pp_batch(values: dict[str, np.ndarray], branch: int = 1) -> np.ndarray:
    """Peak-to-peak swing (deg) of many four-bars (arrays of the four lengths); NaN where the
    four-bar is not a turning crank-rocker."""
    d, a, b, c = (np.asarray(values[k], float) for k in
                  ("ground_mm", "crank_mm", "coupler_mm", "rocker_mm"))
    lo = np.minimum(np.minimum(d, b), c)
    ok = (d + a < b + c) & (np.abs(d - a) > np.abs(b - c)) & (a < lo)
    with np.errstate(invalid="ignore"):
        *_, p_min, p_max = swing_extremes(d, a, b, c, branch)
    return np.where(ok, np.degrees(p_max - p_min), np.nan)


def solve_four_bar(design: FourBar, samples: int = 360) -> MechanismCycle:
    """One crank turn of the crank-rocker (closed form, rates by differentiating the loop
    B + b e(phi3) = D + c e(phi4))."""
    theta = crank_angles(samples)
    d, a, b, c, br = (design.ground_mm, design.crank_mm, design.coupler_mm, design.rocker_mm,
                      design.branch)
    phi4, phi3 = rocker_angle(d, a, b, c, br, theta)
    phi4 = np.unwrap(phi4)
    e3, e4 = unit(phi3), unit(phi4)
    pin = a * unit(theta)
    d_pin, dd_pin = a * unit(theta + 0.5 * math.pi), -pin
    sin34 = np.sin(phi3 - phi4)

    def rates(rhs):          # B-terms + b x3 n3 - c x4 n4 = 0, solved for (x3, x4)
        x4 = (rhs * e3).sum(-1) / (c * sin34)
        x3 = (rhs * e4).sum(-1) / (b * sin34)
        return x3, x4

    w3, w4 = rates(d_pin)
    g = dd_pin - b * (w3**2)[:, None] * e3 + c * (w4**2)[:, None] * e4
    a3, a4 = rates(g)
    ground = np.array([d, 0.0])
    tracks = {
        "crank": crank_track(theta),
        "coupler": Track(phi3, w3, a3, pin, d_pin, dd_pin),
        "rocker": Track.fixed_pivot(ground, phi4, w4, a4),
    }
    mu = np.degrees(np.arccos(np.abs(np.cos(phi4 - phi3))))
    th_min, th_max, p_min, p_max = (float(x) for x in swing_extremes(d, a, b, c, br))
    worst = [np.arccos(abs((b * b + c * c - f * f) / (2 * b * c))) for f in (d - a, d + a)]
    return assemble(design, NAME, theta, tracks, "rocker", np.array([d, 0.0, 0.0]),
                    (th_min, th_max, p_min, p_max), 0.0, mu,
                    math.degrees(min(worst)), design.branch_name)
