"""Named designs: the paper prototype, the three readings, and designs chosen from the physics."""

from __future__ import annotations

import math

from .design import Design

PROTOTYPE = Design()

#: name -> (design, one-line description)
CATALOGUE: dict[str, tuple[Design, str]] = {
    "paper-prototype": (
        PROTOTYPE,
        "The paper's test bench (Table 2): c1 tilted 8.97 deg on a 1.5 mm crank, 17.9 deg of "
        "flapping at 38 Hz, leaf-shaped tip trail."),
    "planar-reading": (
        Design(reading="planar", frame_width_mm=0.0, stroke_limit_mm=4.0),
        "c1 and c3 parallel to the crank axis: a crank and slotted lever, same swing, one idle "
        "slide, locks if built 0.5 deg off."),
    "table-1-literal": (
        Design(reading="table-1"),
        "The paper's DH table taken literally (c1 parallel to the crank axis): the rotations "
        "lock and the wing cannot flap."),
    "figure-eight": (
        Design(c2_offset_mm=0.0, hinge_offset_mm=2.0),
        "c2 level with the crossing of c1 and a 2 mm sideways hinge offset: the tip traces a "
        "figure-of-eight (the paper's Fig. 10b)."),
    "quick-return": (
        Design(hinge_angle_deg=30.0, c2_offset_mm=0.0, frame_width_mm=2.0),
        "Hinge inclined 30 deg to the crank axis: a larger, asymmetric swing whose strokes "
        "take unequal time."),
    "paper-14-deg": (
        Design(rod_length_mm=1.5 / math.sin(math.radians(7.0))),
        "Rod lengthened to tilt c1 by 7 deg: the 14 deg peak-to-peak of the paper's Python "
        "model, here from the closed loop."),
}

PRESETS: dict[str, Design] = {name: d for name, (d, _) in CATALOGUE.items()}
DESCRIPTIONS: dict[str, str] = {name: text for name, (_, text) in CATALOGUE.items()}
