"""POST /api/synthesize (the rod length or crank radius for a target flapping amplitude,
optionally applied to the shared design) and GET / POST /api/jacobian (the serial chain's
Jacobian, velocity ratio, manipulability and slide conditioning at one crank angle)."""

import math
from typing import Annotated

from fastapi import APIRouter, Body, Depends, Query, Request

from ...kinematics import DesignError
from ...kinematics.analysis import jacobian_at, synthesize
from ...state import SharedDesign
from ..errors import design_rejected
from ..review import read_only, request_is_editor
from ..schemas import ErrorBody, jacobian_request_model, synthesis_request_model
from .deps import body_design, get_shared

Shared = Annotated[SharedDesign, Depends(get_shared)]
CrankDeg = Annotated[float, Query(ge=0.0, le=360.0, allow_inf_nan=False,
                                  description="Crank angle [deg], 0 to 360.")]


def jacobian_dict(report) -> dict:
    """`JacobianReport.as_dict()` with an infinite condition number (a jam) as null."""
    out = report.as_dict()
    if not math.isfinite(out["slide_condition"]):
        out["slide_condition"] = None
    return out


def jacobian_of_shared(shared: Shared, crank_deg: CrankDeg = 0.0) -> dict:
    """The Jacobian report of the shared design at `crank_deg`."""
    try:
        return jacobian_dict(jacobian_at(shared.design, crank_deg))
    except DesignError as err:
        raise design_rejected(err) from None


def build_router() -> APIRouter:
    synthesis_model, jacobian_model = synthesis_request_model(), jacobian_request_model()

    def synthesize_design(request: Request, shared: Shared,
                          body: Annotated[synthesis_model, Body()]) -> dict:  # type: ignore[valid-type]
        """The proposal (`Proposal.as_dict()`: parameter, value, method, the flapping `solve`
        gives, the whole design) and whether it was `applied`. With `apply`, the proposed
        design goes through the shared design, so every browser updates (403 `read-only` for
        a non-editor in review mode); `generation` is then the shared design's new number."""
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

    def jacobian_of_design(shared: Shared,
                           body: Annotated[jacobian_model, Body()]) -> dict:  # type: ignore[valid-type]
        """The Jacobian report of the design in the body (prototype, preset or shared design
        plus changes) at `crank_deg`."""
        design = body_design(body, shared)
        try:
            return jacobian_dict(jacobian_at(design, body.crank_deg))
        except DesignError as err:
            raise design_rejected(err) from None

    router = APIRouter(tags=["analysis"])
    rejected = {422: {"model": ErrorBody, "description": "Rejected design or invalid input"}}
    router.add_api_route(
        "/synthesize", synthesize_design, methods=["POST"], summary="Amplitude synthesis",
        responses={**rejected, 403: {"model": ErrorBody, "description": "Read-only (review)"}})
    router.add_api_route("/jacobian", jacobian_of_shared, methods=["GET"], responses=rejected,
                         summary="Jacobian of the shared design")
    router.add_api_route("/jacobian", jacobian_of_design, methods=["POST"], responses=rejected,
                         summary="Jacobian of a given design")
    return router
