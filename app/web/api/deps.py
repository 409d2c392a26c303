"""Dependencies shared by the routers: the shared design, the recorder, the request's design."""

from __future__ import annotations

from fastapi import Request

from ...kinematics import Design, DesignError
from ...state import SharedDesign
from ..errors import design_rejected
from ..exports import TurnRecorder
from ..share import design_from_query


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
