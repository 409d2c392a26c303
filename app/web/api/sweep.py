"""POST /api/sweep (a map now) and POST /api/sweeps + GET /api/sweeps/{id} (a map as a
background job with progress): peak-to-peak flapping, max wing-tip speed and the rejection
reason over a grid of two parameters, by `app.kinematics.sweep.sweep`; with `"forces": true`
also lift-to-weight, peak motor torque and mean motor power, by `app.forces.sweep.force_sweep`.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated

import msgspec
import numpy as np
from fastapi import APIRouter, Body, Depends, HTTPException, Response
from pydantic import BaseModel

from ...forces.sweep import force_sweep
from ...kinematics import Design, DesignError
from ...kinematics.design import parameter_range
from ...kinematics.sweep import SweepMap, sweep
from ...state import SharedDesign
from ..errors import bad_parameter, design_rejected, error_body
from ..heavy import CAPACITY, WORKERS, heavy
from ..jobs import MAX_ACTIVE, MAX_JOBS, SweepService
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
    with np.errstate(over="ignore", invalid="ignore"):
        values = np.linspace(lo, hi, count)
    if not np.isfinite(values).all():
        raise bad_parameter(f"{name}_max", f"{name}_min and {name}_max are too far apart: the "
                            f"values between them overflow (got {lo:g} to {hi:g}).")
    return values


@dataclass(frozen=True)
class Plan:
    """A checked sweep request: the base design and both axes (x: columns, y: rows)."""

    design: Design
    x_param: str
    xs: np.ndarray
    y_param: str
    ys: np.ndarray
    samples: int
    forces: bool = False

    @property
    def cells(self) -> int:
        return self.xs.size * self.ys.size

    def marker(self) -> dict:
        """Where the base design sits on the map."""
        return {"marker": {"x": getattr(self.design, self.x_param),
                           "y": getattr(self.design, self.y_param)}}

    def run(self, progress: Callable[[int, int], None] | None = None) -> SweepMap:
        """The map (`app.kinematics.sweep.sweep`; a `ForceMap` by `force_sweep` with forces)."""
        run = force_sweep if self.forces else sweep
        return run(self.design, self.x_param, self.xs, self.y_param, self.ys, self.samples,
                     progress)


def plan(body: BaseModel, shared: SharedDesign) -> Plan:
    """The base design and both axes of a sweep request, checked against the bounds (a
    request that passes cannot fail later as a job).

    Raises:
        HTTPException: 422 naming the field to blame.
    """
    if body.x_param == body.y_param:
        raise bad_parameter("y_param", "Pick two different parameters to sweep.")
    checked = Plan(body_design(body, shared), body.x_param, axis(body, "x"), body.y_param,
                   axis(body, "y"), body.samples, bool(body.forces))
    if checked.cells > SWEEP_MAX_CELLS:
        raise bad_parameter("ny", f"A map of {checked.xs.size} x {checked.ys.size} cells is "
                            f"too large: at most {SWEEP_MAX_CELLS} cells.")
    return checked


def map_dict(result: SweepMap) -> dict:
    return result.as_dict()


def json_response(body: dict) -> Response:
    return Response(msgspec.json.encode(body), media_type="application/json")


def build_router() -> APIRouter:
    request_model = sweep_request_model()

    def planned(body: Annotated[request_model, Body()], shared: Shared) -> Plan:  # type: ignore[valid-type]
        return plan(body, shared)

    Planned = Annotated[Plan, Depends(planned)]

    @heavy
    def sweep_now(request: Planned) -> Response:
        """Compute the map now and return it (`SweepMap.as_dict()`) with the base design's
        `marker` {x, y}. Rejected cells are null in the number maps, with their `reason`."""
        try:
            result = request.run()
        except DesignError as err:
            raise design_rejected(err) from None
        return json_response({**map_dict(result), **request.marker()})

    def start_sweep(request: Planned, sweeps: Sweeps) -> dict:
        """Start the map in the background; poll GET /api/sweeps/{id} for its progress."""
        job = sweeps.submit(request.run, total=request.cells, extra=request.marker())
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
              429: {"model": ErrorBody, "description": "Too many heavy requests at once"}}
    router.add_api_route(
        "/sweep", sweep_now, methods=["POST"], responses=errors, summary="Sweep map, now",
        description=(sweep_now.__doc__ or "") + f" Heavy requests (maps, solves, exports) are "
        f"computed {WORKERS} at a time and at most {CAPACITY} admitted (then 429 busy); up to "
        f"{SWEEP_MAX_AXIS} values per axis and {SWEEP_MAX_CELLS} cells.")
    router.add_api_route(
        "/sweeps", start_sweep, methods=["POST"], responses=errors,
        summary="Sweep map as a background job", description=(start_sweep.__doc__ or "")
        + f" At most {MAX_ACTIVE} jobs queued or running; the last {MAX_JOBS} are kept.")
    router.add_api_route(
        "/sweeps/{job_id}", sweep_job, methods=["GET"], summary="A sweep job's progress",
        responses={404: {"model": ErrorBody, "description": "Unknown job"}})
    return router
