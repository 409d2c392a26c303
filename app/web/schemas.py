"""Pydantic schemas generated from the `Design` dataclass fields and their metadata.

The bounds, units, choices and help texts come from `app.kinematics.design` (the same source
as the CLI and the sliders), so the three can never disagree. Models are built on first use,
not at import time.
"""

from __future__ import annotations

import functools
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, create_model

from ..kinematics import PRESETS, Design, parameter_choices, parameter_doc, parameter_range
from ..kinematics.design import parameter_group, parameter_names

#: What the API accepts for `samples` (the core accepts more; 20,000 keeps a response < 25 MB).
API_MIN_SAMPLES, API_MAX_SAMPLES = 8, 20_000
DEFAULT_SAMPLES = 360


def field_type(name: str) -> Any:
    """The Python type of a design field as the API sees it (a Literal for a choice)."""
    choices = parameter_choices(name)
    if choices is not None:
        return Literal[choices]  # type: ignore[valid-type]
    return float


def field_info(name: str, default: Any) -> Any:
    """A pydantic `Field` carrying the parameter's bounds, unit, step, group and help text."""
    rng = parameter_range(name)
    extra: dict[str, Any] = {"group": parameter_group(name)}
    if rng is None:
        return Field(default, description=parameter_doc(name),
                     json_schema_extra=extra)
    extra.update(unit=rng.unit, step=rng.step)
    return Field(default, ge=rng.min, le=rng.max, allow_inf_nan=False, strict=True,
                 description=f"{parameter_doc(name)} [{rng.unit}]", json_schema_extra=extra)


def preset_type() -> Any:
    return Literal[tuple(PRESETS)]  # type: ignore[valid-type]


@functools.cache
def design_model() -> type[BaseModel]:
    """Every design parameter, all present (defaults: the paper prototype)."""
    defaults = Design()
    fields = {n: (field_type(n), field_info(n, getattr(defaults, n))) for n in parameter_names()}
    return create_model("Design", __config__=ConfigDict(extra="forbid"),
                        __doc__="A complete FlapLab design (lengths in mm, angles in deg).",
                        **fields)


@functools.cache
def design_patch_model() -> type[BaseModel]:
    """Any subset of the design parameters, on top of a named preset or the shared design.

    Omitted fields keep their base value; `null` is not a value (omit the field instead).
    """
    fields: dict[str, Any] = {
        "preset": (preset_type(), Field(None, description=(
            "Start from this preset instead of the current design (PUT) or the paper "
            "prototype (solve)."))),
    }
    fields.update({n: (field_type(n), field_info(n, None)) for n in parameter_names()})
    return create_model("DesignPatch", __config__=ConfigDict(extra="forbid"),
                        __doc__="Some design parameters, optionally on top of a preset.",
                        **fields)


@functools.cache
def solve_request_model() -> type[BaseModel]:
    """A design patch on the paper prototype (or `preset`), plus how to sample the turn."""
    return create_model(
        "SolveRequest", __base__=design_patch_model(),
        __doc__="Solve one crank turn of a design (the paper prototype plus these changes).",
        samples=(int, Field(DEFAULT_SAMPLES, ge=API_MIN_SAMPLES, le=API_MAX_SAMPLES,
                            strict=True, description="Crank angles in one turn.")),
        arrays=(bool, Field(True, strict=True, description=(
            "Include the per-sample arrays and poses (false: summary, warnings and axes "
            "only)."))))


def patch_changes(patch: BaseModel) -> tuple[str | None, dict[str, Any]]:
    """The preset named by a patch (or None) and the design fields it sets."""
    given = patch.model_dump(exclude_unset=True)
    preset = given.pop("preset", None)
    names = set(parameter_names())
    return preset, {k: v for k, v in given.items() if k in names}


class ErrorBody(BaseModel):
    """Every 4xx answer: a stable reason code, one sentence, and the field to blame."""

    reason: str = Field(description="Machine-readable code, e.g. output-rotates.")
    message: str = Field(description="One sentence a student understands.")
    parameter: str | None = Field(None, description="The offending parameter, if any.")
