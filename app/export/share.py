"""Shareable design links: a preset name plus only the parameters that differ from it.

    >>> from app.kinematics import PRESETS
    >>> share_query(PRESETS["paper-prototype"].replace(crank_radius_mm=2.0))
    'preset=paper-prototype&crank_radius_mm=2.0'

Floats are written with `repr` (the shortest text that reads back to the same number), so a
link reproduces its design exactly. Reading a link back (with its validation) is the web
face's job (`app.web.share.design_from_query`).
"""

from __future__ import annotations

from typing import Any
from urllib.parse import urlencode

from ..kinematics import PRESETS, Design
from ..kinematics.design import parameter_names

DEFAULT_PRESET = "paper-prototype"
SHARE_PATH = "/share"


def differences(design: Design, base: Design) -> dict[str, Any]:
    """The fields of `design` that differ from `base`, in field order."""
    return {n: getattr(design, n) for n in parameter_names()
            if getattr(design, n) != getattr(base, n)}


def nearest_preset(design: Design) -> str:
    """The preset that needs the fewest changes to become `design` (catalogue order breaks
    ties, so the paper prototype wins when it is as close as any)."""
    return min(PRESETS, key=lambda name: len(differences(design, PRESETS[name])))


def share_query(design: Design) -> str:
    """The query string of a link to `design`: its nearest preset plus what differs."""
    preset = nearest_preset(design)
    items = [("preset", preset)]
    items += [(n, _text(v)) for n, v in differences(design, PRESETS[preset]).items()]
    return urlencode(items)


def share_path(design: Design) -> str:
    """Path and query of the link that opens `design` in the viewer (prefix the public URL)."""
    return f"{SHARE_PATH}?{share_query(design)}"


def _text(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)
