"""The reference assembly (crank angle 0): where each joint axis is, built from the parameters.

Ground frame: z = crank axis, origin at the crank centre, crank pin at (L1, 0, 0).
Everything here is in mm and unit vectors; angles are radians. `build_geometry` works on a
`Batch` of M designs (fields (M, 3)); `reference_geometry` is the single-design view (fields
(3,)) with its axes, raising the design's rejection if it has one.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from .design import Batch, Design, batch_of
from .reasons import Codes, reject
from .se3 import cross, dot, solve_rows, unit

EZ = np.array([0.0, 0.0, 1.0])
DESIGNS_KEPT = 16           # designs whose geometry `design_geometry` keeps

#: Bodies each joint connects, in loop order.
JOINT_BODIES = {
    "crank": ("ground", "crank"),
    "c1": ("crank", "rod"),
    "c2": ("rod", "frame"),
    "c3": ("frame", "ground"),
}


@dataclass(frozen=True)
class JointAxis:
    """An axis line at the reference: `point` (3,) in mm, unit `direction` (3,), ground frame."""

    point: np.ndarray
    direction: np.ndarray
    bodies: tuple[str, str]

    def as_dict(self) -> dict:
        return {"point_mm": self.point.tolist(), "direction": self.direction.tolist(),
                "bodies": list(self.bodies)}


@dataclass(frozen=True)
class ReferenceGeometry:
    """Axis lines and tip points at the reference: each vector (3,) for one design, (M, 3) for
    a batch; `cos_twist_12` a float or (M,)."""

    reading: str
    pin: np.ndarray          # crank pin, on c1 (mm)
    u1: np.ndarray           # c1 direction
    q2: np.ndarray           # a point of c2 (mm)
    u2: np.ndarray           # c2 direction
    p3: np.ndarray           # point of c3 where the lever is mounted (mm)
    u3: np.ndarray           # c3 direction
    lever_dir: np.ndarray    # direction of the lever and the wing span from c3
    lever_tip: np.ndarray    # mm
    wing_tip: np.ndarray     # mm
    cos_twist_12: np.ndarray  # cosine of the c1-c2 angle, kept by the rod

    def at(self, i: int) -> ReferenceGeometry:
        """Design i of a batch."""
        return ReferenceGeometry(**{f.name: getattr(self, f.name) if f.name == "reading"
                                    else getattr(self, f.name)[i] for f in fields(self)})

    @cached_property
    def axes(self) -> dict[str, JointAxis]:
        """The four joint axes of a single design."""
        lines = {"crank": (np.zeros(3), EZ), "c1": (self.pin, self.u1),
                 "c2": (self.q2, self.u2), "c3": (self.p3, self.u3)}
        out = {}
        for name, (point, direction) in lines.items():
            point, direction = np.array(point, dtype=float), np.array(direction, dtype=float)
            point.setflags(write=False)
            direction.setflags(write=False)
            out[name] = JointAxis(point, direction, JOINT_BODIES[name])
        return out


def reference_geometry(design: Design) -> ReferenceGeometry:
    """Place the four axes of one design (docs/model.md section 5).

    Raises:
        DesignError: c2 cannot be placed at the given angles and distances (not-assemblable),
            or the axes are degenerate at the reference (jams).
    """
    geom, code = design_geometry(design)
    if code:
        raise reject(code, design)
    return geom.at(0)


@functools.lru_cache(maxsize=DESIGNS_KEPT)
def design_geometry(design: Design) -> tuple[ReferenceGeometry, int]:
    """The geometry of one design as a batch of one (fields (1, 3), read-only) and its
    rejection code (0 where the reference exists), kept for the last few designs: one change
    of the design asks for it several times (the solve, the parts, the joint axes)."""
    geom, codes = build_geometry(batch_of(design))
    for f in fields(geom):
        value = getattr(geom, f.name)
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return geom, int(codes[0])


def joint_axes(design: Design) -> dict[str, JointAxis]:
    """The crank, c1, c2 and c3 axis lines of a design at the reference (crank angle 0).

    Raises:
        DesignError: the design has no reference assembly (see `reference_geometry`).
    """
    return reference_geometry(design).axes


def build_geometry(batch: Batch) -> tuple[ReferenceGeometry, np.ndarray]:
    """Place the axes of every design of a batch.

    Returns:
        the geometry (fields (M, 3)) and rejection codes (M,) (0 where the reference exists;
        the geometry of a rejected design is filled with harmless finite values).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        if batch.reading == "planar":
            geom, codes = _planar(batch)
        else:
            geom, codes = _spatial(batch)
    return _finite(geom, codes), codes


def _spatial(b: Batch) -> tuple[ReferenceGeometry, np.ndarray]:
    codes = Codes(b.size)
    delta = b.tilt_rad
    chi, gamma = np.radians(b.c1_skew_deg), np.radians(b.hinge_angle_deg)
    zero = np.zeros(b.size)
    pin = np.stack([b.crank_radius_mm, zero, zero], axis=-1)
    u1 = np.stack([-np.sin(delta) * np.cos(chi), -np.sin(delta) * np.sin(chi), np.cos(delta)],
                  axis=-1)
    u3 = np.stack([np.sin(gamma), zero, np.cos(gamma)], axis=-1)
    height = b.rod_length_mm * np.cos(delta) + b.c2_offset_mm + b.frame_width_mm
    p3 = np.stack([zero, b.hinge_offset_mm, height], axis=-1)
    c12, c23 = np.cos(np.radians(b.twist_c1_c2_deg)), np.cos(np.radians(b.twist_c2_c3_deg))
    u2 = _cone_intersection(u1, u3, c12, c23, b.branch, codes)
    n12, n23 = unit(cross(u1, u2)), unit(cross(u2, u3))
    # c2 lies at frame_width from c3 towards the crank plane, rod_offset from c1.
    side = np.where(n23[:, 2] > 1e-12, -1.0, 1.0)
    rhs = np.stack([dot(n12, pin) + b.rod_offset_mm, dot(n23, p3) + side * b.frame_width_mm,
                    dot(u2, p3)], axis=-1)
    q2, det = solve_rows(n12, n23, u2, rhs)
    codes.add(~(np.abs(det) >= 1e-9), "jams-coplanar")
    sideways = cross(EZ, u3)
    lever_dir = np.where(dot(sideways, sideways)[:, None] > 1e-18, unit(sideways),
                         np.array([0.0, 1.0, 0.0]))
    return _assemble(b, pin, u1, q2, u2, p3, u3, lever_dir, c12), codes.codes


def _planar(b: Batch) -> tuple[ReferenceGeometry, np.ndarray]:
    codes = Codes(b.size)
    zero = np.zeros(b.size)
    pin = np.stack([b.crank_radius_mm, zero, zero], axis=-1)
    hinge = np.stack([b.rod_length_mm, zero, zero], axis=-1)
    eps = b.frame_width_mm + b.rod_offset_mm
    dist = b.rod_length_mm - b.crank_radius_mm
    codes.add(~(dist > eps), "slot-too-far")
    phi = np.arccos(np.clip(eps / dist, -1.0, 1.0))
    normal = np.stack([np.cos(phi), b.branch * np.sin(phi), zero], axis=-1)
    u2 = cross(EZ, normal)
    lift = np.stack([zero, zero, b.c2_offset_mm], axis=-1)
    q2 = pin + b.rod_offset_mm[:, None] * normal + lift
    ez = np.broadcast_to(EZ, pin.shape)
    x = np.broadcast_to(np.array([1.0, 0.0, 0.0]), pin.shape)
    return _assemble(b, pin, ez, q2, u2, hinge + lift, ez, x, zero), codes.codes


def _assemble(b: Batch, pin, u1, q2, u2, p3, u3, lever_dir, c12) -> ReferenceGeometry:
    return ReferenceGeometry(
        reading=b.reading, pin=pin, u1=u1, q2=q2, u2=u2, p3=p3, u3=u3, lever_dir=lever_dir,
        lever_tip=p3 + b.lever_length_mm[:, None] * lever_dir,
        wing_tip=p3 + b.wing_span_mm[:, None] * lever_dir, cos_twist_12=c12)


def _cone_intersection(u1, u3, c12, c23, branch, codes: Codes) -> np.ndarray:
    """Unit vectors at angle acos(c12) from u1 and acos(c23) from u3, on the `branch` side."""
    cb = dot(u1, u3)
    n = cross(u1, u3)
    sn = np.sqrt(dot(n, n))
    codes.add(sn < 1e-6, "jams-parallel")
    a = (c12 - cb * c23) / (1.0 - cb**2)
    b = (c23 - cb * c12) / (1.0 - cb**2)
    in_plane = a[:, None] * u1 + b[:, None] * u3
    rest = 1.0 - dot(in_plane, in_plane)
    codes.add(~(rest >= 1e-12), "c2-unplaceable")
    out = in_plane + (branch * np.sqrt(np.maximum(rest, 0.0)) / sn)[:, None] * n
    return unit(out)


def _finite(geom: ReferenceGeometry, codes: np.ndarray) -> ReferenceGeometry:
    """Replace the values of rejected designs by a harmless finite stand-in."""
    bad = codes != 0
    if not bad.any():
        return geom
    stand_in = {"u1": EZ, "u2": np.array([0.0, 1.0, 0.0]), "u3": np.array([1.0, 0.0, 0.0])}
    changes = {}
    for f in fields(geom):
        if f.name == "reading":
            continue
        value = np.array(getattr(geom, f.name), dtype=float)
        fill = stand_in.get(f.name, 0.0)
        value[bad] = fill
        changes[f.name] = value
    return ReferenceGeometry(reading=geom.reading, **changes)


__all__ = ["EZ", "JOINT_BODIES", "JointAxis", "ReferenceGeometry", "build_geometry",
           "design_geometry", "joint_axes", "reference_geometry"]
