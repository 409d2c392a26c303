"""POST /api/synthesize (the rod length or crank radius for a target flapping amplitude,
optionally applied to the shared design) and GET / POST /api/jacobian (the serial chain's
Jacobian, velocity ratio, manipulability and slide conditioning at one crank angle)."""

import math
from typing import Annotated

from fastapi import APIRouter, Body, Depends, Request
from pydantic import BaseModel

from ...kinematics import Design, DesignError
from ...kinematics.analysis import jacobian_at, synthesize
from ...rooms import Room
from ..errors import design_rejected
from ..query import query_dependency, query_parameters
from ..review import read_only, request_is_editor
from ..schemas import ErrorBody, jacobian_request_model, synthesis_request_model
from .deps import body_design, get_shared, query_design

Shared = Annotated[Room, Depends(get_shared)]


def jacobian_dict(report) -> dict:
    """`JacobianReport.as_dict()` with an infinite condition number (a jam) as null."""
    out = report.as_dict()
    if not math.isfinite(out["slide_condition"]):
        out["slide_condition"] = None
    return out


def jacobian_report(design: Design, crank_deg: float) -> dict:
    """`jacobian_dict` of a design at a crank angle, a rejected design as a 422."""
    try:
        return jacobian_dict(jacobian_at(design, crank_deg))
    except DesignError as err:
        raise design_rejected(err) from None


def build_router() -> APIRouter:
    synthesis_model, jacobian_model = synthesis_request_model(), jacobian_request_model()
    JacobianQuery = Annotated[BaseModel, Depends(query_dependency(jacobian_model))]

    def synthesize_design(request: Request, shared: Shared,
                          body: Annotated[synthesis_model, Body()]) -> dict:  # type: ignore[valid-type]
        """The proposal (`Proposal.as_dict()`: parameter, value, method, the flapping `solve`
        gives, the whole design) and whether it was `applied`. With `apply`, the proposed
        design becomes the default room's, so every browser in that room updates (403
        `read-only` for a non-editor in review mode); `generation` is then that room's new
        design number."""
        if body.apply and not request_is_editor(request):
            raise read_only()
        design = body_design(body, shared)
        try:
            proposal = synthesize(design, body.target_pp_deg, body.parameter)
            snap = shared.propose(proposal.design, source="synthesis") if body.apply else None
        except DesignError as err:
            raise design_rejected(err) from None
        return {**proposal.as_dict(), "applied": snap is not None,
                "generation": snap.generation if snap else shared.snapshot.generation}

    def jacobian_of_query(shared: Shared, query: JacobianQuery) -> dict:
        """The Jacobian report at `crank_deg` of the default room's design, or of the design the
        query names (the fields of the POST body, as query parameters: `preset` or
        `from_shared`, and design parameters)."""
        return jacobian_report(query_design(query, shared), query.crank_deg)

    def jacobian_of_design(shared: Shared,
                           body: Annotated[jacobian_model, Body()]) -> dict:  # type: ignore[valid-type]
        """The Jacobian report of the design in the body (prototype, preset or the default
        room's design, plus changes) at `crank_deg`."""
        return jacobian_report(body_design(body, shared), body.crank_deg)

    router = APIRouter(tags=["analysis"])
    rejected = {422: {"model": ErrorBody, "description": "Rejected design or invalid input"}}
    router.add_api_route(
        "/synthesize", synthesize_design, methods=["POST"], summary="Amplitude synthesis",
        responses={**rejected, 403: {"model": ErrorBody, "description": "Read-only (review)"}})
    router.add_api_route("/jacobian", jacobian_of_query, methods=["GET"], responses=rejected,
                         summary="Jacobian of the shared (or a named) design",
                         openapi_extra={"parameters": query_parameters(jacobian_model)})
    router.add_api_route("/jacobian", jacobian_of_design, methods=["POST"], responses=rejected,
                         summary="Jacobian of a given design")
    return router
