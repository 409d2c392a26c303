"""Query strings read by the same pydantic models as JSON bodies, with ASCII numbers only.

    model = export_query_model("samples")          # DesignPatch + the route's own fields
    values = parse_query(model, request.query_params.multi_items())

A query's text becomes what a JSON body would hold, field by field: a number field takes
plain ASCII decimal text (`12`, `-0.5`, `1e3`; not `1_2`, `١٢`, `NaN`, `inf`, `0x10` or
spaces), a whole-number field ASCII digits only, a yes/no field `true` or `false`, a choice
its exact name. Anything else stays text, and the model refuses it with the sentence it gives
a JSON body (`errors.validation_sentence`). A name given twice is refused too.
"""

from __future__ import annotations

import functools
import re
import types
from collections.abc import Callable, Iterable
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from fastapi import Request
from pydantic import BaseModel, ValidationError, create_model

from ..kinematics import DesignError
from .errors import design_rejected, validation_sentence

NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
INTEGER = re.compile(r"[+-]?[0-9]+")
MAX_INTEGER_DIGITS = 30     # far beyond any bound, far below Python's int-parsing limit


def ascii_number(text: str) -> float | str:
    """`text` as a float when it is a plain ASCII decimal number, else unchanged."""
    return float(text) if NUMBER.fullmatch(text) else text


def ascii_integer(text: str) -> int | str:
    """`text` as an int when it is plain ASCII digits (with a sign), else unchanged."""
    if INTEGER.fullmatch(text) and len(text) <= MAX_INTEGER_DIGITS:
        return int(text)
    return text


def typed(text: str, annotation: Any) -> Any:
    """A query value as the JSON value a field of type `annotation` takes (or the text)."""
    kinds = _kinds(annotation)
    for kind in kinds:
        if isinstance(kind, tuple):      # a Literal's choices
            match = next((c for c in kind if str(c) == text), None)
            if match is not None:
                return match
    if bool in kinds and text in ("true", "false"):
        return text == "true"
    if int in kinds:
        value = ascii_integer(text)
        if not isinstance(value, str):
            return value
    if float in kinds:
        return ascii_number(text)
    return text


def _kinds(annotation: Any) -> list[Any]:
    """The scalar types a field accepts: float, int, bool, or a Literal's choices (a tuple)."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _kinds(get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        return [k for arg in get_args(annotation) for k in _kinds(arg)]
    if origin is Literal:
        return [get_args(annotation)]
    return [annotation]


def query_values(model: type[BaseModel], pairs: Iterable[tuple[str, str]],
                 ignore: Iterable[str] = ()) -> dict[str, Any]:
    """The query's (name, text) pairs as the values a JSON body of `model` would hold.

    Raises:
        DesignError: `invalid-parameter` for a name given twice.
    """
    fields, skipped = model.model_fields, set(ignore)
    values: dict[str, Any] = {}
    for name, text in pairs:
        if name in skipped:
            continue
        if name in values:
            raise DesignError("invalid-parameter", f"{name} is given twice in the query.", name)
        values[name] = typed(text, fields[name].annotation) if name in fields else text
    return values


def parse_query(model: type[BaseModel], pairs: Iterable[tuple[str, str]],
                ignore: Iterable[str] = ()) -> BaseModel:
    """The query validated by `model`, as a JSON body would be.

    Raises:
        DesignError: `invalid-parameter` with the model's sentence for the first bad field.
    """
    try:
        return model.model_validate(query_values(model, pairs, ignore))
    except ValidationError as err:
        body = validation_sentence(err.errors()[0])
        raise DesignError("invalid-parameter", body["message"], body["parameter"]) from None


def query_dependency(model: type[BaseModel]) -> Callable[[Request], BaseModel]:
    """A route dependency: the request's query parsed by `model` (422 with a reason if not).
    Document the route's query with `openapi_extra={"parameters": query_parameters(model)}`."""
    def parsed_query(request: Request) -> BaseModel:
        try:
            return parse_query(model, request.query_params.multi_items())
        except DesignError as err:
            raise design_rejected(err) from None
    return parsed_query


def query_parameters(model: type[BaseModel]) -> list[dict[str, Any]]:
    """OpenAPI `parameters` (in: query) for every field of `model`, for routes that read
    their query with `parse_query` (FastAPI cannot see those)."""
    schema = model.model_json_schema()
    return [{"name": name, "in": "query", "required": name in schema.get("required", ()),
             "description": prop.get("description", ""),
             "schema": {k: v for k, v in prop.items() if k not in ("description", "title")}}
            for name, prop in schema["properties"].items()]


@functools.cache
def export_query_model(*route_fields: str) -> type[BaseModel]:
    """DesignPatch plus some of the route fields (`samples`, `crank_deg`, `seconds`)."""
    from .schemas import design_patch_model, route_field

    return create_model(f"Query_{'_'.join(route_fields) or 'design'}",
                        __base__=design_patch_model(),
                        **{name: route_field(name) for name in route_fields})
