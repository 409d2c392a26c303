"""The parts of the paper's R-C-C-C mechanism as solids, in the ground frame at the reference
assembly (crank angle 0).

Each builder is a small `design -> Solid` function sized from the `Design` and placed on the
axis lines of `reference_geometry(design)`; lengths in mm. The moving parts are built from the
primitives `app.parts` places (the same plan gives their mass properties); the ground parts
are drawn here alone. `part_meshes` names the parts; `PartMesh.mesh` is the part as a
`trimesh.Trimesh`, made on first use. Because every pose in `Cycle.poses[body]` is
world-from-body relative to the reference (identity at sample 0), a part built here moves by
applying its body's pose, and ground parts never move.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from ..kinematics import Design
from ..parts import (
    DISC_THICKNESS,
    MOTOR_GAP,
    MOTOR_LENGTH,
    MOTOR_RADIUS,
    MOVING_PARTS,
    PLATE_THICKNESS,
    POST_WIDTH,
    SHAFT_RADIUS,
    Layout,
    Shape,
    design_layout,
)
from .primitives import EZ, PartMesh, Solid, bar, cylinder, join, solid_of

BODY_COLORS = {
    "ground": (118, 124, 134),
    "crank": (236, 138, 36),
    "rod": (46, 112, 222),
    "frame": (34, 160, 84),
}
#: Colour of each moving part: its body's, lighter for sleeves, darker for the lever.
PART_COLORS = {
    "crank": BODY_COLORS["crank"], "c1_sleeve": (250, 184, 92), "c1_rod": BODY_COLORS["rod"],
    "rod_link": BODY_COLORS["rod"], "c2_sleeve": (120, 170, 250), "frame": BODY_COLORS["frame"],
    "c3_sleeve": (110, 210, 140), "lever": (22, 120, 60), "wing": (150, 196, 232),
}


# ----------------------------------------------------------------------------- layout


def layout(design: Design) -> Layout:
    """Place the parts of `design` (cached: the builders below share one layout).

    Raises:
        DesignError: the reference assembly does not exist (see `reference_geometry`).
    """
    return _layouts(design)[0]


@functools.lru_cache(maxsize=16)
def moving_shapes(design: Design) -> dict[str, list[Shape]]:
    """The primitives of every moving part of `design` (`app.parts.MOVING_PARTS`)."""
    lay = _layouts(design)[1]
    return {name: [one for shape in shapes(lay) if (one := shape.at(0)) is not None]
            for name, (_, shapes) in MOVING_PARTS.items()}


@functools.lru_cache(maxsize=16)
def _layouts(design: Design) -> tuple[Layout, Layout]:
    """The layout of `design` alone and as a batch of one."""
    batched = design_layout(design)
    return batched.at(0), batched


# ----------------------------------------------------------------------------- parts


def motor_solid(design: Design) -> Solid:
    """Motor can under the crank plane, and its shaft up to the crank disc (ground)."""
    top = -DISC_THICKNESS
    return join([
        cylinder(MOTOR_RADIUS, EZ * (top - MOTOR_GAP - MOTOR_LENGTH), EZ * (top - MOTOR_GAP)),
        cylinder(0.5, EZ * (top - MOTOR_GAP - 0.1), EZ * top),
    ])


def base_solid(design: Design) -> Solid:
    """Base plate under the motor, the posts of the c3 support and the fixed c3 shaft (ground)."""
    lay = layout(design)
    g = lay.geom
    ends = [g.p3 - lay.shaft_half * g.u3, g.p3 + lay.shaft_half * g.u3]
    shaft = cylinder(SHAFT_RADIUS, ends[0], ends[1])
    if abs(g.u3[2]) > 0.7:      # hinge nearly upright: one post, under its lower end
        ends = [min(ends, key=lambda p: p[2])]
    plate_top = -DISC_THICKNESS - MOTOR_GAP - MOTOR_LENGTH
    posts = [bar(POST_WIDTH, POST_WIDTH, np.array([p[0], p[1], plate_top]),
                 p + SHAFT_RADIUS * EZ, np.array([1.0, 0.0, 0.0]))
             for p in ends if p[2] > plate_top + 0.1]
    return join([_plate(ends, plate_top), *posts, shaft])


def moving_solid(name: str) -> Callable[[Design], Solid]:
    """The builder of moving part `name`: its primitives of `app.parts` as one solid."""
    def build(design: Design) -> Solid:
        return join([solid_of(shape) for shape in moving_shapes(design)[name]])

    build.__name__ = f"{name}_solid"
    build.__doc__ = MOVING_PARTS[name][1].__doc__
    return build


#: part name -> (body, builder, colour, opacity), in drawing order.
PARTS: dict[str, tuple[str, Callable[[Design], Solid], tuple[int, int, int], float]] = {
    "base": ("ground", base_solid, BODY_COLORS["ground"], 1.0),
    "motor": ("ground", motor_solid, (72, 76, 86), 1.0),
    **{name: (body, moving_solid(name), PART_COLORS[name], 0.6 if name == "wing" else 1.0)
       for name, (body, _) in MOVING_PARTS.items()},
}


def part_meshes(design: Design) -> dict[str, PartMesh]:
    """Every part of `design` at the reference assembly, by part name (see `PARTS`).

    Raises:
        DesignError: the reference assembly does not exist.
    """
    return {name: PartMesh(body, build(design), color, opacity)
            for name, (body, build, color, opacity) in PARTS.items()}


def axis_segments(design: Design) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Where to draw each joint axis line at the reference: joint -> (start, end) (3,) mm.

    The crank axis runs from below the disc to the c3 hinge; c1 from the pin past c2; c2
    along the frame's bar; c3 along the fixed shaft, each a little beyond its parts.
    """
    lay = layout(design)
    g = lay.geom
    height = float(g.p3[2]) + 3.0
    return {
        "crank": (-3.0 * EZ, max(height, 4.0) * EZ),
        "c1": (g.pin - 2.0 * g.u1, lay.foot1 + 3.0 * g.u1),
        "c2": (lay.foot2 - (lay.bar_half + 2.0) * g.u2, lay.foot2 + (lay.bar_half + 2.0) * g.u2),
        "c3": (g.p3 - (lay.shaft_half + 3.0) * g.u3, g.p3 + (lay.shaft_half + 3.0) * g.u3),
    }


# ----------------------------------------------------------------------------- helpers


def _plate(ends: list[np.ndarray], top: float) -> Solid:
    """Base plate under the motor and the post feet."""
    xs = [p[0] for p in ends] + [-MOTOR_RADIUS, MOTOR_RADIUS]
    ys = [p[1] for p in ends] + [-MOTOR_RADIUS, MOTOR_RADIUS]
    margin = 1.0
    x0, x1 = min(xs) - margin, max(xs) + margin
    y0, y1 = min(ys) - margin, max(ys) + margin
    centre = np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0])
    return bar(x1 - x0, y1 - y0, centre + (top - PLATE_THICKNESS) * EZ, centre + top * EZ,
               np.array([1.0, 0.0, 0.0]))
