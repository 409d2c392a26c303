"""Pydantic schemas generated from the `Design` dataclass fields and their metadata.

The bounds, units, choices and help texts come from `app.kinematics.design` (the same source
as the CLI and the sliders), so the three can never disagree. Models are built on first use,
not at import time.
"""

from __future__ import annotations

import functools
from typing import Annotated, Any, Literal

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
    """Any subset of the design parameters, on top of a named preset or the default room's
    design.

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


def route_field(name: str) -> tuple[Any, Any]:
    """The one definition of a non-design field that bodies and queries share: `samples`,
    `crank_deg` or `seconds` (type, pydantic Field)."""
    fields = {
        "samples": (int, Field(DEFAULT_SAMPLES, ge=API_MIN_SAMPLES, le=API_MAX_SAMPLES,
                               strict=True, description="Crank angles in one turn.")),
        "crank_deg": (float, Field(0.0, ge=0.0, le=360.0, allow_inf_nan=False, strict=True,
                                   description="Crank angle [deg], 0 to 360.")),
        "seconds": (float, Field(2.0, ge=0.5, le=8.0, allow_inf_nan=False, strict=True,
                                 description="Length of the slowed turn [s].")),
    }
    return fields[name]


@functools.cache
def solve_request_model() -> type[BaseModel]:
    """A design patch on the paper prototype (or `preset`), plus how to sample the turn."""
    return create_model(
        "SolveRequest", __base__=design_patch_model(),
        __doc__="Solve one crank turn of a design (the paper prototype plus these changes).",
        samples=route_field("samples"),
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


# ---------------------------------------------------------------- analysis requests

#: Sweep maps over the API: at most 200 values per axis and 40,000 cells (a map that size
#: answers within one request; its time is in docs/benchmarks.md, bench_sweep.py), 8 to 72
#: crank angles per design.
SWEEP_MAX_AXIS = 200
SWEEP_MAX_CELLS = 40_000
SWEEP_MIN_SAMPLES, SWEEP_MAX_SAMPLES, SWEEP_DEFAULT_SAMPLES = 8, 72, 36
SWEEP_DEFAULT_COUNT = 41

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


def _from_shared_field() -> Any:
    return (bool, Field(False, strict=True, description=(
        "Start from the default room's design (`GET /api/design`; the presenter's room in "
        "review mode) instead of the paper prototype; not together with `preset`.")))


def _axis_fields(axis: str) -> dict[str, Any]:
    """x_values or (x_min, x_max, nx) for one axis; omitted: the parameter's whole range."""
    n_max = SWEEP_MAX_AXIS
    return {
        f"{axis}_param": (sweep_parameter_type(), Field(description=(
            f"The parameter along {axis} (any numeric design parameter)."))),
        f"{axis}_values": (list[FiniteFloat] | None, Field(
            None, min_length=1, max_length=n_max, description=(
                f"Explicit {axis} values (1 to {n_max}), in the parameter's unit; "
                f"or give {axis}_min, {axis}_max, n{axis}."))),
        f"{axis}_min": (FiniteFloat | None, Field(None, description=(
            "First value (default: the parameter's minimum)."))),
        f"{axis}_max": (FiniteFloat | None, Field(None, description=(
            "Last value (default: the parameter's maximum)."))),
        f"n{axis}": (int | None, Field(None, ge=1, le=n_max, strict=True, description=(
            f"Evenly spaced values from {axis}_min to {axis}_max (1 to {n_max}; default "
            f"{SWEEP_DEFAULT_COUNT})."))),
    }


def sweep_parameter_type() -> Any:
    from ..kinematics.design import numeric_names

    return Literal[numeric_names()]  # type: ignore[valid-type]


@functools.cache
def sweep_request_model() -> type[BaseModel]:
    """A base design (patch on the prototype, a preset or the default room's design) and a grid."""
    return create_model(
        "SweepRequest", __base__=design_patch_model(),
        __doc__=(f"A map of two parameters around a design: at most {SWEEP_MAX_AXIS} values "
                 f"per axis and {SWEEP_MAX_CELLS} cells."),
        from_shared=_from_shared_field(), **_axis_fields("x"), **_axis_fields("y"),
        samples=(int, Field(SWEEP_DEFAULT_SAMPLES, ge=SWEEP_MIN_SAMPLES,
                            le=SWEEP_MAX_SAMPLES, strict=True,
                            description="Crank angles per design in the map.")),
        forces=(bool, Field(False, strict=True, description=(
            "Also map the forces: lift_to_weight, motor_torque_peak_mn_m and "
            "motor_power_mean_mw (about 3x slower)."))))


@functools.cache
def synthesis_request_model() -> type[BaseModel]:
    """A base design and the peak-to-peak flapping it should reach."""
    from ..kinematics.analysis import SYNTHESIS_PARAMETERS

    return create_model(
        "SynthesisRequest", __base__=design_patch_model(),
        __doc__=("Find the rod length (or crank radius) that gives a target peak-to-peak "
                 "flapping; `hinge_angle_deg` among the design fields sets the hinge too."),
        from_shared=_from_shared_field(),
        target_pp_deg=(float, Field(gt=0.0, lt=180.0, allow_inf_nan=False, strict=True,
                                    description=(
            "Target peak-to-peak flapping angle [deg], between 0 and 180."))),
        parameter=(Literal[SYNTHESIS_PARAMETERS], Field(  # type: ignore[valid-type]
            SYNTHESIS_PARAMETERS[0], description="The parameter to change.")),
        apply=(bool, Field(False, strict=True, description=(
            "Make the proposed design the default room's (every browser in that room "
            "updates; the editor only, in review mode)."))))


@functools.cache
def jacobian_request_model() -> type[BaseModel]:
    """A base design and the crank angle to evaluate the serial chain at."""
    return create_model(
        "JacobianRequest", __base__=design_patch_model(),
        __doc__="The serial-chain Jacobian of a design at one crank angle.",
        from_shared=_from_shared_field(), crank_deg=route_field("crank_deg"))


@functools.cache
def lift_synthesis_request_model() -> type[BaseModel]:
    """A base design and the lift-to-weight it should reach."""
    from ..forces.synthesis import LIFT_PARAMETERS

    return create_model(
        "LiftSynthesisRequest", __base__=design_patch_model(),
        __doc__=("Find the crank frequency (or the rod length or crank radius, through the "
                 "flapping amplitude) for which a design lifts a target share of its weight."),
        from_shared=_from_shared_field(),
        target_lift_to_weight=(float, Field(1.0, gt=0.0, lt=1000.0, allow_inf_nan=False,
                                            description="Target lift-to-weight (1 = hover).")),
        parameter=(Literal[LIFT_PARAMETERS], Field(  # type: ignore[valid-type]
            LIFT_PARAMETERS[0], description="The parameter to change.")))
