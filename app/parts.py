"""Where the moving parts are: each one a few primitives, placed for M designs at once.

One plan serves the drawing and the dynamics: `app.meshes` builds the solids of one design from
it, and `app.forces.mass` integrates the same primitives in closed form over a batch of
designs. So the mass of a part is the mass of the solid on screen, and a force map of 10^4
designs costs no mesh at all. Pure numpy; lengths in mm, ground frame at the reference
assembly (crank angle 0), every array with a leading axis of M designs.

Ground parts (base plate, posts, motor) carry no dynamics and are drawn by `app.meshes` alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from .kinematics.design import Batch, Design, batch_of
from .kinematics.geometry import EZ, ReferenceGeometry, design_geometry
from .kinematics.reasons import reject
from .kinematics.se3 import cross, dot

SECTIONS = 32  # facets around a round part
DISC_SECTIONS = 48

# Part sizes, mm: a millimetre-scale prototype (the paper's crank radius is 1.5 mm).
ROD_RADIUS = 0.3            # c1 inner rod and the c2 bar of the frame
SLEEVE_INNER, SLEEVE_OUTER, SLEEVE_LENGTH = 0.36, 0.62, 2.4
C3_SLEEVE_INNER, C3_SLEEVE_OUTER = SLEEVE_INNER + 0.04, SLEEVE_OUTER + 0.08
SHAFT_RADIUS = 0.34         # fixed c3 shaft on the ground support
DISC_THICKNESS, DISC_MARGIN = 0.6, 1.0
BOSS_RADIUS, BOSS_HEIGHT = 0.75, 0.35
MOTOR_RADIUS, MOTOR_LENGTH, MOTOR_GAP = 3.5, 8.5, 1.0
PLATE_THICKNESS, POST_WIDTH = 1.0, 1.0
LEVER_WIDTH = 0.6
WING_THICKNESS = 0.12
WING_ROOT_GAP = 1.0         # from the end of the frame's c2 bar to the wing root
MIN_WING_MM = 1.0           # the wing is at least this long along the span

#: Primitive kinds and what their `size` columns hold.
KINDS = {"round": ("radius",), "tube": ("inner", "outer"), "box": ("width", "height"),
         "ball": ("radius",)}


@dataclass(frozen=True)
class Layout:
    """Where the parts go, for M designs: the reference axes and the feet of the common
    normals (mm). Vectors are (M, 3), scalars (M,).

    Attributes:
        geom: the reference axes and tip points.
        foot1, foot2: closest points of c1 and of c2 to each other.
        foot3: the point of c3 where the frame is mounted (= geom.p3).
        frame_normal: unit vector from the c2 line to the c3 line.
        bar_half: half-length of the frame's c2 bar: sleeve plus the stroke limit.
        shaft_half: half-length of the fixed c3 shaft.
        crank_radius, frame_width, wing_chord: the design's values.
    """

    geom: ReferenceGeometry
    foot1: np.ndarray
    foot2: np.ndarray
    foot3: np.ndarray
    frame_normal: np.ndarray
    bar_half: np.ndarray
    shaft_half: np.ndarray
    crank_radius: np.ndarray
    frame_width: np.ndarray
    wing_chord: np.ndarray

    @property
    def size(self) -> int:
        return len(self.bar_half)

    def at(self, i: int) -> Layout:
        """Design i: vectors (3,), scalars as floats."""
        values = {f.name: getattr(self, f.name)[i] for f in fields(self) if f.name != "geom"}
        return Layout(geom=self.geom.at(i), **{k: v if np.ndim(v) else float(v)
                                                for k, v in values.items()})


@dataclass(frozen=True)
class Shape:
    """One primitive of a part, for M designs.

    Attributes:
        kind: "round" (a prism on a regular polygon of `sections` sides, circumradius
            `radius`), "tube" (two such polygons, `inner` and `outer`), "box" (`width` along
            `across`, `height` across both) or "ball" (an icosphere of `radius` at `start`).
        start, end: (M, 3) centres of the two ends, mm (a ball's centre twice).
        size: (M, k) the columns named in `KINDS[kind]`, mm.
        across: (M, 3) a box's width direction (None for other kinds).
        sections: facets around a round part or a tube.
        present: (M,) False where the design has no such primitive.
    """

    kind: str
    start: np.ndarray
    end: np.ndarray
    size: np.ndarray
    across: np.ndarray | None = None
    sections: int = SECTIONS
    present: np.ndarray | None = None

    def at(self, i: int) -> Shape | None:
        """Design i's primitive (vectors (3,), size (k,)), or None where it has none."""
        if self.present is not None and not self.present[i]:
            return None
        return Shape(self.kind, self.start[i], self.end[i], self.size[i],
                     None if self.across is None else self.across[i], self.sections)


def batch_layout(geom: ReferenceGeometry, crank_radius: np.ndarray, frame_width: np.ndarray,
                 stroke_limit: np.ndarray, wing_chord: np.ndarray) -> Layout:
    """Place the parts of M designs on their reference axes (`geom` fields (M, 3)).

    Args:
        crank_radius, frame_width, stroke_limit, wing_chord: (M,) the design values, mm.
    """
    foot1, foot2 = _closest_points(geom.pin, geom.u1, geom.q2, geom.u2)
    foot3 = geom.p3
    rel = foot3 - foot2
    to_c3 = rel - geom.u2 * dot(geom.u2, rel)[:, None]
    normal = np.where((dot(to_c3, to_c3) > 1e-12)[:, None], to_c3, cross(geom.u2, geom.u3))
    half = SLEEVE_LENGTH / 2.0
    return Layout(
        geom=geom, foot1=foot1, foot2=foot2, foot3=foot3,
        frame_normal=normal / np.sqrt(dot(normal, normal))[:, None],
        bar_half=half + stroke_limit,
        shaft_half=np.maximum(half + stroke_limit + 0.6, crank_radius + DISC_MARGIN + POST_WIDTH),
        crank_radius=crank_radius, frame_width=frame_width, wing_chord=wing_chord)


def design_layout(design: Design) -> Layout:
    """The layout of one design as a batch of one.

    Raises:
        DesignError: the reference assembly does not exist (as `reference_geometry`).
    """
    geom, code = design_geometry(design)
    if code:
        raise reject(code, design)
    return layout_of(batch_of(design), geom)


def layout_of(batch: Batch, geom: ReferenceGeometry) -> Layout:
    """The layout of a batch of designs on their reference geometry (`build_geometry`)."""
    return batch_layout(geom, batch.crank_radius_mm, batch.frame_width_mm,
                        batch.stroke_limit_mm, batch.wing_chord_mm)


# ----------------------------------------------------------------------------- moving parts


def crank_shapes(lay: Layout) -> list[Shape]:
    """Crank disc on the motor shaft and the boss that carries the c1 sleeve (crank)."""
    pin, m = lay.geom.pin, lay.size
    return [_round(lay.crank_radius + DISC_MARGIN, _tile(-DISC_THICKNESS * EZ, m),
                   _tile(np.zeros(3), m), DISC_SECTIONS),
            _round(np.full(m, BOSS_RADIUS), pin, pin + BOSS_HEIGHT * EZ)]


def c1_sleeve_shapes(lay: Layout) -> list[Shape]:
    """Outer sleeve of c1, tilted on the crank along the c1 axis (crank)."""
    g = lay.geom
    start = g.pin + BOSS_HEIGHT * g.u1
    return [_tube(SLEEVE_INNER, SLEEVE_OUTER, start, start + SLEEVE_LENGTH * g.u1)]


def c1_rod_shapes(lay: Layout) -> list[Shape]:
    """Inner rod of c1: along the c1 axis from the crank pin up to c2 (rod)."""
    g = lay.geom
    start = g.pin + 0.2 * g.u1
    reaches = (dot(lay.foot1 - start, g.u1) > SLEEVE_LENGTH)[:, None]
    end = np.where(reaches, lay.foot1, start + (SLEEVE_LENGTH + 1.0) * g.u1)
    return [_round(np.full(lay.size, ROD_RADIUS), start, end)]


def rod_link_shapes(lay: Layout) -> list[Shape]:
    """The rod's link from the c1 line to the c2 sleeve: the c1-c2 common normal (rod); a
    ball alone where the two lines nearly meet."""
    gap = lay.foot2 - lay.foot1
    close = np.sqrt(dot(gap, gap)) < SLEEVE_OUTER
    ball = np.where(close, SLEEVE_OUTER * 1.05, ROD_RADIUS * 1.4)
    return [Shape("ball", lay.foot1, lay.foot1, ball[:, None]),
            _round(np.full(lay.size, ROD_RADIUS * 1.2), lay.foot1, lay.foot2, present=~close)]


def c2_sleeve_shapes(lay: Layout) -> list[Shape]:
    """Outer sleeve of c2, carried by the rod, centred on the c2 axis (rod)."""
    half = SLEEVE_LENGTH / 2.0 * lay.geom.u2
    return [_tube(SLEEVE_INNER, SLEEVE_OUTER, lay.foot2 - half, lay.foot2 + half)]


def frame_shapes(lay: Layout) -> list[Shape]:
    """Rectangular frame: the c2 bar (inner part of c2) and, where the frame is wide enough,
    the far bar, two arms and the side that reaches the c3 sleeve."""
    u2, n, bh = lay.geom.u2, lay.frame_normal, lay.bar_half[:, None]
    m = lay.size
    shapes = [_round(np.full(m, ROD_RADIUS), lay.foot2 - bh * u2, lay.foot2 + bh * u2)]
    reach = (lay.frame_width - SLEEVE_OUTER - LEVER_WIDTH / 2.0)[:, None]
    wide = reach[:, 0] > 0.05
    top = lay.foot2 + reach * n
    shapes.append(_bar(top - bh * u2, top + bh * u2, n, wide))
    for side in (-1.0, 1.0):
        corner = lay.foot2 + side * bh * u2
        shapes.append(_bar(corner, corner + (reach + LEVER_WIDTH / 2.0) * n, u2, wide))
    shapes.append(_bar(top, lay.foot3 - SLEEVE_INNER * n, u2, wide))
    return shapes


def c3_sleeve_shapes(lay: Layout) -> list[Shape]:
    """Outer sleeve of c3, on the frame, turning and sliding on the fixed shaft (frame)."""
    half = SLEEVE_LENGTH / 2.0 * lay.geom.u3
    return [_tube(C3_SLEEVE_INNER, C3_SLEEVE_OUTER, lay.foot3 - half, lay.foot3 + half)]


def lever_shapes(lay: Layout) -> list[Shape]:
    """Flapping lever: from the c3 sleeve to the lever tip along the lever direction, with a
    ball at the tip (frame)."""
    g = lay.geom
    return [_bar(g.p3 + SLEEVE_OUTER * g.lever_dir, g.lever_tip, g.u3),
            Shape("ball", g.lever_tip, g.lever_tip, np.full((lay.size, 1), LEVER_WIDTH * 0.8))]


def wing_shapes(lay: Layout) -> list[Shape]:
    """Wing membrane, span x chord: leading edge on the lever line, chord along -c3 (frame).

    The drawn thickness is for the eye only: `app.forces.mass` treats the wing as a plate.
    """
    g = lay.geom
    root, tip = wing_edge(lay)
    offset = -0.5 * lay.wing_chord[:, None] * g.u3
    size = np.stack([lay.wing_chord, np.full(lay.size, WING_THICKNESS)], axis=-1)
    return [Shape("box", root + offset, tip + offset, size, g.u3)]


def wing_edge(lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Leading edge of the wing: root and tip points (M, 3) mm on the lever line."""
    g = lay.geom
    root = g.p3 + (lay.bar_half + WING_ROOT_GAP)[:, None] * g.lever_dir
    short = (dot(g.wing_tip - root, g.lever_dir) < MIN_WING_MM)[:, None]
    return np.where(short, g.wing_tip - MIN_WING_MM * g.lever_dir, root), g.wing_tip


def wing_root_mm(lay: Layout) -> np.ndarray:
    """(M,) distance r0 of the wing root from the c3 axis along the span, mm."""
    root, _ = wing_edge(lay)
    return dot(root - lay.geom.p3, lay.geom.lever_dir)


#: moving part name -> (body, shapes of a layout), in drawing order.
MOVING_PARTS: dict[str, tuple[str, Callable[[Layout], list[Shape]]]] = {
    "crank": ("crank", crank_shapes),
    "c1_sleeve": ("crank", c1_sleeve_shapes),
    "c1_rod": ("rod", c1_rod_shapes),
    "rod_link": ("rod", rod_link_shapes),
    "c2_sleeve": ("rod", c2_sleeve_shapes),
    "frame": ("frame", frame_shapes),
    "c3_sleeve": ("frame", c3_sleeve_shapes),
    "lever": ("frame", lever_shapes),
    "wing": ("frame", wing_shapes),
}


# ----------------------------------------------------------------------------- helpers


def _tile(vec: np.ndarray, m: int) -> np.ndarray:
    return np.broadcast_to(vec, (m, 3))


def _round(radius: np.ndarray, start: np.ndarray, end: np.ndarray, sections: int = SECTIONS,
           present: np.ndarray | None = None) -> Shape:
    return Shape("round", start, end, np.asarray(radius, float)[:, None], sections=sections,
                 present=present)


def _tube(inner: float, outer: float, start: np.ndarray, end: np.ndarray) -> Shape:
    size = np.broadcast_to(np.array([inner, outer]), (len(start), 2))
    return Shape("tube", start, end, size)


def _bar(start: np.ndarray, end: np.ndarray, across: np.ndarray,
         present: np.ndarray | None = None) -> Shape:
    size = np.full((len(start), 2), LEVER_WIDTH)
    return Shape("box", start, end, size, np.broadcast_to(across, start.shape), present=present)


def _closest_points(p: np.ndarray, u: np.ndarray, q: np.ndarray,
                    v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest points of the lines p + s u and q + t v (unit u, v; all (M, 3)); where they
    are parallel, p and the foot of p on the other line."""
    w = p - q
    b, d, e = dot(u, v), dot(u, w), dot(v, w)
    denom = 1.0 - b * b
    parallel = denom < 1e-12
    safe = np.where(parallel, 1.0, denom)
    s = np.where(parallel, 0.0, (b * e - d) / safe)
    t = np.where(parallel, e, (e - b * d) / safe)
    return p + s[:, None] * u, q + t[:, None] * v
