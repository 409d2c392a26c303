"""Reading a share link back: the design a link's query names, validated by the API schema.

    >>> design_from_query({"preset": "paper-prototype", "crank_radius_mm": "2"}).crank_radius_mm
    2.0

Links are written by `app.export.share`. A link is opened through `/share?...` (see
`app.web.pages`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from ..export.share import DEFAULT_PRESET, SHARE_PATH, share_path, share_query
from ..kinematics import PRESETS, Design
from ..kinematics.design import parameter_names
from .query import parse_query
from .schemas import design_patch_model

__all__ = ["DEFAULT_PRESET", "SHARE_PATH", "design_from_query", "has_design_parameters",
           "share_path", "share_query"]


def design_from_query(pairs: Mapping[str, str] | Iterable[tuple[str, str]],
                      ignore: Iterable[str] = ()) -> Design:
    """The design a link's query names: `preset` (default paper prototype) plus changes, read
    by the API's design schema (`app.web.query`: ASCII decimal numbers only).

    Args:
        pairs: query parameters as a mapping or (name, text) pairs (repeats are refused).
        ignore: names that belong to the route, not to the design (e.g. "samples").

    Raises:
        DesignError: an unknown, repeated or invalid parameter (reason `invalid-parameter`),
            or a design the core rejects.
    """
    items = pairs.items() if isinstance(pairs, Mapping) else pairs
    given = parse_query(design_patch_model(), items, ignore).model_dump(exclude_unset=True)
    base = PRESETS[given.pop("preset", None) or DEFAULT_PRESET]
    return base.replace(**given) if given else base


def has_design_parameters(names: Iterable[str]) -> bool:
    """Whether a query names a preset or any design parameter."""
    known = {"preset", *parameter_names()}
    return any(n in known for n in names)
