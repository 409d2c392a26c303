"""Shareable design links: a preset name plus only the parameters that differ from it.

    >>> from app.kinematics import PRESETS
    >>> share_query(PRESETS["paper-prototype"].replace(crank_radius_mm=2.0))
    'preset=paper-prototype&crank_radius_mm=2.0'
    >>> design_from_query({"preset": "paper-prototype", "crank_radius_mm": "2"}).crank_radius_mm
    2.0

Floats are written with `repr` (the shortest text that reads back to the same number), so a
link reproduces its design exactly. The link is opened through `/share?...`, which makes that
design the shared one and redirects to the viewer (see `app.web.pages`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any
from urllib.parse import urlencode

from pydantic import ValidationError

from ..kinematics import PRESETS, Design, DesignError, parameter_choices
from ..kinematics.design import parameter_names
from .errors import validation_sentence
from .schemas import design_patch_model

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


def _text(value: Any) -> str:
    return repr(value) if isinstance(value, float) else str(value)
