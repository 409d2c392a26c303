"""Trimesh solids of every part, in the ground frame at the reference assembly (crank angle 0).

Each builder is a small `design -> Solid` function (bare vertex and face arrays) sized from the
`Design` and placed on the axis lines of `reference_geometry(design)`; lengths in mm. The
moving parts are built from the primitives `app.parts` places (the same plan gives their mass
properties); the ground parts are drawn here alone.
`part_meshes` names them; `PartMesh.mesh` is the part as a `trimesh.Trimesh`, made on first
use (the live viewer sends the bare arrays and never needs one). Because every pose in
`Cycle.poses[body]` is world-from-body relative to the reference (identity at sample 0), a part
built here moves by applying its body's pose, and ground parts never move.

The primitives are built with numpy and `process=False` (about 20 us each, against about
0.4 ms for `trimesh.creation.cylinder`), so a geometry slider can rebuild every part well
inside one frame. Every part is a closed, consistently wound solid (`is_volume`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from .kinematics import Cycle, Design
from .parts import (
    DISC_THICKNESS,
    MOTOR_GAP,
    MOTOR_LENGTH,
    MOTOR_RADIUS,
    MOVING_PARTS,
    PLATE_THICKNESS,
    POST_WIDTH,
    SECTIONS,
    SHAFT_RADIUS,
    Layout,
    Shape,
    design_layout,
)

EZ = np.array([0.0, 0.0, 1.0])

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


@dataclass(frozen=True)
class PartMesh:
    """One part: the body it rides on, its solid (mm, ground frame at the reference), colour.

    Attributes:
        body: "ground", "crank", "rod" or "frame" (the key of `Cycle.poses`, or ground).
        solid: the part's vertices (V, 3) in mm and faces (F, 3).
        color: RGB, 0-255.
        opacity: 1 for opaque parts; below 1 for the wing membrane.
    """

    body: str
    solid: Solid
    color: tuple[int, int, int]
    opacity: float = 1.0

    @property
    def vertices(self) -> np.ndarray:
        return self.solid.vertices

    @property
    def faces(self) -> np.ndarray:
        return self.solid.faces

    @functools.cached_property
    def mesh(self) -> trimesh.Trimesh:
        """The part as a Trimesh (built on first use: about 40 us)."""
        return self.solid.mesh()


# ----------------------------------------------------------------------------- primitives


@dataclass(frozen=True)
class Solid:
    """A closed, outward-wound solid as bare arrays (cheaper than a Trimesh until joined).

    Attributes:
        vertices: (V, 3) mm.
        faces: (F, 3) vertex indices, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    faces: np.ndarray

    def mesh(self) -> trimesh.Trimesh:
        """A Trimesh of its own copies (faces may be shared, read-only cached arrays)."""
        return trimesh.Trimesh(self.vertices.copy(), self.faces.copy(), process=False)


def prism(profile: np.ndarray, start: np.ndarray, end: np.ndarray,
          across: np.ndarray | None = None) -> Solid:
    """A straight prism from `start` to `end` (3,) mm with a convex cross-section.

    Args:
        profile: (K, 2) counter-clockwise polygon in the (across, axis x across) plane, mm.
        start, end: (3,) centres of the two caps.
        across: (3,) direction of the profile's first coordinate; any perpendicular if None.

    Raises:
        ValueError: profile is not (K, 2) with K >= 3, or start and end coincide.
    """
    profile = np.asarray(profile, dtype=float)
    if profile.ndim != 2 or profile.shape[1] != 2 or len(profile) < 3:
        raise ValueError(f"profile must be (K, 2) with K >= 3, got {profile.shape}")
    e1, e2, _ = _basis(np.asarray(end, float) - np.asarray(start, float), across)
    ring = profile[:, :1] * e1 + profile[:, 1:] * e2
    vertices = np.concatenate([start + ring, end + ring, [start, end]])
    return Solid(vertices, _prism_faces(len(profile)))


def cylinder(radius: float, start: np.ndarray, end: np.ndarray,
             sections: int = SECTIONS) -> Solid:
    """A solid round bar of `radius` mm from `start` to `end` (3,) mm."""
    return prism(_circle(radius, sections), start, end)


def bar(width: float, height: float, start: np.ndarray, end: np.ndarray,
        across: np.ndarray) -> Solid:
    """A rectangular bar, `width` mm along `across` and `height` mm across both."""
    w, h = width / 2.0, height / 2.0
    return prism(np.array([[-w, -h], [w, -h], [w, h], [-w, h]]), start, end, across)


def tube(inner: float, outer: float, start: np.ndarray, end: np.ndarray,
         sections: int = SECTIONS) -> Solid:
    """A sleeve: radii `inner` < `outer` mm, from `start` to `end` (3,) mm.

    Raises:
        ValueError: the radii are not 0 < inner < outer.
    """
    if not 0.0 < inner < outer:
        raise ValueError(f"tube needs 0 < inner < outer, got {inner}, {outer}")
    e1, e2, _ = _basis(np.asarray(end, float) - np.asarray(start, float))
    unit = _circle(1.0, sections)
    ring = unit[:, :1] * e1 + unit[:, 1:] * e2
    vertices = np.concatenate([start + outer * ring, end + outer * ring,
                               start + inner * ring, end + inner * ring])
    return Solid(vertices, _tube_faces(sections))


def sphere(radius: float, centre: np.ndarray) -> Solid:
    """A ball of `radius` mm at `centre` (3,) mm."""
    vertices, faces = unit_sphere()
    return Solid(vertices * radius + centre, faces)


def join(solids: list[Solid]) -> Solid:
    """Several closed solids as one (each stays closed, so the whole is a volume)."""
    if len(solids) == 1:
        return solids[0]
    offsets = np.cumsum([0] + [len(s.vertices) for s in solids[:-1]])
    vertices = np.concatenate([s.vertices for s in solids])
    faces = np.concatenate([s.faces + o for s, o in zip(solids, offsets)])
    return Solid(vertices, faces)


@functools.cache
def _prism_faces(k: int) -> np.ndarray:
    """Faces of a k-sided prism: rings 0..k-1 (start), k..2k-1 (end), caps' centres 2k, 2k+1."""
    i = np.arange(k)
    j = (i + 1) % k
    faces = np.concatenate([
        np.column_stack([i, j, k + j]), np.column_stack([i, k + j, k + i]),   # sides
        np.column_stack([np.full(k, 2 * k), j, i]),                           # start cap
        np.column_stack([np.full(k, 2 * k + 1), k + i, k + j]),               # end cap
    ])
    faces.setflags(write=False)
    return faces


@functools.cache
def _tube_faces(k: int) -> np.ndarray:
    """Faces of a k-sided tube: outer rings (start, end), then inner rings (start, end)."""
    i = np.arange(k)
    j = (i + 1) % k
    o0, o1, n0, n1 = 0, k, 2 * k, 3 * k
    faces = np.concatenate([
        np.column_stack([o0 + i, o0 + j, o1 + j]), np.column_stack([o0 + i, o1 + j, o1 + i]),
        np.column_stack([n0 + i, n1 + j, n0 + j]), np.column_stack([n0 + i, n1 + i, n1 + j]),
        np.column_stack([o0 + i, n0 + j, o0 + j]), np.column_stack([o0 + i, n0 + i, n0 + j]),
        np.column_stack([o1 + i, o1 + j, n1 + j]), np.column_stack([o1 + i, n1 + j, n1 + i]),
    ])
    faces.setflags(write=False)
    return faces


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


def solid_of(shape: Shape) -> Solid:
    """The solid of one design's primitive (`Shape.at(i)`)."""
    if shape.kind == "round":
        return cylinder(float(shape.size[0]), shape.start, shape.end, shape.sections)
    if shape.kind == "tube":
        return tube(float(shape.size[0]), float(shape.size[1]), shape.start, shape.end,
                    shape.sections)
    if shape.kind == "box":
        return bar(float(shape.size[0]), float(shape.size[1]), shape.start, shape.end,
                   shape.across)
    return sphere(float(shape.size[0]), shape.start)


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


def mechanism_scene(design: Design, cycle: Cycle | None = None,
                    sample: int = 0) -> trimesh.Scene:
    """The mechanism posed at `cycle` sample `sample`, one named node per part (for STL/GLB);
    without a cycle, as built: the reference assembly (crank angle 0), every transform exactly
    the identity.

    Raises:
        IndexError: `sample` is outside 0..cycle.samples-1.
    """
    if cycle is not None and not -cycle.samples <= sample < cycle.samples:
        raise IndexError(f"sample {sample} outside 0..{cycle.samples - 1}")
    scene = trimesh.Scene()
    for name, part in part_meshes(design).items():
        mesh = part.mesh.copy()
        mesh.visual.face_colors = (*part.color, round(255 * part.opacity))
        moves = cycle is not None and part.body != "ground"
        pose = cycle.poses[part.body][sample] if moves else np.eye(4)
        scene.add_geometry(mesh, node_name=name, geom_name=name, transform=pose)
    return scene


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


def _basis(axis_vec: np.ndarray, across: np.ndarray | None = None):
    """Right-handed unit vectors (e1, e2, axis) with e1 as close to `across` as possible."""
    length = float(np.linalg.norm(axis_vec))
    if length < 1e-9:
        raise ValueError("start and end of a part coincide")
    axis = axis_vec / length
    if across is None:
        across = EZ if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = across - axis * float(axis @ across)
    if e1 @ e1 < 1e-12:
        e1 = _cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 = e1 / np.linalg.norm(e1)
    return e1, _cross(axis, e1), axis


def _circle(radius: float, sections: int) -> np.ndarray:
    t = 2.0 * math.pi * np.arange(sections) / sections
    return radius * np.column_stack([np.cos(t), np.sin(t)])


@functools.cache
def unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    ball = trimesh.creation.icosphere(subdivisions=2)
    return np.asarray(ball.vertices), np.asarray(ball.faces)


def _cross(a: np.ndarray, b) -> np.ndarray:
    """a x b for two 3-vectors (np.cross costs ~20x more on vectors this small)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
