"""The `Design`: every public parameter of the mechanism, its range and its meaning.

One frozen dataclass drives the CLI, the GUI sliders and the API schema, so the three can never
disagree. Lengths are in mm and angles in degrees here, at the public edge; the solvers work in
radians. The frames are those of docs/model.md section 2: ground z = crank axis, crank plane
z = 0, crank pin at (L1, 0, 0) at the reference crank angle 0.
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

from .errors import DesignError

READINGS = ("spatial", "planar", "table-1")

#: Slider groups, in display order.
GROUPS = ("crank", "rod and frame", "hinge", "wing", "drive", "mass", "aero")


@dataclass(frozen=True)
class Range:
    """Bounds and step of a numeric parameter (also its validation bounds)."""

    min: float
    max: float
    step: float
    unit: str
    group: str


def _num(default: float, lo: float, hi: float, step: float, unit: str, group: str) -> Any:
    return field(default=default, metadata={"range": Range(lo, hi, step, unit, group)})


def _choice(default: Any, choices: tuple, group: str) -> Any:
    return field(default=default, metadata={"choices": choices, "group": group})


@dataclass(frozen=True)
class Design:
    """One crank-driven triple-cylindrical-joint mechanism (defaults: the paper prototype)."""

    reading: str = _choice("spatial", READINGS, "rod and frame")
    """How the paper's 'mutually perpendicular' joints are read: spatial (c1 tilted, the default),
    planar (c1 and c3 parallel to the crank axis) or table-1 (Table 1 literally: cannot flap)."""

    crank_radius_mm: float = _num(1.5, 0.2, 5.0, 0.05, "mm", "crank")
    """Crank radius L1: how far the crank pin sits from the motor axis."""

    rod_length_mm: float = _num(math.hypot(1.5, 9.5), 2.0, 30.0, 0.01, "mm", "rod and frame")
    """Rod length r: along c1 from the crank pin to the point where c1 crosses the crank axis
    (spatial; the tilt of c1 is asin(L1 / r)). Planar reading: distance D from the motor axis
    to the c3 hinge."""

    c1_skew_deg: float = _num(0.0, -90.0, 90.0, 1.0, "deg", "crank")
    """Azimuth of the tilt of c1 on the crank: 0 tilts it towards the motor axis, 90 sideways so
    that c1 passes the axis at a distance (spatial and table-1 readings)."""

    c2_offset_mm: float = _num(1.0, -3.0, 6.0, 0.05, "mm", "rod and frame")
    """Height of c2 above the point where c1 crosses the crank axis (spatial); height of the slot
    above the crank plane (planar). Opens the tip trail into a leaf."""

    rod_offset_mm: float = _num(0.0, 0.0, 5.0, 0.05, "mm", "rod and frame")
    """Shortest distance between the c1 and c2 axes (0: they intersect)."""

    frame_width_mm: float = _num(3.0, 0.0, 10.0, 0.05, "mm", "rod and frame")
    """Width of the rectangular frame: shortest distance between c2 and c3. Planar reading: the
    slot offset e of c2 from the hinge."""

    hinge_offset_mm: float = _num(0.0, 0.0, 10.0, 0.05, "mm", "hinge")
    """Sideways offset of the c3 hinge from the crank axis; turns the trail into a figure-of-eight
    (spatial and table-1 readings)."""

    hinge_angle_deg: float = _num(90.0, 0.0, 90.0, 0.5, "deg", "hinge")
    """Angle between the c3 hinge and the crank axis; below 90 the strokes take unequal time,
    below the c1 tilt the output spins instead of flapping (spatial and table-1 readings)."""

    twist_c1_c2_deg: float = _num(90.0, 45.0, 135.0, 0.5, "deg", "rod and frame")
    """Angle between the c1 and c2 axes (the paper: perpendicular, 90)."""

    twist_c2_c3_deg: float = _num(90.0, 45.0, 135.0, 0.5, "deg", "hinge")
    """Angle between the c2 and c3 axes (the paper: perpendicular, 90)."""

    branch: int = _choice(1, (1, -1), "rod and frame")
    """Assembly mode, +1 or -1: which of the two ways to put c2 at the given angles to c1 and c3
    (the same mechanism when both angles are 90)."""

    lever_length_mm: float = _num(22.0, 2.0, 60.0, 0.5, "mm", "wing")
    """Length of the flapping lever: its tip is this far from the c3 hinge."""

    wing_span_mm: float = _num(36.0, 5.0, 120.0, 1.0, "mm", "wing")
    """Wing span: the wing tip is this far from the c3 hinge (paper Table 2: 36 mm)."""

    wing_chord_mm: float = _num(20.0, 2.0, 60.0, 1.0, "mm", "wing")
    """Wing chord, across the span (paper Table 2: 20 mm); no effect on the motion, but it
    sets the wing's area, its mass and its lift."""

    stroke_limit_mm: float = _num(2.0, 0.1, 10.0, 0.1, "mm", "rod and frame")
    """Slide available in each cylindrical joint; a design whose joints slide further is
    rejected ('slightly slidable' joints in the paper)."""

    crank_hz: float = _num(38.0, 0.1, 100.0, 0.1, "Hz", "drive")
    """Crank speed in turns per second, which is the wing-beat frequency (paper: 38 Hz)."""

    part_density_g_cm3: float = _num(1.24, 0.1, 20.0, 0.01, "g/cm³", "mass")
    """Density of the solid parts (crank, rod, frame, lever; 1.24: printed PLA): sets their
    mass and inertia, not the motion."""

    wing_areal_density_g_m2: float = _num(30.0, 1.0, 500.0, 1.0, "g/m²", "mass")
    """Mass per area of the wing membrane with its spar (30: about 22 mg for a 36 x 20 mm
    wing): the wing's mass and inertia."""

    vehicle_mass_g: float = _num(1.6, 0.05, 500.0, 0.01, "g", "mass")
    """All-up mass of the vehicle that the lift of its two wings must carry (paper Table 2:
    1.6 g)."""

    wing_pitch_deg: float = _num(45.0, 0.0, 90.0, 1.0, "deg", "aero")
    """Pitch of the wing about its leading edge at mid-stroke, flipped at each stroke reversal
    (the passive pitch of a membrane wing, idealised); 0 moves the flat wing broadside, with
    almost no lift. The angle of attack is 90 deg minus this."""

    def __post_init__(self) -> None:
        _validate(self)

    # Derived geometry, in the units of the public edge.
    @property
    def tilt_deg(self) -> float:
        """Tilt delta of c1 from the crank axis (0 for the planar and table-1 readings)."""
        if self.reading != "spatial":
            return 0.0
        return math.degrees(math.asin(self.crank_radius_mm / self.rod_length_mm))

    @property
    def axial_length_mm(self) -> float:
        """L7: height above the crank plane where c1 crosses the crank axis."""
        return self.rod_length_mm * math.cos(math.radians(self.tilt_deg))

    @property
    def crank_rad_s(self) -> float:
        """Crank angular speed Omega in rad/s."""
        return 2.0 * math.pi * self.crank_hz

    def replace(self, **changes: Any) -> Design:
        """A copy with some parameters changed (validated like any `Design`)."""
        return dataclasses.replace(self, **changes)

    def active_parameters(self) -> tuple[str, ...]:
        """The parameters that change this reading's mechanism (others are ignored)."""
        unused = {
            "spatial": (),
            "table-1": (),
            "planar": ("c1_skew_deg", "hinge_offset_mm", "hinge_angle_deg",
                       "twist_c1_c2_deg", "twist_c2_c3_deg", "branch"),
        }[self.reading]
        return tuple(n for n in parameter_names() if n not in unused)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def parameter_names() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(Design))


#: Words for the fields whose name alone reads badly; the others are the name without its unit.
WORDS = {
    "crank_hz": "crank frequency", "c1_skew_deg": "c1 tilt azimuth",
    "twist_c1_c2_deg": "c1-c2 angle", "twist_c2_c3_deg": "c2-c3 angle",
}
#: Unit tokens that end a field name (`rod_length_mm`, `part_density_g_cm3`).
UNIT_TOKENS = frozenset({"mm", "m", "deg", "hz", "g", "kg", "cm3", "m2", "s", "n", "w"})


def parameter_words(name: str) -> str:
    """A parameter as a sentence names it: 'rod length' for `rod_length_mm`.

    The one mapping from field names to words: slider labels, messages and titles use it,
    so no sentence shows a code name. Unknown names read the same way (underscores as spaces).
    """
    if name in WORDS:
        return WORDS[name]
    tokens = name.split("_")
    while len(tokens) > 1 and tokens[-1].lower() in UNIT_TOKENS:
        tokens.pop()
    return " ".join(tokens)


def either_words(names: tuple[str, ...]) -> str:
    """A choice of parameters in words: "rod length or the crank radius" (after "the")."""
    words = [parameter_words(n) for n in names]
    return " or the ".join([", the ".join(words[:-1]), words[-1]] if len(words) > 1 else words)


def parameter_label(name: str) -> str:
    """A parameter's label with its unit, e.g. 'crank radius (mm)' (no unit for a choice)."""
    rng = parameter_range(name) if name in _fields() else None
    return f"{parameter_words(name)} ({rng.unit})" if rng else parameter_words(name)


def parameter_range(name: str) -> Range | None:
    """The slider range of a numeric parameter, None for a choice."""
    return _fields()[name].metadata.get("range")


def parameter_choices(name: str) -> tuple | None:
    return _fields()[name].metadata.get("choices")


def parameter_group(name: str) -> str:
    meta = _fields()[name].metadata
    return meta["range"].group if "range" in meta else meta["group"]


@functools.cache
def parameter_doc(name: str) -> str:
    """The field's docstring, as one line of help text."""
    return _field_docs().get(name, "")


@functools.cache
def _fields() -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(Design)}


@functools.cache
def _field_docs() -> dict[str, str]:
    tree = ast.parse(inspect.getsource(Design))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def check_value(name: str, value: Any) -> None:
    """Raise the `invalid-parameter` DesignError of a value field `name` cannot hold: not one
    of its choices, not a finite number, or outside its range (the sentence names it in
    words). A value that passes may still make a design that is rejected as a whole."""
    meta = _fields()[name].metadata
    words = parameter_words(name)
    if "choices" in meta:
        if value not in meta["choices"]:
            options = ", ".join(str(c) for c in meta["choices"])
            raise DesignError("invalid-parameter", f"The {words} must be one of {options}, not "
                              f"{value!r}.", name)
        return
    rng: Range = meta["range"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError("invalid-parameter", f"The {words} must be a number, not {value!r}.",
                          name)
    if not math.isfinite(value):
        raise DesignError("invalid-parameter", f"The {words} must be a finite number.", name)
    if not rng.min <= value <= rng.max:
        raise DesignError(
            "invalid-parameter", f"The {words} {value:g} {rng.unit} is outside the range this "
            f"lab covers ({rng.min:g} to {rng.max:g} {rng.unit}).", name)


def _validate(design: Design) -> None:
    for f in dataclasses.fields(design):
        check_value(f.name, getattr(design, f.name))
    if design.rod_length_mm <= design.crank_radius_mm * (1.0 + 1e-9):
        raise DesignError(
            "invalid-parameter",
            f"The rod ({design.rod_length_mm:g} mm) must be longer than the crank radius "
            f"({design.crank_radius_mm:g} mm), or the rod cannot reach the crank axis.",
            "rod_length_mm")


@dataclass(frozen=True)
class Batch:
    """M designs of one reading: every numeric parameter (and the branch) as an (M,) array.

    The vectorised solvers read this; `Design` stays the public, validated, single design.
    """

    reading: str
    values: dict[str, np.ndarray]

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def size(self) -> int:
        return len(self.values["crank_radius_mm"])

    @property
    def tilt_rad(self) -> np.ndarray:
        """Tilt delta of c1 (0 for the planar and table-1 readings)."""
        if self.reading != "spatial":
            return np.zeros(self.size)
        with np.errstate(invalid="ignore"):
            return np.arcsin(np.clip(self.crank_radius_mm / self.rod_length_mm, -1.0, 1.0))

    @property
    def crank_rad_s(self) -> np.ndarray:
        return 2.0 * np.pi * self.crank_hz

    def invalid(self) -> np.ndarray:
        """(M,) True where a parameter is non-finite, out of its range, or r <= L1
        (the vectorised twin of the checks `Design` makes on construction)."""
        bad = np.zeros(self.size, dtype=bool)
        for name in numeric_names():
            rng = parameter_range(name)
            value = self.values[name]
            bad |= ~np.isfinite(value) | (value < rng.min) | (value > rng.max)
        return bad | (self.rod_length_mm <= self.crank_radius_mm * (1.0 + 1e-9))


def batch_of(design: Design, **overrides: np.ndarray) -> Batch:
    """The batch of `design` with some numeric parameters replaced by arrays (all one length).

    Without overrides: a batch of one.
    """
    size = max((np.size(v) for v in overrides.values()), default=1)
    names = numeric_names()
    table = np.empty((len(names) + 1, size))     # one array, a row per parameter
    table[:] = np.array([getattr(design, name) for name in names] + [design.branch],
                        dtype=float)[:, None]
    values = dict(zip(names + ("branch",), table))
    for name, value in overrides.items():
        if name not in values or name == "branch":
            raise DesignError("invalid-parameter", f"{name} is not a numeric parameter of the "
                              "design.", name)
        values[name] = np.asarray(value, dtype=float).reshape(size)
    return Batch(design.reading, values)


@functools.cache
def numeric_names() -> tuple[str, ...]:
    """The parameters with a numeric range (all but the reading and the branch)."""
    return tuple(n for n in parameter_names() if parameter_range(n) is not None)
