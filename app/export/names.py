"""What a design is called: its preset, "modified from" one, and the names of its files.

One naming for every face: the preset box and the tab title of the viewer, the offline HTML
page's title, `solve --set`, and the file names of the download buttons and the export routes
(which therefore always agree).

    >>> from app.kinematics import PRESETS
    >>> design_label(PRESETS["figure-eight"].replace(crank_radius_mm=2.0))
    'figure-eight (modified)'
    >>> export_filename("stl", PRESETS["paper-prototype"], 12.0)
    'flaplab-paper-prototype-mechanism-012.0deg.stl'
"""

from __future__ import annotations

from ..kinematics import PRESETS, Design
from .share import nearest_preset

#: kind -> (stem, extension) of every exported file.
FILES = {
    "csv": ("cycle", "csv"),
    "json": ("cycle", "json"),
    "html": ("cycle", "html"),
    "stl": ("mechanism", "stl"),
    "glb": ("mechanism", "glb"),
}
POSED = ("stl", "glb")

__all__ = ["FILES", "design_label", "design_slug", "equal_preset", "export_filename",
           "nearest_preset"]


def equal_preset(design: Design) -> str | None:
    """The preset `design` equals, if any."""
    return next((name for name, d in PRESETS.items() if d == design), None)


def design_label(design: Design) -> str:
    """The design in words: its preset's name, or that name and "(modified)"."""
    name = equal_preset(design)
    return name if name is not None else f"{nearest_preset(design)} (modified)"


def design_slug(design: Design) -> str:
    """The design's name in a file name: "paper-prototype" or "paper-prototype-modified"."""
    name = equal_preset(design)
    return name if name is not None else f"{nearest_preset(design)}-modified"


def export_filename(kind: str, design: Design, crank_deg: float | None = None) -> str:
    """The file name of export `kind` (a key of `FILES`) of `design`; a posed mechanism
    (STL, GLB) names its crank angle, to the 0.1 deg the export resolves."""
    stem, ext = FILES[kind]
    posed = f"-{(crank_deg or 0.0) % 360.0:05.1f}deg" if kind in POSED else ""
    return f"flaplab-{design_slug(design)}-{stem}{posed}.{ext}"
