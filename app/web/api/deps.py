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
from ..share import DEFAULT_PRESET, design_from_query


def get_shared(request: Request) -> SharedDesign:
    """The one design every browser and the API see (set by `create_app`)."""
    return request.app.state.shared


def get_recorder(request: Request) -> TurnRecorder:
    return request.app.state.recorder


def query_design(request: Request, route_params: tuple[str, ...] = ()) -> Design:
    """The design a GET names in its query (`preset` + changes), else the shared design.

    Raises:
        HTTPException: 422 with the reason when the query names an invalid design.
    """
    if not any(k not in route_params for k in request.query_params):
        return get_shared(request).design
    try:
        return design_from_query(request.query_params.multi_items(), ignore=route_params)
    except DesignError as err:
        raise design_rejected(err) from None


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
