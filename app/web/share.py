"""Reading a share link back: the design a link's query names, validated by the API schema.

    >>> design_from_query({"preset": "paper-prototype", "crank_radius_mm": "2"}).crank_radius_mm
    2.0

Links are written by `app.export.share`. A link is opened through `/share?...` (see
`app.web.pages`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from pydantic import ValidationError

from ..export.share import DEFAULT_PRESET, SHARE_PATH, share_path, share_query
from ..kinematics import PRESETS, Design, DesignError, parameter_choices
from ..kinematics.design import parameter_names
from .errors import validation_sentence
from .schemas import design_patch_model

__all__ = ["DEFAULT_PRESET", "SHARE_PATH", "design_from_query", "has_design_parameters",
           "share_path", "share_query"]


def design_from_query(pairs: Mapping[str, str] | Iterable[tuple[str, str]],
                      ignore: Iterable[str] = ()) -> Design:
    """The design a link's query names: `preset` (default paper prototype) plus changes.

    Args:
        pairs: query parameters as a mapping or (name, text) pairs (repeats are refused).
        ignore: names that belong to the route, not to the design (e.g. "samples").

    Raises:
        DesignError: an unknown, repeated or invalid parameter (reason `invalid-parameter`),
            or a design the core rejects.
    """
    values = _unique(pairs.items() if isinstance(pairs, Mapping) else pairs, set(ignore))
    try:
        patch = design_patch_model().model_validate(_typed(values))
    except ValidationError as err:
        body = validation_sentence(err.errors()[0])
        raise DesignError("invalid-parameter", body["message"], body["parameter"]) from None
    given = patch.model_dump(exclude_unset=True)
    base = PRESETS[given.pop("preset", DEFAULT_PRESET)]
    return base.replace(**given) if given else base


def has_design_parameters(names: Iterable[str]) -> bool:
    """Whether a query names a preset or any design parameter."""
    known = {"preset", *parameter_names()}
    return any(n in known for n in names)


def _unique(items: Iterable[tuple[str, str]], ignore: set[str]) -> dict[str, str]:
    values: dict[str, str] = {}
    for name, text in items:
        if name in ignore:
            continue
        if name in values:
            raise DesignError("invalid-parameter", f"{name} is given twice in the link.", name)
        values[name] = text
    return values


def _typed(values: dict[str, str]) -> dict[str, Any]:
    """Query text to the types the schema expects (numbers and choices), unknown names as-is."""
    out: dict[str, Any] = {}
    for name, text in values.items():
        if name not in parameter_names():
            out[name] = text
            continue
        choices = parameter_choices(name)
        if choices is not None:
            out[name] = next((c for c in choices if str(c) == text.strip()), text)
            continue
        try:
            out[name] = float(text)
        except ValueError:
            out[name] = text
    return out
