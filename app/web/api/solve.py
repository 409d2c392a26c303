"""POST /api/solve: one crank turn of any design, without touching the shared one."""

import json
from typing import Annotated

from fastapi import APIRouter, Body, Response

from ...export.report import cycle_to_dict
from ...kinematics import PRESETS, DesignError, solve
from ..errors import design_rejected
from ..schemas import ErrorBody, patch_changes, solve_request_model
from ..share import DEFAULT_PRESET


def build_router() -> APIRouter:
    request_model = solve_request_model()

    def solve_design(request: Annotated[request_model, Body()]) -> Response:  # type: ignore[valid-type]
        """Solve the paper prototype (or `preset`) with the given changes.

        Returns the summary, warnings, joint axes and (unless `arrays` is false) the per-sample
        arrays and body poses of the `Cycle` (`app.export.report.cycle_to_dict`). A rejected design
        is 422 with its reason.
        """
        preset, changes = patch_changes(request)
        try:
            design = PRESETS[preset or DEFAULT_PRESET].replace(**changes)
            cycle = solve(design, request.samples)
        except DesignError as err:
            raise design_rejected(err) from None
        body = json.dumps(cycle_to_dict(cycle, arrays=request.arrays), separators=(",", ":"))
        return Response(body, media_type="application/json")

    router = APIRouter(tags=["designs"])
    router.add_api_route(
        "/solve", solve_design, methods=["POST"], summary="Solve one crank turn",
        responses={200: {"description": "The cycle (app.export.report.cycle_to_dict)"},
                   422: {"model": ErrorBody, "description": "Rejected design or invalid input"}})
    return router
