"""POST /api/solve: one crank turn of any design, without touching the shared one."""

from typing import Annotated

from fastapi import APIRouter, Body, Response

from ...export.report import cycle_json_chunks
from ...kinematics import PRESETS, DesignError, solve
from ..errors import design_rejected
from ..heavy import HeavyStream, heavy
from ..schemas import ErrorBody, patch_changes, solve_request_model
from ..share import DEFAULT_PRESET


def build_router() -> APIRouter:
    request_model = solve_request_model()

    @heavy
    def solve_design(request: Annotated[request_model, Body()]) -> Response:  # type: ignore[valid-type]
        """Solve the paper prototype (or `preset`) with the given changes.

        Returns the summary, warnings, joint axes and (unless `arrays` is false) the per-sample
        arrays and body poses of the `Cycle` (`app.export.report.cycle_to_dict`), streamed. A
        rejected design is 422 with its reason; 429 `busy` when too many heavy requests run.
        """
        preset, changes = patch_changes(request)
        try:
            design = PRESETS[preset or DEFAULT_PRESET].replace(**changes)
            cycle = solve(design, request.samples)
        except DesignError as err:
            raise design_rejected(err) from None
        return HeavyStream(cycle_json_chunks(cycle, arrays=request.arrays),
                           media_type="application/json")

    router = APIRouter(tags=["designs"])
    router.add_api_route(
        "/solve", solve_design, methods=["POST"], summary="Solve one crank turn",
        responses={200: {"description": "The cycle (app.export.report.cycle_to_dict)",
                         "content": {"application/json": {}}},
                   422: {"model": ErrorBody, "description": "Rejected design or invalid input"},
                   429: {"model": ErrorBody, "description": "Too many heavy requests at once"}})
    return router
