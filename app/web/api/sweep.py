"""POST /api/sweep (a map now) and POST /api/sweeps + GET /api/sweeps/{id} (a map as a
background job with progress): peak-to-peak flapping, max wing-tip speed and the rejection
reason over a grid of two parameters, by `app.kinematics.sweep.sweep`; with `"forces": true`
also lift-to-weight, peak motor torque and mean motor power, by `app.forces.sweep.force_sweep`.
"""

import json
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Body, Depends, HTTPException, Response
from pydantic import BaseModel

from ...forces.sweep import force_sweep
from ...kinematics import Design
from ...kinematics.design import parameter_range
from ...kinematics.sweep import SweepMap, sweep
from ...state import SharedDesign
from ..errors import bad_parameter, error_body
from ..jobs import MAX_ACTIVE, MAX_JOBS, MAX_RUNNING, BusyError, SweepService
from ..schemas import (
    SWEEP_DEFAULT_COUNT,
    SWEEP_MAX_AXIS,
    SWEEP_MAX_CELLS,
    ErrorBody,
    sweep_request_model,
)
from .deps import body_design, get_shared, get_sweeps

Shared = Annotated[SharedDesign, Depends(get_shared)]
Sweeps = Annotated[SweepService, Depends(get_sweeps)]


def axis(body: BaseModel, name: str) -> np.ndarray:
    """The values of axis `name` ("x" or "y"): explicit, or evenly spaced (default: the
    parameter's whole range, 41 values)."""
    values = getattr(body, f"{name}_values")
    lo, hi, count = (getattr(body, f"{name}_min"), getattr(body, f"{name}_max"),
                     getattr(body, f"n{name}"))
    if values is not None:
        if (lo, hi, count) != (None, None, None):
            raise bad_parameter(f"{name}_values", f"Give either {name}_values or {name}_min, "
                                f"{name}_max, n{name}, not both.")
        return np.asarray(values, dtype=float)
    rng = parameter_range(getattr(body, f"{name}_param"))
    lo, hi = rng.min if lo is None else lo, rng.max if hi is None else hi
    count = SWEEP_DEFAULT_COUNT if count is None else count
    if count > 1 and not lo < hi:
        raise bad_parameter(f"{name}_max", f"{name}_max must be larger than {name}_min.")
    return np.linspace(lo, hi, count)


def plan(body: BaseModel, shared: SharedDesign) -> tuple[Design, np.ndarray, np.ndarray]:
    """The base design and both axes of a sweep request, checked against the bounds."""
    if body.x_param == body.y_param:
        raise bad_parameter("y_param", "Pick two different parameters to sweep.")
    design, xs, ys = body_design(body, shared), axis(body, "x"), axis(body, "y")
    if xs.size * ys.size > SWEEP_MAX_CELLS:
        raise bad_parameter("ny", f"A map of {xs.size} x {ys.size} cells is too large: at "
                            f"most {SWEEP_MAX_CELLS} cells.")
    return design, xs, ys


def marker(design: Design, x_param: str, y_param: str) -> dict:
    """Where the base design sits on the map."""
    return {"marker": {"x": getattr(design, x_param), "y": getattr(design, y_param)}}


def map_dict(result: SweepMap) -> dict:
    return result.as_dict()


def compute(body: BaseModel, design: Design, xs: np.ndarray, ys: np.ndarray):
    """The map function of a request: `progress -> SweepMap` (a `ForceMap` with forces)."""
    run = force_sweep if body.forces else sweep
    return lambda progress: run(design, body.x_param, xs, body.y_param, ys, body.samples,
                                progress)


def json_response(body: dict) -> Response:
    return Response(json.dumps(body, separators=(",", ":")), media_type="application/json")


def busy(err: BusyError) -> HTTPException:
    return HTTPException(429, detail=error_body("busy", str(err)))


def build_router() -> APIRouter:
    request_model = sweep_request_model()

    def sweep_now(body: Annotated[request_model, Body()], shared: Shared,  # type: ignore[valid-type]
                  sweeps: Sweeps) -> Response:
        """Compute the map now and return it (`SweepMap.as_dict()`) with the base design's
        `marker` {x, y}. Rejected cells are null in the number maps, with their `reason`."""
        design, xs, ys = plan(body, shared)
        try:
            result = sweeps.run(compute(body, design, xs, ys))
        except BusyError as err:
            raise busy(err) from None
        return json_response({**map_dict(result), **marker(design, body.x_param,
                                                             body.y_param)})

    def start_sweep(body: Annotated[request_model, Body()], shared: Shared,  # type: ignore[valid-type]
                    sweeps: Sweeps) -> dict:
        """Start the map in the background; poll GET /api/sweeps/{id} for its progress."""
        design, xs, ys = plan(body, shared)
        try:
            job = sweeps.submit(compute(body, design, xs, ys), total=xs.size * ys.size,
                                extra=marker(design, body.x_param, body.y_param))
        except BusyError as err:
            raise busy(err) from None
        return job.as_dict(map_dict)

    def sweep_job(job_id: str, sweeps: Sweeps) -> Response:
        """A job's `state` (queued, running, done, failed, cancelled), `done` of `total`
        cells, and once done its `result` (as POST /api/sweep returns it)."""
        job = sweeps.get(job_id)
        if job is None:
            raise HTTPException(404, detail=error_body(
                "not-found", f"No sweep job {job_id!r} (jobs are kept until {MAX_JOBS} newer "
                "ones have started).", "job_id"))
        return json_response(job.as_dict(map_dict))

    router = APIRouter(tags=["analysis"])
    errors = {422: {"model": ErrorBody, "description": "Invalid grid or rejected base design"},
              429: {"model": ErrorBody, "description": "Too many sweeps at once"}}
    router.add_api_route(
        "/sweep", sweep_now, methods=["POST"], responses=errors, summary="Sweep map, now",
        description=(sweep_now.__doc__ or "") + f" At most {MAX_RUNNING} maps are computed "
        f"at once; up to {SWEEP_MAX_AXIS} values per axis and {SWEEP_MAX_CELLS} cells.")
    router.add_api_route(
        "/sweeps", start_sweep, methods=["POST"], responses=errors,
        summary="Sweep map as a background job", description=(start_sweep.__doc__ or "")
        + f" At most {MAX_ACTIVE} jobs queued or running; the last {MAX_JOBS} are kept.")
    router.add_api_route(
        "/sweeps/{job_id}", sweep_job, methods=["GET"], summary="A sweep job's progress",
        responses={404: {"model": ErrorBody, "description": "Unknown job"}})
    return router
