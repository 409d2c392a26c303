"""Flapping mechanisms behind one registry: `MECHANISMS` maps each name to its design type.

`rccc` is the paper's triple-cylindrical-joint mechanism (`app.kinematics.Design`, solved by
`app.kinematics.solve`); the others are the planar mechanisms it is compared with, one module
each. Every design type built with no arguments is its preset, sized for the paper's wing
(36 x 20 mm, 38 Hz) near the prototype's 17.95 deg peak-to-peak, and has `replace(**fields)`.

    >>> from app.kinematics import MECHANISMS, solve
    >>> round(solve(MECHANISMS["scotch-yoke"]()).flap_pp_deg, 3)
    17.945
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..design import Design
from . import four_bar, scotch_yoke, slider_crank, slotted_lever
from .common import MechanismCycle, MechanismSummary, Track, WingDrive, field_docs, field_range
from .four_bar import FourBar
from .scotch_yoke import ScotchYoke
from .slider_crank import SliderCrank
from .slotted_lever import SlottedLever

#: name -> design type, in display order.
MECHANISMS: dict[str, type] = {
    "rccc": Design,
    "four-bar": FourBar,
    "scotch-yoke": ScotchYoke,
    "slider-crank": SliderCrank,
    "slotted-lever": SlottedLever,
}

#: name -> the words a table or a title uses.
TITLES = {
    "rccc": "R-C-C-C (the paper)", "four-bar": "Four-bar crank-rocker",
    "scotch-yoke": "Scotch yoke", "slider-crank": "Slider-crank", "slotted-lever": "Slotted lever",
}

_SOLVERS: dict[type, Callable[..., MechanismCycle]] = {
    FourBar: four_bar.solve_four_bar,
    ScotchYoke: scotch_yoke.solve_scotch_yoke,
    SliderCrank: slider_crank.solve_slider_crank,
    SlottedLever: slotted_lever.solve_slotted_lever,
}

#: name -> vectorised peak-to-peak (deg) of many designs: arrays of the lengths -> (M,).
FLAP_PP_BATCH: dict[str, Callable[[dict], Any]] = {
    "four-bar": four_bar.flap_pp_batch, "scotch-yoke": scotch_yoke.flap_pp_batch,
    "slider-crank": slider_crank.flap_pp_batch, "slotted-lever": slotted_lever.flap_pp_batch,
}


def mechanism_name(design: Any) -> str:
    """The registry name of a design's type."""
    for name, cls in MECHANISMS.items():
        if type(design) is cls:
            return name
    raise TypeError(f"{type(design).__name__} is not a mechanism design")


def solve_mechanism(design: Any, samples: int = 360) -> MechanismCycle:
    """One crank turn of a planar mechanism (`solve` sends every non-R-C-C-C design here)."""
    try:
        solver = _SOLVERS[type(design)]
    except KeyError:
        raise TypeError(f"{type(design).__name__} is not a mechanism design") from None
    return solver(design, samples)


__all__ = ["MECHANISMS", "TITLES", "FLAP_PP_BATCH", "FourBar", "ScotchYoke", "SliderCrank",
           "SlottedLever", "MechanismCycle", "MechanismSummary", "Track", "WingDrive",
           "field_docs", "field_range", "mechanism_name", "solve_mechanism"]
