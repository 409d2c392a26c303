"""The reference assembly (crank angle 0): where each joint axis is, built from a `Design`.

Ground frame: z = crank axis, origin at the crank centre, crank pin at (L1, 0, 0).
Everything here is in mm and unit vectors; angles are radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .errors import DesignError
from .se3 import cross

if TYPE_CHECKING:
    from .design import Design

EZ = np.array([0.0, 0.0, 1.0])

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
    """Axis lines and tip points of one design at the reference assembly."""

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
    cos_twist_12: float      # cosine of the c1-c2 angle, kept by the rod
    axes: dict[str, JointAxis] = field(repr=False)


def reference_geometry(design: Design) -> ReferenceGeometry:
    """Place the four axes for `design` (KINEMATICS.md section 4).

    Raises:
        DesignError: c2 cannot be placed at the given angles and distances (not-assemblable),
            or c1, c2, c3 are coplanar at the reference (jams).
    """
    if design.reading == "planar":
        return _planar(design)
    return _spatial(design)


def _spatial(d: Design) -> ReferenceGeometry:
    delta = math.radians(d.tilt_deg)
    chi = math.radians(d.c1_skew_deg)
    gamma = math.radians(d.hinge_angle_deg)
    pin = np.array([d.crank_radius_mm, 0.0, 0.0])
    u1 = np.array([-math.sin(delta) * math.cos(chi), -math.sin(delta) * math.sin(chi),
                   math.cos(delta)])
    u3 = np.array([math.sin(gamma), 0.0, math.cos(gamma)])
    p3 = np.array([0.0, d.hinge_offset_mm, d.axial_length_mm + d.c2_offset_mm + d.frame_width_mm])
    c12, c23 = math.cos(math.radians(d.twist_c1_c2_deg)), math.cos(math.radians(d.twist_c2_c3_deg))
    u2 = _cone_intersection(u1, u3, c12, c23, d.branch)
    n12 = _unit(cross(u1, u2))
    n23 = _unit(cross(u2, u3))
    # c2 lies at frame_width from c3 towards the crank plane, rod_offset from c1.
    side = -1.0 if n23[2] > 1e-12 else 1.0
    lhs = np.stack([n12, n23, u2])
    if abs(np.linalg.det(lhs)) < 1e-9:
        raise DesignError("jams", "c1, c2 and c3 lie in one plane at the start, so the crank "
                          "cannot drive the frame: the joints lock or jam.")
    rhs = np.array([n12 @ pin + d.rod_offset_mm, n23 @ p3 + side * d.frame_width_mm, u2 @ p3])
    q2 = np.linalg.solve(lhs, rhs)
    sideways = cross(EZ, u3)
    lever_dir = _unit(sideways) if sideways @ sideways > 1e-18 else np.array([0.0, 1.0, 0.0])
    return _assemble(d, pin, u1, q2, u2, p3, u3, lever_dir, c12)


def _planar(d: Design) -> ReferenceGeometry:
    pin = np.array([d.crank_radius_mm, 0.0, 0.0])
    hinge = np.array([d.rod_length_mm, 0.0, 0.0])
    eps = d.frame_width_mm + d.rod_offset_mm
    to_hinge = hinge - pin
    dist = float(np.linalg.norm(to_hinge))
    if dist <= eps:
        raise DesignError("not-assemblable", "The slot passes too far from the crank pin: "
                          "the hinge must be further from the pin than the slot offset.")
    phi = math.acos(eps / dist)
    d_hat = to_hinge / dist
    d_perp = cross(EZ, d_hat)
    normal = math.cos(phi) * d_hat + d.branch * math.sin(phi) * d_perp
    u2 = cross(EZ, normal)
    q2 = pin + d.rod_offset_mm * normal + np.array([0.0, 0.0, d.c2_offset_mm])
    p3 = hinge + np.array([0.0, 0.0, d.c2_offset_mm])
    return _assemble(d, pin, EZ.copy(), q2, u2, p3, EZ.copy(), np.array([1.0, 0.0, 0.0]), 0.0)


def _assemble(d: Design, pin, u1, q2, u2, p3, u3, lever_dir, c12) -> ReferenceGeometry:
    axes = {
        "crank": JointAxis(np.zeros(3), EZ.copy(), JOINT_BODIES["crank"]),
        "c1": JointAxis(pin, u1, JOINT_BODIES["c1"]),
        "c2": JointAxis(q2, u2, JOINT_BODIES["c2"]),
        "c3": JointAxis(p3, u3, JOINT_BODIES["c3"]),
    }
    for axis in axes.values():
        axis.point.setflags(write=False)
        axis.direction.setflags(write=False)
    return ReferenceGeometry(
        reading=d.reading, pin=pin, u1=u1, q2=q2, u2=u2, p3=p3, u3=u3, lever_dir=lever_dir,
        lever_tip=p3 + d.lever_length_mm * lever_dir, wing_tip=p3 + d.wing_span_mm * lever_dir,
        cos_twist_12=c12, axes=axes)


def _cone_intersection(u1, u3, c12: float, c23: float, branch: int) -> np.ndarray:
    """The unit vector at angle acos(c12) from u1 and acos(c23) from u3, on the `branch` side."""
    cb = float(u1 @ u3)
    n = cross(u1, u3)
    sn = math.sqrt(n @ n)
    if sn < 1e-6:
        raise DesignError("jams", "c1 is parallel to the c3 hinge at the start: the two "
                          "assembly modes meet here and the joints jam.")
    a, b = np.linalg.solve(np.array([[1.0, cb], [cb, 1.0]]), np.array([c12, c23]))
    in_plane = a * u1 + b * u3
    rest = 1.0 - float(in_plane @ in_plane)
    if rest < 1e-12:
        raise DesignError("not-assemblable", "c2 cannot be at the chosen angles to both c1 and "
                          "c3 at the start: the rod and the frame cannot be put together.")
    return _unit(in_plane + branch * math.sqrt(rest) * n / sn)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / math.sqrt(v @ v)
