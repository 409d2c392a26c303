"""What every planar mechanism shares: its wing and drive fields, field checks, body tracks
and the `MechanismCycle` it solves to.

Frames of docs/model.md 2: z is the crank axis, the crank turns right-handed about +z in the
plane z = 0, its centre at the origin. Every planar mechanism's wing hinge is parallel to z, so
the flap angle is the output body's turn about +z, measured from the middle of its swing
(mid-stroke = 0). A body is tracked by its absolute angle and one of its points, with their
first and second derivatives with respect to the crank angle (the crank turns at the
constant rate Omega, so d/dt = Omega d/dtheta): every other point's motion follows exactly.
Lengths in mm and angles in degrees at the public edge; radians inside.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..design import Design, Range
from ..design import _fields as _design_fields
from ..errors import DesignError

#: The wing's leading edge height above the crank plane (mm); the chord hangs below it.
WING_Z_MM = 6.0


def num(default: float, lo: float, hi: float, step: float, unit: str, group: str) -> Any:
    """A numeric field with its slider range (as `Design`'s)."""
    return field(default=default, metadata={"range": Range(lo, hi, step, unit, group)})


def choice(default: Any, choices: tuple, group: str) -> Any:
    """A field that takes one of a few values."""
    return field(default=default, metadata={"choices": choices, "group": group})


def same_as_design(name: str) -> Any:
    """A field with the default and range of `Design`'s field of that name (same wing, drive
    and materials for every mechanism)."""
    f = _design_fields()[name]
    return field(default=f.default, metadata=dict(f.metadata))


@dataclass(frozen=True)
class WingDrive:
    """The wing, drive and materials every mechanism shares with the R-C-C-C `Design`."""

    wing_span_mm: float = same_as_design("wing_span_mm")
    """Wing span: the wing tip is this far from the hinge (paper Table 2: 36 mm)."""

    wing_chord_mm: float = same_as_design("wing_chord_mm")
    """Wing chord, across the span (paper Table 2: 20 mm)."""

    crank_hz: float = same_as_design("crank_hz")
    """Crank speed in turns per second, which is the wing-beat frequency (paper: 38 Hz)."""

    part_density_g_cm3: float = same_as_design("part_density_g_cm3")
    """Density of the solid parts (1.24: printed PLA)."""

    wing_areal_density_g_m2: float = same_as_design("wing_areal_density_g_m2")
    """Mass per area of the wing membrane with its spar."""

    vehicle_mass_g: float = same_as_design("vehicle_mass_g")
    """All-up mass that the lift of the two wings must carry (paper Table 2: 1.6 g)."""

    wing_pitch_deg: float = same_as_design("wing_pitch_deg")
    """Pitch of the wing about its leading edge at mid-stroke (angle of attack 90 minus it)."""

    def __post_init__(self) -> None:
        check_fields(self)
        self.check()

    def check(self) -> None:
        """Raise the `DesignError` of a design that cannot move (each mechanism's own)."""

    def replace(self, **changes: Any) -> Any:
        """A copy with some parameters changed (validated like any design)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def crank_rad_s(self) -> float:
        return 2.0 * math.pi * self.crank_hz

    @classmethod
    def lengths(cls) -> tuple[str, ...]:
        """The mechanism's own lengths (mm) that manufacturing error touches."""
        return tuple(f.name for f in dataclasses.fields(cls)
                     if f.name not in _WING_NAMES and f.name.endswith("_mm"))


_WING_NAMES = frozenset(f.name for f in dataclasses.fields(WingDrive))


def field_range(cls: type, name: str) -> Range | None:
    """The slider range of a numeric field of a design type, None for a choice."""
    return _fields_of(cls)[name].metadata.get("range")


def field_choices(cls: type, name: str) -> tuple | None:
    return _fields_of(cls)[name].metadata.get("choices")


@functools.cache
def _fields_of(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """Each field's docstring as one line, from the class and its bases."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object or not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(inspect.getsource(klass)).body[0].body  # type: ignore[attr-defined]
        for node, nxt in zip(body, body[1:]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def check_fields(design: Any) -> None:
    """Raise `invalid-parameter` for a field outside its choices or range, or not finite."""
    from ..design import parameter_words

    for f in dataclasses.fields(design):
        value, words = getattr(design, f.name), parameter_words(f.name)
        if "choices" in f.metadata:
            if value not in f.metadata["choices"]:
                options = ", ".join(str(c) for c in f.metadata["choices"])
                raise DesignError("invalid-parameter", f"The {words} must be one of {options}, "
                                  f"not {value!r}.", f.name)
            continue
        rng: Range = f.metadata["range"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise DesignError("invalid-parameter", f"The {words} must be a finite number, not "
                              f"{value!r}.", f.name)
        if not rng.min <= value <= rng.max:
            raise DesignError("invalid-parameter", f"The {words} {value:g} {rng.unit} is outside "
                              f"the range this lab covers ({rng.min:g} to {rng.max:g} "
                              f"{rng.unit}).", f.name)


@dataclass(frozen=True)
class Track:
    """A rigid body in the plane over the turn: its angle and one of its points, with their
    first and second derivatives with respect to the crank angle (per rad, per rad^2).

    angle, d_angle, dd_angle: (N,) rad; point, d_point, dd_point: (N, 2) mm.
    """

    angle: np.ndarray
    d_angle: np.ndarray
    dd_angle: np.ndarray
    point: np.ndarray
    d_point: np.ndarray
    dd_point: np.ndarray

    @classmethod
    def fixed_pivot(cls, pivot, angle, d_angle, dd_angle) -> Track:
        """A body turning about a fixed point."""
        n = len(angle)
        p = np.broadcast_to(np.asarray(pivot, float), (n, 2))
        return cls(angle, d_angle, dd_angle, p, np.zeros((n, 2)), np.zeros((n, 2)))

    @classmethod
    def sliding(cls, point, d_point, dd_point) -> Track:
        """A body that translates without turning."""
        zero = np.zeros(len(point))
        return cls(zero, zero, zero, point, d_point, dd_point)

    def carry(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where the body's point x0 (2,) (at sample 0) is, and its first and second
        derivatives with respect to the crank angle, each (N, 2)."""
        turn = self.angle - self.angle[0]
        c, s = np.cos(turn), np.sin(turn)
        r0 = np.asarray(x0, float) - self.point[0]
        r = np.stack([c * r0[0] - s * r0[1], s * r0[0] + c * r0[1]], axis=-1)
        perp = np.stack([-r[:, 1], r[:, 0]], axis=-1)
        w, dw = self.d_angle[:, None], self.dd_angle[:, None]
        return (self.point + r, self.d_point + w * perp,
                self.dd_point + dw * perp - w * w * r)

    def poses(self) -> np.ndarray:
        """(N, 4, 4) world-from-body transforms relative to sample 0, translations in mm."""
        turn = self.angle - self.angle[0]
        c, s = np.cos(turn), np.sin(turn)
        n = len(turn)
        out = np.zeros((n, 4, 4))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
        out[:, 2, 2] = out[:, 3, 3] = 1.0
        p0 = self.point[0]
        out[:, 0, 3] = self.point[:, 0] - (c * p0[0] - s * p0[1])
        out[:, 1, 3] = self.point[:, 1] - (s * p0[0] + c * p0[1])
        return out


def unit(angle: np.ndarray) -> np.ndarray:
    """(cos, sin) of angles (...,) -> (..., 2)."""
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z component of a x b for (..., 2) vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def crank_track(theta: np.ndarray) -> Track:
    one = np.ones_like(theta)
    return Track.fixed_pivot((0.0, 0.0), theta, one, np.zeros_like(theta))


def atan_lever(y, dy, ddy, arm: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """psi = atan(y / arm) and its derivatives, from y and its derivatives (a pin at height y
    in the slot of a lever pivoted `arm` away from the pin's line)."""
    u, du, ddu = y / arm, dy / arm, ddy / arm
    q = 1.0 + u * u
    return np.arctan(u), du / q, (ddu * q - 2.0 * u * du * du) / (q * q)


@dataclass(frozen=True)
class MechanismSummary:
    """Per-turn figures of a planar mechanism (angles in deg)."""

    flap_min_deg: float
    flap_max_deg: float
    flap_pp_deg: float
    upstroke_fraction: float
    downstroke_fraction: float
    wing_tip_speed_max_m_s: float
    min_transmission_deg: float | None
    branch: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class MechanismCycle:
    """One crank turn of a planar mechanism, sampled at crank_deg = 360 k / N (read-only).

    Attributes:
        design, mechanism: the design and its registry name.
        crank_deg, time_s: (N,).
        flap_deg, flap_rate_rad_s, flap_accel_rad_s2: (N,) the wing's angle about its hinge
            (+z) from mid-stroke, its rate and acceleration at `crank_hz`.
        wing_tip_mm, wing_tip_velocity_m_s, wing_tip_accel_m_s2: (N, 3).
        transmission_deg: (N,) transmission angle at the joint that drives the output (90 is
            ideal), None where the mechanism has none.
        tracks: body -> `Track` (per crank angle); poses: body -> (N, 4, 4) relative to
            sample 0; output: the body carrying the wing; hinge_mm: (3,) its pivot.
        summary: per-turn figures.
    """

    design: Any
    mechanism: str
    crank_deg: np.ndarray
    time_s: np.ndarray
    flap_deg: np.ndarray
    flap_rate_rad_s: np.ndarray
    flap_accel_rad_s2: np.ndarray
    wing_tip_mm: np.ndarray
    wing_tip_velocity_m_s: np.ndarray
    wing_tip_accel_m_s2: np.ndarray
    transmission_deg: np.ndarray | None
    tracks: dict[str, Track]
    poses: dict[str, np.ndarray]
    output: str
    hinge_mm: np.ndarray
    wing_dir0: np.ndarray
    summary: MechanismSummary
    warnings: tuple = ()

    @property
    def samples(self) -> int:
        return len(self.crank_deg)

    @property
    def flap_pp_deg(self) -> float:
        return self.summary.flap_pp_deg

    @property
    def upstroke_fraction(self) -> float:
        return self.summary.upstroke_fraction

    @property
    def min_transmission_deg(self) -> float | None:
        return self.summary.min_transmission_deg


def upstroke_share(theta_min: float, theta_max: float) -> float:
    """Share of the turn during which the flap angle rises: from its minimum to its maximum."""
    return ((theta_max - theta_min) % (2.0 * math.pi)) / (2.0 * math.pi)


def assemble(design: Any, name: str, theta: np.ndarray, tracks: dict[str, Track], output: str,
             hinge: np.ndarray, extremes: tuple[float, float, float, float],
             wing_dir_mid: float, transmission: np.ndarray | None,
             min_transmission: float | None, branch: str | None = None) -> MechanismCycle:
    """The `MechanismCycle` from the bodies' tracks and the closed-form extremes.

    Args:
        extremes: (theta_min, theta_max, phi_min, phi_max) of the output's absolute angle.
        wing_dir_mid: the wing's direction in the plane at mid-stroke (rad).
    """
    th_min, th_max, ph_min, ph_max = extremes
    out = tracks[output]
    mid = 0.5 * (ph_min + ph_max)
    omega = design.crank_rad_s
    psi = out.angle - mid
    rate, accel = omega * out.d_angle, omega**2 * out.dd_angle
    span = design.wing_span_mm
    along = unit(wing_dir_mid + psi)
    tip = np.concatenate([hinge[:2] + span * along, np.full((len(psi), 1), WING_Z_MM)], axis=1)
    perp = np.stack([-along[:, 1], along[:, 0], np.zeros(len(psi))], axis=1)
    radial = np.concatenate([along, np.zeros((len(psi), 1))], axis=1)
    tip_v = 1e-3 * span * rate[:, None] * perp
    tip_a = 1e-3 * span * (accel[:, None] * perp - (rate**2)[:, None] * radial)
    speed_max = 1e-3 * span * omega * float(np.max(np.abs(out.d_angle)))
    up = upstroke_share(th_min, th_max)
    summary = MechanismSummary(
        flap_min_deg=math.degrees(ph_min - mid), flap_max_deg=math.degrees(ph_max - mid),
        flap_pp_deg=math.degrees(ph_max - ph_min), upstroke_fraction=up,
        downstroke_fraction=1.0 - up, wing_tip_speed_max_m_s=speed_max,
        min_transmission_deg=min_transmission, branch=branch)
    arrays = dict(crank_deg=np.degrees(theta), time_s=theta / omega, flap_deg=np.degrees(psi),
                  flap_rate_rad_s=rate, flap_accel_rad_s2=accel, wing_tip_mm=tip,
                  wing_tip_velocity_m_s=tip_v, wing_tip_accel_m_s2=tip_a)
    poses = {b: t.poses() for b, t in tracks.items()}
    for value in [*arrays.values(), *poses.values()]:
        value.setflags(write=False)
    return MechanismCycle(
        design=design, mechanism=name, transmission_deg=transmission, tracks=tracks,
        poses=poses, output=output, hinge_mm=np.asarray(hinge, float),
        wing_dir0=np.array([math.cos(wing_dir_mid + psi[0]), math.sin(wing_dir_mid + psi[0]),
                            0.0]),
        summary=summary, **arrays)


def crank_angles(samples: int) -> np.ndarray:
    from ..solver import MAX_SAMPLES, MIN_SAMPLES

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise DesignError("invalid-parameter", f"samples must be a whole number from "
                          f"{MIN_SAMPLES} to {MAX_SAMPLES}, not {samples!r}.", "samples")
    return 2.0 * math.pi * np.arange(samples) / samples


__all__ = ["Design", "WingDrive", "Track", "MechanismCycle", "MechanismSummary", "num"]
