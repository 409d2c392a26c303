"""GET /api/export/...: the cycle as CSV / JSON, the posed mechanism as STL / GLB, one animated
turn as an offline HTML page.

Each export is of the shared design, or of the design named in the query the way a share link
names it (`?preset=paper-prototype&crank_radius_mm=2`): query and share link are one format,
read by the same schema as a JSON body (`app.web.query`). Every export runs in the heavy pool
(`app.web.heavy`: 429 `busy` when it is full); CSV and JSON are streamed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, TypeVar

from fastapi import APIRouter, Depends, Response
from pydantic import BaseModel

from ...export.files import mechanism_glb, mechanism_stl
from ...export.names import export_filename
from ...export.report import cycle_csv_chunks, cycle_json_chunks
from ...forces import forces_of
from ...kinematics import Design, DesignError, solve
from ...rooms import Room
from ...turn_recorder import TurnRecorder
from ..errors import design_rejected
from ..heavy import HeavyStream, heavy
from ..query import export_query_model, query_dependency, query_parameters
from ..schemas import ErrorBody
from .deps import get_recorder, get_shared, query_design

T = TypeVar("T")
DESIGN_NOTE = (" Add `preset` and design parameters to the query (as in a share link) to export "
               "that design; without them the default room's design is exported.")
CycleQuery = export_query_model("samples")
PoseQuery = export_query_model("crank_deg")
TurnQuery = export_query_model("seconds")
Shared = Annotated[Room, Depends(get_shared)]
CycleArgs = Annotated[BaseModel, Depends(query_dependency(CycleQuery))]
PoseArgs = Annotated[BaseModel, Depends(query_dependency(PoseQuery))]
TurnArgs = Annotated[BaseModel, Depends(query_dependency(TurnQuery))]


def _attachment(body: bytes | str, media_type: str, filename: str) -> Response:
    return Response(body, media_type=media_type, headers=_download(filename))


def _download(filename: str) -> dict[str, str]:
    return {"Content-Disposition": f'attachment; filename="{filename}"'}


def _rejected(build: Callable[[], T]) -> T:
    """`build()`, a design the core rejects as a 422."""
    try:
        return build()
    except DesignError as err:
        raise design_rejected(err) from None


@heavy
def export_csv(query: CycleArgs, shared: Shared) -> Response:
    """The cycle's arrays, one row per sample (`app.export.report.cycle_csv`), streamed."""
    design = query_design(query, shared)
    cycle = _rejected(lambda: solve(design, query.samples))
    return HeavyStream((piece.encode() for piece in cycle_csv_chunks(cycle)),
                       "text/csv; charset=utf-8", _download(export_filename("csv", design)))


@heavy
def export_json(query: CycleArgs, shared: Shared) -> Response:
    """The whole cycle as JSON (`app.export.report.cycle_json`: what POST /api/solve returns,
    with the forces as "forces"), streamed."""
    design = query_design(query, shared)
    cycle = _rejected(lambda: solve(design, query.samples))
    return HeavyStream(cycle_json_chunks(cycle, forces=forces_of(cycle)),
                       "application/json", _download(export_filename("json", design)))


@heavy
def export_stl(query: PoseArgs, shared: Shared) -> Response:
    """ASCII STL in mm, one named `solid` per part, posed at `crank_deg` (0.1 deg steps)."""
    return _mechanism(mechanism_stl, query, shared, "model/stl", "stl")


@heavy
def export_glb(query: PoseArgs, shared: Shared) -> Response:
    """Binary glTF in metres, one named node per part, posed at `crank_deg` (0.1 deg steps)."""
    return _mechanism(mechanism_glb, query, shared, "model/gltf-binary", "glb")


def _mechanism(build: Callable[[Design, float], bytes], query: BaseModel,
               shared: Room, media_type: str, ext: str) -> Response:
    """The mechanism file from `build(design, crank_deg)`, or 422 if the design is rejected."""
    design = query_design(query, shared)
    data = _rejected(lambda: build(design, query.crank_deg))
    return _attachment(data, media_type, export_filename(ext, design, query.crank_deg))


@heavy
def export_html(query: TurnArgs, shared: Shared,
                recorder: Annotated[TurnRecorder, Depends(get_recorder)]) -> Response:
    """One turn as a self-contained HTML page (viser's player, 30 frames/s, `seconds` long)
    that plays from file:// with no server."""
    design = query_design(query, shared)
    page = _rejected(lambda: recorder.html(design, query.seconds, fps=30))
    return _attachment(page, "text/html; charset=utf-8", export_filename("html", design))


ROUTES = (("/export/cycle.csv", export_csv, CycleQuery, "Cycle as CSV"),
          ("/export/cycle.json", export_json, CycleQuery, "Cycle as JSON"),
          ("/export/mechanism.stl", export_stl, PoseQuery, "Posed mechanism as STL"),
          ("/export/mechanism.glb", export_glb, PoseQuery, "Posed mechanism as GLB"),
          ("/export/cycle.html", export_html, TurnQuery, "Animated turn as offline HTML"))


def build_router() -> APIRouter:
    router = APIRouter(tags=["exports"])
    errors = {422: {"model": ErrorBody, "description": "Rejected design or invalid query"},
              429: {"model": ErrorBody, "description": "Too many heavy requests at once"}}
    for path, handler, model, summary in ROUTES:
        router.add_api_route(path, handler, methods=["GET"], summary=summary,
                             description=(handler.__doc__ or "") + DESIGN_NOTE,
                             response_class=Response, responses=errors,
                             openapi_extra={"parameters": query_parameters(model)})
    return router
