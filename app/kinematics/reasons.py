"""Why a design is rejected: one table of causes, each with its reason code and its sentence.

The vectorised checks mark causes as small integers per design (`Codes`, the first cause found
wins); `reject` turns a cause into the `DesignError` of one design, with the numbers of that
design in its sentence. So the single-design solver and the sweep can never disagree.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .errors import DesignError

if TYPE_CHECKING:
    from .design import Design

#: cause -> (reason, parameter to blame, sentence template). Templates see the design as `d`,
#: its tilt as `tilt` (deg) and any numbers the check passes.
CAUSES: dict[str, tuple[str, str | None, str]] = {
    "invalid": ("invalid-parameter", None, "A parameter is outside the range this lab covers."),
    "jams-parallel": (
        "jams", "hinge_angle_deg", "c1 is parallel to the c3 hinge at the start: the two "
        "assembly modes meet here and the joints jam."),
    "jams-coplanar": (
        "jams", "twist_c2_c3_deg", "c1, c2 and c3 lie in one plane at the start, so the crank "
        "cannot drive the frame: the joints lock or jam."),
    "c2-unplaceable": (
        "not-assemblable", "twist_c2_c3_deg", "c2 cannot be at the chosen angles to both c1 and "
        "c3 at the start: the rod and the frame cannot be put together."),
    "slot-too-far": (
        "not-assemblable", "frame_width_mm", "The slot passes too far from the crank pin: the "
        "hinge must be further from the pin ({gap:.2f} mm) than the slot offset "
        "({eps:.2f} mm)."),
    "change-point": (
        "jams", "hinge_angle_deg", "The hinge angle ({d.hinge_angle_deg:g} deg) equals the tilt "
        "of c1 ({tilt:.3f} deg): once per turn c1 lines up with the hinge, the two assembly "
        "modes cross there and the slides run off to infinity."),
    "output-rotates": (
        "output-rotates", "hinge_angle_deg", "The hinge is at {d.hinge_angle_deg:g} deg to the "
        "crank axis, less than the {tilt:.3f} deg tilt of c1, so the frame would spin round "
        "with the crank instead of flapping: tilt the hinge further or shorten the crank."),
    "c2-range": (
        "not-assemblable", "twist_c2_c3_deg", "Over a crank turn the angle between c1 and the "
        "hinge varies from {beta_lo:.1f} to {beta_hi:.1f} deg, but the rod and frame angles "
        "only let c2 bridge {lo:.1f} to {hi:.1f} deg: the crank cannot make a full turn."),
    "dead-point": (
        "jams", "twist_c2_c3_deg", "Once per turn c2 is stretched to the limit of what the rod "
        "and frame angles allow (a dead point): the mechanism locks there."),
    "slides-infinite": (
        "jams", None, "Somewhere in the turn the three slide axes fall into one plane and the "
        "slides would have to be infinite: the mechanism jams."),
    "no-flapping": (
        "no-flapping", "reading", "The frame cannot turn about the hinge: with c1 parallel to "
        "the crank axis the rotations lock, and the frame only shuttles {shuttle:.2f} mm along "
        "c3.{lesson} Tilt c1 on the crank (spatial reading) to make the wing flap."),
    "stroke-exceeded": (
        "stroke-exceeded", "stroke_limit_mm", "Joint {joint} would have to slide {stroke:.2f} mm "
        "per turn, more than the {d.stroke_limit_mm:g} mm it has: the joint hits its end stop. "
        "Raise the stroke limit or make the offsets smaller."),
}
CAUSE_NAMES = tuple(CAUSES)


def code_of(cause: str) -> int:
    return CAUSE_NAMES.index(cause) + 1


def reason_of(codes: np.ndarray) -> np.ndarray:
    """Reason strings (same shape as codes): "" where accepted."""
    table = np.array([""] + [CAUSES[c][0] for c in CAUSE_NAMES])
    return table[codes]


class Codes:
    """Rejection causes of M designs; the first cause marked for a design is kept."""

    def __init__(self, size: int):
        self.codes = np.zeros(size, dtype=np.int16)

    def add(self, mask: np.ndarray, cause: str) -> None:
        self.codes[(self.codes == 0) & np.asarray(mask, dtype=bool)] = code_of(cause)

    def merge(self, other: np.ndarray) -> None:
        """Take the causes of another check where none is known yet."""
        self.codes = np.where(self.codes == 0, other, self.codes).astype(np.int16)


def reject(code: int, design: Design, crank_deg: float | None = None, **numbers) -> DesignError:
    """The `DesignError` of one design for a cause code, with that design's numbers.

    `crank_deg`: where the turn fails (designs that cannot turn); a `joint` among the numbers
    is named on the error of a stroke-exceeded cause.
    """
    reason, parameter, template = CAUSES[CAUSE_NAMES[code - 1]]
    numbers.setdefault("tilt", design.tilt_deg)
    numbers.setdefault("lesson", "")
    numbers.update(_geometry_numbers(design))
    return DesignError(reason, template.format(d=design, **numbers), parameter,
                       crank_deg=crank_deg,
                       joint=numbers.get("joint") if reason == "stroke-exceeded" else None)


def _geometry_numbers(d: Design) -> dict[str, float]:
    delta, gamma = math.radians(d.tilt_deg), math.radians(d.hinge_angle_deg)
    a12, a23 = math.radians(d.twist_c1_c2_deg), math.radians(d.twist_c2_c3_deg)
    return {
        "beta_lo": math.degrees(abs(gamma - delta)), "beta_hi": math.degrees(gamma + delta),
        "lo": math.degrees(abs(a12 - a23)), "hi": math.degrees(min(a12 + a23,
                                                                   2 * math.pi - a12 - a23)),
        "gap": d.rod_length_mm - d.crank_radius_mm, "eps": d.frame_width_mm + d.rod_offset_mm,
    }
