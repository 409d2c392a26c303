"""GET /api/export/...: the cycle as CSV / JSON, the posed mechanism as STL / GLB, one animated
turn as an offline HTML page.

Each export is of the shared design, or of the design named in the query the way a share link
names it (`?preset=paper-prototype&crank_radius_mm=2`): query and share link are one format.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request, Response

from ...export.files import TurnRecorder, mechanism_glb, mechanism_stl
from ...export.names import export_filename
from ...export.report import cycle_csv, cycle_json
from ...kinematics import Design, DesignError, solve
from ..errors import design_rejected
from ..schemas import API_MAX_SAMPLES, API_MIN_SAMPLES, DEFAULT_SAMPLES
from .deps import get_recorder, query_design

DESIGN_NOTE = (" Add `preset` and design parameters to the query (as in a share link) to export "
               "that design; without them the shared design is exported.")
Samples = Annotated[int, Query(ge=API_MIN_SAMPLES, le=API_MAX_SAMPLES,
                               description="Crank angles in one turn.")]
CrankDeg = Annotated[float, Query(ge=0.0, le=360.0, allow_inf_nan=False,
                                  description="Crank angle of the pose, deg (0.1 deg steps).")]


def _design(names: tuple[str, ...]):
    def dependency(request: Request) -> Design:
        return query_design(request, names)
    return dependency


def _attachment(body: bytes | str, media_type: str, filename: str) -> Response:
    return Response(body, media_type=media_type,
                    headers={"Content-Disposition": f'attachment; filename="{filename}"'})


def _cycle(design: Design, samples: int):
    try:
        return solve(design, samples)
    except DesignError as err:
        raise design_rejected(err) from None


def export_csv(design: Annotated[Design, Depends(_design(("samples",)))],
               samples: Samples = DEFAULT_SAMPLES) -> Response:
    """The cycle's arrays, one row per sample (`app.export.report.cycle_csv`)."""
    return _attachment(cycle_csv(_cycle(design, samples)), "text/csv",
                       export_filename("csv", design))


def export_json(design: Annotated[Design, Depends(_design(("samples",)))],
                samples: Samples = DEFAULT_SAMPLES) -> Response:
    """The whole cycle as JSON (`app.export.report.cycle_json`, as POST /api/solve returns it)."""
    return _attachment(cycle_json(_cycle(design, samples)), "application/json",
                       export_filename("json", design))


def export_stl(design: Annotated[Design, Depends(_design(("crank_deg",)))],
               crank_deg: CrankDeg = 0.0) -> Response:
    """ASCII STL in mm, one named `solid` per part, posed at `crank_deg`."""
    return _mechanism(mechanism_stl, design, crank_deg, "model/stl", "stl")


def export_glb(design: Annotated[Design, Depends(_design(("crank_deg",)))],
               crank_deg: CrankDeg = 0.0) -> Response:
    """Binary glTF in metres, one named node per part, posed at `crank_deg`."""
    return _mechanism(mechanism_glb, design, crank_deg, "model/gltf-binary", "glb")


def _mechanism(build, design: Design, crank_deg: float, media_type: str, ext: str
               ) -> Response:
    """The mechanism file from `build(design, crank_deg)`, or 422 if the design is rejected."""
    try:
        data = build(design, crank_deg)
    except DesignError as err:
        raise design_rejected(err) from None
    return _attachment(data, media_type, export_filename(ext, design, crank_deg))


def export_html(design: Annotated[Design, Depends(_design(("seconds",)))],
                recorder: Annotated[TurnRecorder, Depends(get_recorder)],
                seconds: Annotated[float, Query(ge=0.5, le=8.0, allow_inf_nan=False,
                                                description="Length of the slowed turn, s.")
                                   ] = 2.0) -> Response:
    """One turn as a self-contained HTML page (viser's player, 30 frames/s) that plays from
    file:// with no server."""
    try:
        page = recorder.html(design, seconds, fps=30)
    except DesignError as err:
        raise design_rejected(err) from None
    return _attachment(page, "text/html; charset=utf-8", export_filename("html", design))


ROUTES = (("/export/cycle.csv", export_csv, "Cycle as CSV"),
          ("/export/cycle.json", export_json, "Cycle as JSON"),
          ("/export/mechanism.stl", export_stl, "Posed mechanism as STL"),
          ("/export/mechanism.glb", export_glb, "Posed mechanism as GLB"),
          ("/export/cycle.html", export_html, "Animated turn as offline HTML"))


def build_router() -> APIRouter:
    router = APIRouter(tags=["exports"])
    for path, handler, summary in ROUTES:
        router.add_api_route(path, handler, methods=["GET"], summary=summary,
                             description=(handler.__doc__ or "") + DESIGN_NOTE,
                             response_class=Response)
    return router
