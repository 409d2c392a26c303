"""POST /api/compare (the five mechanisms sized to one target peak-to-peak, one row each) and
GET /api/export/compare.csv, /api/export/compare.json (the same table as a download).

The table is `app.comparison.table.compare(target)`; every route runs in the heavy pool
(`app.web.heavy`: 429 `busy` when it is full). A target outside 1-120 deg is 422
`invalid-parameter` naming `target_pp_deg`.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Body, Query, Response
from pydantic import BaseModel, ConfigDict, Field

from ...comparison.table import compare
from ...kinematics.mechanisms.sizing import PROTOTYPE_PP_DEG, TARGET_RANGE_DEG
from ..heavy import heavy
from ..schemas import ErrorBody

LO, HI = TARGET_RANGE_DEG
TARGET_DOC = (f"Target peak-to-peak flapping, deg ({LO:g} to {HI:g}; default the prototype's "
              f"{PROTOTYPE_PP_DEG:.2f})")


class CompareRequest(BaseModel):
    """Which amplitude to size every mechanism to."""

    model_config = ConfigDict(extra="forbid")
    target_pp_deg: float = Field(PROTOTYPE_PP_DEG, ge=LO, le=HI, allow_inf_nan=False,
                                 description=TARGET_DOC)


Target = Annotated[float, Query(ge=LO, le=HI, allow_inf_nan=False, description=TARGET_DOC)]


@heavy
def compare_mechanisms(body: Annotated[CompareRequest, Body()]) -> dict:
    """Every mechanism (R-C-C-C, four-bar, Scotch yoke, slider-crank, slotted lever) sized to
    `target_pp_deg` by one dimension, the same wing, drive and materials: `{"target_pp_deg",
    "mechanisms": [one row each], "lesson": [sentences]}` (the columns:
    `app.comparison.table.COLUMNS`)."""
    return compare(body.target_pp_deg).as_dict()


@heavy
def export_compare_csv(target_pp_deg: Target = PROTOTYPE_PP_DEG) -> Response:
    """The comparison table as CSV, one row per mechanism (the rows /api/compare gives)."""
    return Response(compare(target_pp_deg).csv(), media_type="text/csv", headers=_download(
        f"flaplab-compare-{target_pp_deg:.2f}deg.csv"))


@heavy
def export_compare_json(target_pp_deg: Target = PROTOTYPE_PP_DEG) -> Response:
    """The comparison as a JSON file (the body /api/compare answers)."""
    import json

    return Response(json.dumps(compare(target_pp_deg).as_dict(), indent=1),
                    media_type="application/json",
                    headers=_download(f"flaplab-compare-{target_pp_deg:.2f}deg.json"))


def _download(filename: str) -> dict[str, str]:
    return {"Content-Disposition": f'attachment; filename="{filename}"'}


def build_router() -> APIRouter:
    router = APIRouter(tags=["compare"])
    errors = {422: {"model": ErrorBody, "description": "Target out of range"},
              429: {"model": ErrorBody, "description": "Too many heavy requests at once"}}
    router.add_api_route("/compare", compare_mechanisms, methods=["POST"], responses=errors,
                         summary="The mechanisms compared at one amplitude")
    router.add_api_route("/export/compare.csv", export_compare_csv, methods=["GET"],
                         responses=errors, summary="The comparison table as CSV")
    router.add_api_route("/export/compare.json", export_compare_json, methods=["GET"],
                         responses=errors, summary="The comparison table as JSON")
    return router
