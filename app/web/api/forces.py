"""POST /api/forces (will it fly? the forces of one crank turn, same body as /api/solve) and
POST /api/forces/synthesize (the crank frequency, rod length or crank radius for a target
lift-to-weight)."""

from typing import Annotated

from fastapi import APIRouter, Body, Depends, Response

from ...export.report import forces_to_dict, json_chunks
from ...forces import solve_forces
from ...forces.synthesis import synthesize_lift
from ...kinematics import DesignError
from ...state import SharedDesign
from ..errors import design_rejected
from ..heavy import HeavyStream, heavy
from ..schemas import ErrorBody, lift_synthesis_request_model, solve_request_model
from .deps import body_design, get_shared

Shared = Annotated[SharedDesign, Depends(get_shared)]


def build_router() -> APIRouter:
    request_model, synthesis_model = solve_request_model(), lift_synthesis_request_model()

    @heavy
    def forces_of_design(request: Annotated[request_model, Body()],  # type: ignore[valid-type]
                         shared: Shared) -> Response:
        """The forces of the paper prototype (or `preset`) with the given changes: the
        per-cycle summary (lift-to-weight, motor torque and power, joint loads, spring hint,
        validity), warnings, mass properties and (unless `arrays` is false) every per-sample
        array and the four joint reactions (`app.export.report.forces_to_dict`). A rejected
        design is 422 with the reason /api/solve gives."""
        design = body_design(request, shared)
        try:
            forces = solve_forces(design, request.samples)
        except DesignError as err:
            raise design_rejected(err) from None
        return HeavyStream(json_chunks(forces_to_dict(forces, arrays=request.arrays)),
                           media_type="application/json")

    def synthesize_lift_of(shared: Shared,
                           body: Annotated[synthesis_model, Body()]) -> dict:  # type: ignore[valid-type]
        """The value of `parameter` that makes the design lift `target_lift_to_weight` times
        its weight (`LiftProposal.as_dict()`): given even outside the lab's range
        (`in_range` false, with a `note`); `design` and the `lift_to_weight` that
        `solve_forces` gives when the proposal runs."""
        design = body_design(body, shared)
        try:
            return synthesize_lift(design, body.target_lift_to_weight, body.parameter).as_dict()
        except DesignError as err:
            raise design_rejected(err) from None

    router = APIRouter(tags=["forces"])
    rejected = {422: {"model": ErrorBody, "description": "Rejected design or invalid input"}}
    router.add_api_route(
        "/forces", forces_of_design, methods=["POST"], summary="Forces of one crank turn",
        responses={200: {"description": "The forces (app.export.report.forces_to_dict)"},
                   429: {"model": ErrorBody, "description": "Too many heavy requests at once"},
                   **rejected})
    router.add_api_route("/forces/synthesize", synthesize_lift_of, methods=["POST"],
                         responses=rejected, summary="Lift synthesis")
    return router
