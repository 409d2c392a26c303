"""Dependencies shared by the routers: the shared design, the recorder, the sweep service,
the design a request names."""

from __future__ import annotations

from fastapi import Request
from pydantic import BaseModel

from ...export.files import TurnRecorder
from ...kinematics import PRESETS, Design, DesignError
from ...state import SharedDesign
from ..errors import bad_parameter, design_rejected
from ..jobs import SweepService
from ..schemas import patch_changes
from ..share import DEFAULT_PRESET


def get_shared(request: Request) -> SharedDesign:
    """The one design every browser and the API see (set by `create_app`)."""
    return request.app.state.shared


def get_recorder(request: Request) -> TurnRecorder:
    return request.app.state.recorder


def query_design(query: BaseModel, shared: SharedDesign) -> Design:
    """The design a GET's parsed query names (`preset`, `from_shared` and changes, read as
    `body_design` reads a body), else the shared design.

    Raises:
        HTTPException: 422 for a design the core rejects.
    """
    preset, changes = patch_changes(query)
    return shared.design if preset is None and not changes else body_design(query, shared)


def body_design(body: BaseModel, shared: SharedDesign) -> Design:
    """The design a request body names: the paper prototype, `preset` or (with `from_shared`)
    the shared design, with the body's design fields on top.

    Raises:
        HTTPException: 422 for `preset` together with `from_shared`, or a rejected design.
    """
    preset, changes = patch_changes(body)
    from_shared = bool(getattr(body, "from_shared", False))
    if preset and from_shared:
        raise bad_parameter("from_shared", "Give either preset or from_shared, not both.")
    base = shared.design if from_shared else PRESETS[preset or DEFAULT_PRESET]
    try:
        return base.replace(**changes) if changes else base
    except DesignError as err:
        raise design_rejected(err) from None


def get_sweeps(request: Request) -> SweepService:
    return request.app.state.sweeps
