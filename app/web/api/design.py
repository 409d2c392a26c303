"""GET and PUT /api/design: the one shared design every open browser shows.

(No `from __future__ import annotations` here: FastAPI must see the generated model class in
the handler's signature, which is built inside `build_router`.)
"""

from typing import Annotated

from fastapi import APIRouter, Body, Depends
from pydantic import BaseModel

from ...kinematics import PRESETS, DesignError
from ...state import SharedDesign, Snapshot
from ..errors import design_rejected
from ..review import require_editor
from ..schemas import ErrorBody, design_model, design_patch_model, patch_changes
from ..share import share_path
from .deps import get_shared

Shared = Annotated[SharedDesign, Depends(get_shared)]


def snapshot_dict(snap: Snapshot) -> dict:
    """The shared state as JSON: generation, design, summary, warnings, failures (what a
    design shown failing in the viewer fails; empty when accepted) and the share path."""
    cycle = snap.cycle
    return {"generation": snap.generation, "source": snap.source,
            "design": snap.design.as_dict(), "summary": cycle.summary.as_dict(),
            "warnings": [w.as_dict() for w in cycle.warnings],
            "failures": [e.as_dict() for e in getattr(cycle, "failures", ())],
            "share_path": share_path(snap.design)}


def get_design(shared: Shared) -> dict:
    """The shared design (its `design` object can be sent back to PUT as it is)."""
    return snapshot_dict(shared.snapshot)


def build_router() -> APIRouter:
    patch_model = design_patch_model()

    def put_design(shared: Shared, patch: Annotated[patch_model, Body()]) -> dict:  # type: ignore[valid-type]
        """Change the shared design: every open browser updates.

        The body holds any subset of the parameters; the others keep their current values,
        or those of `preset` when one is named. A rejected design changes nothing (422).
        In review mode only the editor may (403 `read-only` otherwise).
        """
        preset, changes = patch_changes(patch)
        base = PRESETS[preset] if preset else shared.design
        try:
            snap = shared.propose(base.replace(**changes) if changes else base, source="api")
        except DesignError as err:
            raise design_rejected(err) from None
        return snapshot_dict(snap)

    router = APIRouter(tags=["designs"])
    errors = {422: {"model": ErrorBody, "description": "Rejected design or invalid input"},
              403: {"model": ErrorBody, "description": "Read-only (review mode)"}}
    router.add_api_route("/design", get_design, methods=["GET"], summary="The shared design",
                         response_model=None)
    router.add_api_route("/design", put_design, methods=["PUT"], responses=errors,
                         summary="Change the shared design",
                         dependencies=[Depends(require_editor)])
    router.add_api_route("/schema/design", design_schema, methods=["GET"],
                         summary="JSON schema of a design (bounds, units, help)")
    return router


def design_schema() -> dict:
    """The JSON schema of a complete design: each field's bounds, unit, step, group and help."""
    model: type[BaseModel] = design_model()
    return model.model_json_schema()
