"""Generic trimesh primitives: unit shapes placed by pieces into closed solids (lengths in mm).

A `Solid` is a few `Piece`s: a `UnitShape` (cylinder, bar, tube, ball; built once and shared by
every design) and its placement (rotation, per-axis scale, position), so what a design changes
is only where the pieces go and how long they are. The live viewer sends the shapes once and
then only moves and scales them; exports join the pieces' vertices. A `PartMesh` is one part of
a mechanism: the body it rides on, its solid and colour; every mechanism's module
(`app.meshes.rccc` for the paper's) builds its parts from these.

The primitives are numpy arrays with `process=False` (placing every piece of a design costs
less than one `trimesh.creation.cylinder` call; benchmarks/bench_viewer.py measures the mesh
step, docs/benchmarks.md has the figures), so a geometry slider can re-place every part well
inside one frame. Every primitive is a closed, consistently wound
solid (`is_volume`).
"""

from __future__ import annotations

import functools
import hashlib
import math
from dataclasses import dataclass

import numpy as np
import trimesh

from ..parts import SECTIONS, Shape

EZ = np.array([0.0, 0.0, 1.0])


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
        """The part as a Trimesh (built on first use)."""
        return self.solid.mesh()


@dataclass(frozen=True, eq=False)
class UnitShape:
    """A primitive at unit size, built once and shared (its arrays are read-only).

    A part's size and place live in its `Piece`s, so a viewer sends each shape once and
    afterwards only moves and scales it.

    Attributes:
        key: names the shape, e.g. "cylinder-32" or "tube-0.36-0.62-32".
        vertices: (V, 3), in the shape's own frame (a prism runs from z = 0 to z = 1).
        faces: (F, 3) vertex indices, counter-clockwise seen from outside.
    """

    key: str
    vertices: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True, eq=False)
class Piece:
    """A shape placed in the ground frame: point = position + rotation @ (scale * shape point).

    Attributes:
        shape: the unit shape.
        rotation: (3, 3) proper rotation; its columns are the shape's x, y, z in the ground frame.
        scale: (3,) stretch along the shape's own x, y, z (for a prism: across, across, length).
        position: (3,) mm, where the shape's origin goes.
    """

    shape: UnitShape
    rotation: np.ndarray
    scale: np.ndarray
    position: np.ndarray

    @property
    def vertices(self) -> np.ndarray:
        """(V, 3) mm in the ground frame."""
        return self.position + (self.shape.vertices * self.scale) @ self.rotation.T


@dataclass(frozen=True, eq=False)
class Solid:
    """A closed, outward-wound solid: one or more placed primitives, each closed itself.

    Attributes:
        pieces: the placed primitives, in order (their vertices and faces follow that order).
    """

    pieces: tuple[Piece, ...]

    @functools.cached_property
    def vertices(self) -> np.ndarray:
        """(V, 3) mm, every piece's vertices in order."""
        return np.concatenate([p.vertices for p in self.pieces])

    @functools.cached_property
    def faces(self) -> np.ndarray:
        """(F, 3) vertex indices into `vertices`."""
        sizes = [len(p.shape.vertices) for p in self.pieces]
        offsets = np.cumsum([0, *sizes[:-1]])
        return np.concatenate([p.shape.faces + o for p, o in zip(self.pieces, offsets)])

    def mesh(self) -> trimesh.Trimesh:
        """A Trimesh of its own copies of the arrays."""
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
    key = "prism-" + hashlib.sha1(profile.tobytes()).hexdigest()[:12]
    return Solid((_along(_prism_shape(key, profile), start, end, across, 1.0, 1.0),))


def cylinder(radius: float, start: np.ndarray, end: np.ndarray,
             sections: int = SECTIONS) -> Solid:
    """A solid round bar of `radius` mm from `start` to `end` (3,) mm."""
    return Solid((_along(_unit_cylinder(sections), start, end, None, radius, radius),))


def bar(width: float, height: float, start: np.ndarray, end: np.ndarray,
        across: np.ndarray) -> Solid:
    """A rectangular bar, `width` mm along `across` and `height` mm across both."""
    return Solid((_along(_unit_bar(), start, end, across, width, height),))


def tube(inner: float, outer: float, start: np.ndarray, end: np.ndarray,
         sections: int = SECTIONS) -> Solid:
    """A sleeve: radii `inner` < `outer` mm, from `start` to `end` (3,) mm.

    Raises:
        ValueError: the radii are not 0 < inner < outer.
    """
    if not 0.0 < inner < outer:
        raise ValueError(f"tube needs 0 < inner < outer, got {inner}, {outer}")
    return Solid((_along(_tube_shape(float(inner), float(outer), sections), start, end,
                         None, 1.0, 1.0),))


def sphere(radius: float, centre: np.ndarray) -> Solid:
    """A ball of `radius` mm at `centre` (3,) mm."""
    return Solid((Piece(_unit_sphere(), np.eye(3), np.full(3, float(radius)),
                        np.asarray(centre, dtype=float)),))


def join(solids: list[Solid]) -> Solid:
    """Several closed solids as one (each stays closed, so the whole is a volume)."""
    return Solid(tuple(p for s in solids for p in s.pieces))


def _along(shape: UnitShape, start, end, across, sx: float, sy: float) -> Piece:
    """`shape` (a unit prism, z from 0 to 1) stretched from `start` to `end`, sx by sy across."""
    start = np.asarray(start, dtype=float)
    rotation, length = _frame(np.asarray(end, dtype=float) - start, across)
    return Piece(shape, rotation, np.array([sx, sy, length]), start)


def _shape(key: str, vertices: np.ndarray, faces: np.ndarray) -> UnitShape:
    vertices = np.ascontiguousarray(vertices, dtype=float)
    vertices.setflags(write=False)
    faces.setflags(write=False)
    return UnitShape(key, vertices, faces)


def _prism_shape(key: str, profile: np.ndarray) -> UnitShape:
    """A prism of `profile` (K, 2) from z = 0 to 1: rings at 0 and 1, then the caps' centres."""
    k = len(profile)
    ring = np.column_stack([profile, np.zeros(k)])
    top = ring + [0.0, 0.0, 1.0]
    return _shape(key, np.concatenate([ring, top, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]]),
                  _prism_faces(k))


@functools.cache
def _unit_cylinder(sections: int) -> UnitShape:
    return _prism_shape(f"cylinder-{sections}", _circle(1.0, sections))


@functools.cache
def _unit_bar() -> UnitShape:
    return _prism_shape("bar", np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]))


@functools.cache
def _tube_shape(inner: float, outer: float, sections: int) -> UnitShape:
    """A tube from z = 0 to 1: outer rings (start, end), then inner rings (start, end)."""
    unit = np.column_stack([_circle(1.0, sections), np.zeros(sections)])
    up = np.array([0.0, 0.0, 1.0])
    vertices = np.concatenate([outer * unit, outer * unit + up, inner * unit, inner * unit + up])
    return _shape(f"tube-{inner!r}-{outer!r}-{sections}", vertices, _tube_faces(sections))


@functools.cache
def _unit_sphere() -> UnitShape:
    ball = trimesh.creation.icosphere(subdivisions=2)
    return _shape("sphere", np.asarray(ball.vertices), np.array(ball.faces))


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


def _frame(axis_vec, across=None) -> tuple[np.ndarray, float]:
    """(rotation (3, 3), length): columns e1, e2, axis, right-handed, with axis along
    `axis_vec` and e1 as close to `across` as possible; `length` = |axis_vec|.

    Plain floats: numpy costs several times more on vectors this small (21 pieces a build).
    """
    x, y, z = (float(c) for c in axis_vec)
    length = math.sqrt(x * x + y * y + z * z)
    if length < 1e-9:
        raise ValueError("start and end of a part coincide")
    x, y, z = x / length, y / length, z / length
    if across is None:
        across = (0.0, 0.0, 1.0) if abs(z) < 0.9 else (1.0, 0.0, 0.0)
    a, b, c = (float(v) for v in across)
    d = x * a + y * b + z * c
    a, b, c = a - x * d, b - y * d, c - z * d
    if a * a + b * b + c * c < 1e-12:       # across is along the axis: any perpendicular
        a, b, c = (0.0, z, -y) if abs(x) < 0.9 else (-z, 0.0, x)
    n = math.sqrt(a * a + b * b + c * c)
    a, b, c = a / n, b / n, c / n
    return np.array([[a, y * c - z * b, x],
                     [b, z * a - x * c, y],
                     [c, x * b - y * a, z]]), length


def _circle(radius: float, sections: int) -> np.ndarray:
    t = 2.0 * math.pi * np.arange(sections) / sections
    return radius * np.column_stack([np.cos(t), np.sin(t)])


def unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3), faces (F, 3)) of the ball every `sphere` scales (read-only)."""
    ball = _unit_sphere()
    return ball.vertices, ball.faces
